"""What a value looks like after one trip over the bus: encode with the DBC, decode again.

``hilbench sim --bus-quantisation`` passes the controller's measurement and the command through
this, so the in-process simulation sees exactly what the bench's nodes see (the bench and the
simulation then agree to the last bit; without it they agree within the quantisation bound,
docs/can.md).
"""

from __future__ import annotations

from hilbench.bus.codec import Codec
from hilbench.bus.domain import (
    StateAssembler,
    command_to_message,
    message_to_command,
    state_to_messages,
)
from hilbench.bus.messages import TargetAngle
from hilbench.delay.types import Command
from hilbench.errors import BusError
from hilbench.vehicle.state import VehicleState

__all__ = ["BusQuantiser"]


class BusQuantiser:
    """Round-trips states and commands through the codec (all packing by cantools)."""

    def __init__(self, codec: Codec | None = None) -> None:
        self._codec = codec if codec is not None else Codec()

    def state(self, st: VehicleState) -> VehicleState:
        """The state the VCU decodes from the five VEH_* frames of ``st``."""
        asm = StateAssembler(reference_s=st.t)
        out: VehicleState | None = None
        for msg in state_to_messages(st, 0):
            decoded = self._codec.decode(self._codec.encode(msg))
            if decoded is not None:
                out = asm.add(decoded) or out
        if out is None:
            raise BusError("state frames did not reassemble")
        return out

    def command(self, cmd: Command) -> Command:
        """The command the SBW decodes from the VCU_TargetAngle of ``cmd``."""
        decoded = self._codec.decode(self._codec.encode(command_to_message(cmd)))
        if not isinstance(decoded, TargetAngle):
            raise BusError("VCU_TargetAngle did not decode")
        return message_to_command(decoded, seq_reference=cmd.seq, time_reference_s=cmd.sent_s)
