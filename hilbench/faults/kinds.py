"""Names of the faults hilbench injects, detects and reports (docs/faults.md).

The gateway's kinds are the keys of the scenario's ``faults:`` block; each maps to the
``GW_Diag.FaultCode`` that records one injection of it.
"""

from __future__ import annotations

from hilbench.bus.messages import GwFault

__all__ = ["FAULT_CODES", "GATEWAY_FAULT_KINDS", "kind_of_code"]

#: The gateway fault kinds, in the order the gateway applies them (docs/faults.md).
GATEWAY_FAULT_KINDS: tuple[str, ...] = (
    "reorder",
    "outages",
    "loss",
    "gilbert_elliott",
    "duplicate",
    "corrupt",
)

#: Kind -> the FaultCode of GW_Diag that records one injection.
FAULT_CODES: dict[str, GwFault] = {
    "reorder": GwFault.EXTRA_DELAY,
    "outages": GwFault.OUTAGE,
    "loss": GwFault.DROP,
    "gilbert_elliott": GwFault.BURST_DROP,
    "duplicate": GwFault.DUPLICATE,
    "corrupt": GwFault.CORRUPT,
}

_KINDS = {code: kind for kind, code in FAULT_CODES.items()}


def kind_of_code(code: GwFault) -> str | None:
    """The fault kind recorded by ``code`` (None for NONE and unknown codes)."""
    return _KINDS.get(code)
