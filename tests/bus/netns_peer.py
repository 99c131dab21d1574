"""Peer process for the udp-netns bus test (run under ``ip netns exec``).

``netns_peer.py rx CHANNEL N``: open the bus, print ``READY``, print one JSON line per bench
frame received (until 2N or a 20 s timeout).  ``netns_peer.py tx CHANNEL N``: send N command
frames (CAN FD) and N clock ticks.  ``tx-plain``: the same through python-can's own
``udp_multicast`` bus (not hilbench's filtered subclass), inside the namespace only.
``rx-ticks``: like ``rx`` with a receive filter for CLK_Tick alone (until N).
"""

from __future__ import annotations

import json
import sys
import time

import can

from hilbench.bus import (
    ClockTick,
    Codec,
    E2EMessage,
    VcuTargetAngle,
    netns_isolation,
    open_bus,
    udp_group_for,
)


def main(mode: str, channel: str, n: int) -> int:
    codec = Codec()
    if mode == "tx-plain":
        if not netns_isolation().private:
            return 2
        bus = can.Bus(interface="udp_multicast", channel=udp_group_for(channel), hop_limit=1)
    else:
        bus = open_bus("udp-netns", channel)
    if mode == "rx-ticks":
        tick = codec.frame_id("CLK_Tick")
        bus.set_filters([{"can_id": tick, "can_mask": 0x7FF, "extended": False}])
    want = n if mode == "rx-ticks" else 2 * n
    try:
        if mode.startswith("tx"):
            for k in range(n):
                bus.send(codec.encode(VcuTargetAngle(k, 0.001 * k, 0.02 * k)))
                bus.send(codec.encode(ClockTick(k)))
            return 0
        print(json.dumps({"ready": True, "isolation": netns_isolation().reason}), flush=True)
        got = 0
        deadline = time.monotonic() + 20.0
        while got < want and time.monotonic() < deadline:
            frame = bus.recv(0.5)
            msg = None if frame is None else codec.decode(frame)
            if msg is None:
                continue
            got += 1
            ok = msg.e2e.ok if isinstance(msg, E2EMessage) and msg.e2e is not None else None
            print(
                json.dumps(
                    {
                        "name": msg.frame_name(),
                        "fd": frame.is_fd if frame else None,
                        "data": bytes(frame.data).hex() if frame else "",
                        "ok": ok,
                    }
                ),
                flush=True,
            )
        if mode == "rx-ticks":
            info = {"kernel_filter": getattr(bus, "kernel_filter", None)}
            info["user_dropped"] = getattr(bus, "user_dropped", None)
            print(json.dumps(info), flush=True)
        return 0
    finally:
        bus.shutdown()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2], int(sys.argv[3])))
