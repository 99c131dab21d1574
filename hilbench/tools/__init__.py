"""hilbench.tools: the CAN engineer's toolbox (log export, scenario schema and reference, the
live monitor of a run directory).

See ``docs/toolbox.md``.
"""

from hilbench.tools.asc import ASC_FORMAT_VERSION, CanoeAscWriter, asc_date
from hilbench.tools.export import (
    MF4_EXTRA,
    ExportFormat,
    ExportResult,
    default_out_path,
    export_log,
    load_names_database,
)
from hilbench.tools.live import FrameRate, LiveMonitor, LiveSnapshot, TailReader
from hilbench.tools.logscan import (
    MAX_CHANNEL,
    LogSummary,
    assign_channels,
    iter_log,
    parse_channel_map,
    scan_log,
)
from hilbench.tools.signals_csv import FIXED_COLUMNS, SignalCsvWriter

__all__ = [
    "ASC_FORMAT_VERSION",
    "FIXED_COLUMNS",
    "MAX_CHANNEL",
    "MF4_EXTRA",
    "CanoeAscWriter",
    "ExportFormat",
    "ExportResult",
    "FrameRate",
    "LiveMonitor",
    "LiveSnapshot",
    "LogSummary",
    "SignalCsvWriter",
    "TailReader",
    "asc_date",
    "assign_channels",
    "default_out_path",
    "export_log",
    "iter_log",
    "load_names_database",
    "parse_channel_map",
    "scan_log",
]
