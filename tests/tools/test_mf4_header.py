"""The MF4 export's header says what wrote it and from which log (not python-can's blanks)."""

from __future__ import annotations

from pathlib import Path

import pytest

from hilbench import __version__
from hilbench.tools import export_log

asammdf = pytest.importorskip("asammdf")


def test_mf4_header_names_the_tool_the_log_and_the_messages(
    bench_log: Path, tmp_path: Path
) -> None:
    out = tmp_path / "x.mf4"
    export_log(bench_log, "mf4", out)
    mdf = asammdf.MDF(str(out))
    try:
        head = mdf.header
        assert head.author == f"hilbench {__version__}"
        assert head.subject == f"hilbench {__version__} export of {bench_log.name}"
        assert "channel 1 = vcan0" in head.description
        assert "SBW_TargetAngle (CAN FD, 12 bytes)" in head.description
    finally:
        mdf.close()
