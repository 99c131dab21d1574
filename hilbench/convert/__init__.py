"""hilbench.convert: a candump log in the formats other CAN tools read (BLF, ASC, CSV, MF4).

See ``docs/toolbox.md``.  The names below are loaded on first use (PEP 562), so importing the
package does not pull in python-can, cantools and asammdf until an exporter is used.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hilbench.convert.asc import ASC_FORMAT_VERSION, CanoeAscWriter, asc_date
    from hilbench.convert.export import (
        MF4_EXTRA,
        ExportFormat,
        ExportResult,
        default_out_path,
        export_log,
        load_names_database,
    )
    from hilbench.convert.logscan import (
        MAX_CHANNEL,
        LogSummary,
        assign_channels,
        parse_channel_map,
        scan_log,
    )
    from hilbench.convert.signals_csv import FIXED_COLUMNS, SignalCsvWriter

_WHERE = {
    "ASC_FORMAT_VERSION": "asc",
    "CanoeAscWriter": "asc",
    "asc_date": "asc",
    "MF4_EXTRA": "export",
    "ExportFormat": "export",
    "ExportResult": "export",
    "default_out_path": "export",
    "export_log": "export",
    "load_names_database": "export",
    "MAX_CHANNEL": "logscan",
    "LogSummary": "logscan",
    "assign_channels": "logscan",
    "parse_channel_map": "logscan",
    "scan_log": "logscan",
    "FIXED_COLUMNS": "signals_csv",
    "SignalCsvWriter": "signals_csv",
}


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'hilbench.convert' has no attribute {name!r}")
    return getattr(importlib.import_module(f"hilbench.convert.{module}"), name)


__all__ = [
    "ASC_FORMAT_VERSION",
    "FIXED_COLUMNS",
    "MAX_CHANNEL",
    "MF4_EXTRA",
    "CanoeAscWriter",
    "ExportFormat",
    "ExportResult",
    "LogSummary",
    "SignalCsvWriter",
    "asc_date",
    "assign_channels",
    "default_out_path",
    "export_log",
    "load_names_database",
    "parse_channel_map",
    "scan_log",
]
