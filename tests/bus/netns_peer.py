"""Peer process for the udp-netns bus test (run under ``ip netns exec``).

``netns_peer.py rx CHANNEL N``: open the bus, print ``READY``, print one JSON line per bench
frame received (until N or a 20 s timeout).  ``netns_peer.py tx CHANNEL N``: send N command
frames (CAN FD) and N clock ticks.
"""

from __future__ import annotations

import json
import sys
import time

from hilbench.bus import ClockTick, Codec, E2EMessage, VcuTargetAngle, netns_isolation, open_bus


def main(mode: str, channel: str, n: int) -> int:
    codec = Codec()
    bus = open_bus("udp-netns", channel)
    try:
        if mode == "tx":
            for k in range(n):
                bus.send(codec.encode(VcuTargetAngle(k, 0.001 * k, 0.02 * k)))
                bus.send(codec.encode(ClockTick(k)))
            return 0
        print(json.dumps({"ready": True, "isolation": netns_isolation().reason}), flush=True)
        got = 0
        deadline = time.monotonic() + 20.0
        while got < 2 * n and time.monotonic() < deadline:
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
        return 0
    finally:
        bus.shutdown()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2], int(sys.argv[3])))
