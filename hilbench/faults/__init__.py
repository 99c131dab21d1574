"""hilbench.faults: fault injection (gateway), CRC-detectable corruption, the bus fuzzer.

See ``docs/faults.md`` for what each fault does, how the bench detects it and what a run
reports.
"""

from hilbench.faults.corrupt import apply_flips, crc_detects, draw_flips, error_pattern
from hilbench.faults.inject import CopyPlan, FaultInjector, FaultPlan
from hilbench.faults.kinds import FAULT_CODES, GATEWAY_FAULT_KINDS, kind_of_code

__all__ = [
    "FAULT_CODES",
    "GATEWAY_FAULT_KINDS",
    "CopyPlan",
    "FaultInjector",
    "FaultPlan",
    "apply_flips",
    "crc_detects",
    "draw_flips",
    "error_pattern",
    "kind_of_code",
]
