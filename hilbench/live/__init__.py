"""hilbench.live: the model behind the live view of a run (``hilbench run`` on a terminal,
``hilbench watch``); the view itself is ``hilbench/cli/live.py``.  See docs/toolbox.md."""

from hilbench.live.model import FrameRate, LiveMonitor, LiveSnapshot
from hilbench.live.tail import TailReader

__all__ = ["FrameRate", "LiveMonitor", "LiveSnapshot", "TailReader"]
