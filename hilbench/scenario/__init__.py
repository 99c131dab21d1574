"""hilbench.scenario: the frozen scenario model and its strict YAML loader (docs/scenario.md)."""

from hilbench.scenario.files import resolve_fmu_file, resolve_scenario_file, resolve_trace_file
from hilbench.scenario.load import (
    MAX_DEPTH,
    MAX_FILE_BYTES,
    MAX_NODES,
    SCENARIOS_DIR,
    dump_scenario,
    load_scenario,
    parse_override,
    scenario_from_text,
)
from hilbench.scenario.model import Scenario

__all__ = [
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_NODES",
    "SCENARIOS_DIR",
    "Scenario",
    "dump_scenario",
    "load_scenario",
    "parse_override",
    "resolve_fmu_file",
    "resolve_scenario_file",
    "resolve_trace_file",
    "scenario_from_text",
]
