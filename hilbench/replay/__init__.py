"""hilbench.replay: decode candump logs of our DBC into records, trace and metrics."""

from hilbench.replay.decode import BusStats, LogDecoder, read_vcu_csv

__all__ = ["BusStats", "LogDecoder", "read_vcu_csv"]
