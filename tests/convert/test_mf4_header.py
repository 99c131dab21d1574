"""The MF4 export's header says what wrote it and from which log (not python-can's blanks)."""

from __future__ import annotations

from pathlib import Path

import cantools
import pytest
from cantools.database import Database

from hilbench import __version__
from hilbench.bus.log import read_candump_log
from hilbench.convert import export_log
from hilbench.resources import DEFAULT_DBC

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


#: signals that several messages carry: the bare name is ambiguous in asammdf
REPEATED = ("TargetAngle", "AliveCounter", "CRC", "Seq")


def _expected(log: Path) -> dict[str, dict[str, list[float]]]:
    """{message: {signal: values in log order}} decoded by cantools from the DBC (signals
    with a value table left out: asammdf gives those as text)."""
    db = cantools.database.load_file(str(DEFAULT_DBC))
    assert isinstance(db, Database)
    out: dict[str, dict[str, list[float]]] = {}
    for msg in read_candump_log(log):
        try:
            m = db.get_message_by_frame_id(msg.arbitration_id)
        except KeyError:
            continue
        dec = m.decode(bytes(msg.data), decode_choices=False, scaling=True)
        assert isinstance(dec, dict)
        for sig, val in dec.items():
            if m.get_signal_by_name(sig).choices:
                continue
            assert isinstance(val, int | float)
            out.setdefault(m.name, {}).setdefault(sig, []).append(float(val))
    return out


@pytest.mark.filterwarnings("ignore:The inplace keyword")  # inside asammdf's to_dataframe
def test_mf4_unique_names_with_extract_bus_logging(bench_log: Path, tmp_path: Path) -> None:
    """docs/toolbox.md's recipe: ``extract_bus_logging`` gives every decoded channel the unique
    names ``Message.Signal`` and ``CAN1.Message.Signal``, with the logged values."""
    out = tmp_path / "x.mf4"
    export_log(bench_log, "mf4", out)
    want = _expected(bench_log)
    mdf = asammdf.MDF(str(out))
    try:
        dec = mdf.extract_bus_logging({"CAN": [(str(DEFAULT_DBC), 0)]})
        try:
            for sig in REPEATED:
                # the problem the recipe solves: the bare name is in several groups
                assert len(dec.whereis(sig)) >= 2, sig
                with pytest.raises(asammdf.blocks.utils.MdfException, match="Multiple occ"):
                    dec.get(sig)
            checked = 0
            for message, signals in want.items():
                for sig, values in signals.items():
                    for name in (f"{message}.{sig}", f"CAN1.{message}.{sig}"):
                        got = dec.get(name)
                        assert got.samples.tolist() == pytest.approx(values), name
                        checked += 1
            assert checked > 40
            assert "SBW_TargetAngle" in want and "VCU_TargetAngle" in want
            df = dec.to_dataframe(use_display_names=True)
            cols = list(df.columns)
            assert len(cols) == len(set(cols))
            assert {"CAN1.VCU_TargetAngle.TargetAngle", "CAN1.SBW_TargetAngle.TargetAngle"} <= set(
                cols
            )
        finally:
            dec.close()
    finally:
        mdf.close()
