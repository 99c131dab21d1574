"""The timed bus of a realtime bench, as a pure component (docs/network.md, "The realtime
bench on the timed bus").

On a realtime bench no node knows a period's frames in advance, so the medium runs between
the nodes and the host bus: every frame a node sends is handed to :class:`RelayCore` (at the
bench time it was sent), which queues it at its sender on the scenario's
:class:`~hilbench.network.medium.BusMedium` beside the restbus, and hands it back, with every
restbus frame, at its delivery time (the end of its EOF): the caller (``hilbench.nodes.relay``)
puts it on the host bus then.  So the host bus, and the recorder's ``bus.log``, carry what the
modelled bus carried, when it delivered it.

The frames are the nodes' own (their real bytes, so their stuff bits are exact); the bench's
message names come from the DBC for the per-message latency of the ``network`` block.  Time is
the relay's bench time: wall time since the plant's START, divided by the run's dilation.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from pathlib import Path

import can

from hilbench.bus.codec import Codec
from hilbench.core.network import BenchNetwork
from hilbench.core.timed import build_network
from hilbench.core.wirelog import message_of
from hilbench.network.plan import check_network
from hilbench.network.types import WireFrame
from hilbench.scenario import Scenario

__all__ = ["RESTBUS_LOOKAHEAD_S", "RelayCore", "relay_core", "relay_wanted"]

RESTBUS_LOOKAHEAD_S = 0.05
"""The restbus is offered this far (bench s) ahead of the relay's time, so the medium knows its
next event without being asked again for every frame."""


class RelayCore:
    """The medium of a realtime bench: frames in at their send time, out at delivery.

    ``names`` maps (identifier, extended) to the bench's message name, ``senders`` a message
    name to its DBC transmitter (its queue on the medium).  A frame of another identifier
    goes under ``0x<ID>`` from the queue of the node that sent it.
    """

    def __init__(
        self,
        net: BenchNetwork,
        names: Mapping[tuple[int, bool], str],
        senders: Mapping[str, str],
    ) -> None:
        self.net = net
        self.medium = net.medium
        self.names = dict(names)
        self.senders = dict(senders)
        self._pending: deque[tuple[float, WireFrame]] = deque()
        self._restbus_msgs: dict[int, tuple[WireFrame, can.Message]] = {}
        self._offered = -1.0
        self.offering = True
        """False once the run is over: no more restbus frames are offered (:meth:`finish`)."""
        self.medium.tap = self._tapped
        self.frames_in = 0

    def _tapped(self, frame: WireFrame, t_delivered: float) -> None:
        self._pending.append((t_delivered, frame))

    def submit(self, t: float, msg: can.Message, node: str) -> None:
        """A node (``node``: its DBC name) sent ``msg`` at bench time ``t``."""
        key = (msg.arbitration_id, bool(msg.is_extended_id))
        name = self.names.get(key)
        if name is None:
            name = f"0x{msg.arbitration_id:X}"
        sender = self.senders.get(name, node)
        medium = self.medium
        self.advance_to(t)  # the medium's time is t now: the frame queues from then on
        frame = WireFrame(
            t_queued=t if t > medium.now else medium.now,
            sender=sender,
            arbitration_id=msg.arbitration_id,
            data=b"" if msg.is_remote_frame else bytes(msg.data),
            is_extended=bool(msg.is_extended_id),
            is_remote=bool(msg.is_remote_frame),
            is_fd=bool(msg.is_fd),
            brs=bool(msg.bitrate_switch),
            dlc=int(msg.dlc) if msg.is_remote_frame else None,
            tag=(name, msg),
        )
        medium.submit(frame)
        self.frames_in += 1

    def advance_to(self, t: float) -> None:
        """Run the medium (and offer the restbus) up to bench time ``t``."""
        if self.offering and t + RESTBUS_LOOKAHEAD_S > self._offered:
            self._offered = t + 2 * RESTBUS_LOOKAHEAD_S
            self.net.offer_until(self._offered)
        if t > self.medium.now:
            self.net.pump(t)

    def take_due(self, t: float) -> list[tuple[float, can.Message]]:
        """The frames delivered by bench time ``t`` (medium run to ``t`` first), in bus
        order, each with its delivery time: what goes on the host bus now."""
        self.advance_to(t)
        pending = self._pending
        out: list[tuple[float, can.Message]] = []
        while pending and pending[0][0] <= t:
            t_del, frame = pending.popleft()
            out.append((t_del, self._message(frame)))
        return out

    def _message(self, frame: WireFrame) -> can.Message:
        tag = frame.tag
        if isinstance(tag, tuple) and len(tag) == 2 and isinstance(tag[1], can.Message):
            return tag[1]
        cached = self._restbus_msgs.get(id(frame))
        if cached is not None and cached[0] is frame:  # a periodic template: one message
            return cached[1]
        msg = message_of(frame)
        if len(self._restbus_msgs) < 4096:
            self._restbus_msgs[id(frame)] = (frame, msg)
        return msg

    def next_due(self) -> float | None:
        """The bench time of the next thing to do: a delivery already decided, the end of
        the frame on the wire or the next start of frame; None when the bus has nothing."""
        if self._pending:
            return self._pending[0][0]
        nxt = self.medium.next_event()
        if self.offering:
            edge = self._offered - RESTBUS_LOOKAHEAD_S
            return edge if nxt is None or edge < nxt else nxt
        return nxt

    def finish(self) -> None:
        """The run is over: the restbus stops; what is queued still goes out."""
        self.offering = False

    def idle(self) -> bool:
        """True once everything queued has been handed out (after :meth:`finish`)."""
        return not self._pending and self.medium.queued() == 0


def relay_core(scn: Scenario, codec: Codec, base_dir: Path | None) -> RelayCore:
    """The relay core of ``scn`` (``bus.timing`` set): its medium, restbus and seeded bit
    errors as :func:`~hilbench.core.timed.build_network` makes them for the simulation."""
    net = build_network(scn, codec, check_network(scn, base_dir), base_dir=base_dir)
    if net is None:
        raise ValueError(f"scenario {scn.name}: bus.timing is off, there is no timed bus")
    db = codec.database
    names = {(int(m.frame_id), bool(m.is_extended_frame)): m.name for m in db.messages}
    senders = {m.name: str((m.senders or ["?"])[0]) for m in db.messages}
    return RelayCore(net, names, senders)


def relay_wanted(scn: Scenario) -> bool:
    """True when a run of ``scn`` puts its nodes' frames through a relay: realtime with
    ``bus.timing``."""
    return scn.clock.mode == "realtime" and scn.bus.timing is not None
