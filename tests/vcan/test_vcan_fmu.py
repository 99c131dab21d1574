"""The FMU plant on real vcan0: the plant node process loads the test FMU (our own
single-track plant, tests/plant/singletrack_slave.py) and the bench's frames equal those of
the native plant on the virtual bus, frame for frame (tolerance zero: tests/plant)."""

from __future__ import annotations

from pathlib import Path

import can
import pytest

from hilbench.nodes import run_bench
from hilbench.scenario import load_scenario
from tests.plant.fmu_helpers import FMU_PLANT, build_test_fmu, write_scenario


def _frames(path: Path) -> list[tuple[int, bytes]]:
    return [(m.arbitration_id, bytes(m.data)) for m in can.CanutilsLogReader(str(path))]


@pytest.mark.timeout(1800)  # in the VM each node process needs minutes to import and start
def test_fmu_plant_on_vcan0_equals_the_native_plant(tmp_path: Path) -> None:
    pytest.importorskip("fmpy")
    pytest.importorskip("pythonfmu")
    build_test_fmu(tmp_path)
    # 2 s of the paper's scenario (100 periods, ~1300 frames): the property is frame-for-frame
    # equality, which a longer run only repeats at minutes per simulated second in the VM
    fmu = load_scenario(write_scenario(tmp_path, FMU_PLANT, name="fmu", duration_s=2.0))
    native = load_scenario(
        write_scenario(tmp_path, {"kind": "single-track"}, name="native", duration_s=2.0)
    )
    res = run_bench(
        fmu,
        out_dir=tmp_path / "vcan",
        base_dir=tmp_path,
        interface="socketcan",
        channel="vcan0",
        ready_timeout_s=600.0,
        include_timing=False,
    )
    run_bench(
        native,
        out_dir=tmp_path / "virtual",
        base_dir=tmp_path,
        interface="virtual",
        include_timing=False,
    )
    assert res.metrics["complete"] is True
    ours = _frames(tmp_path / "vcan" / "bus.log")
    assert len(ours) > 1000
    assert ours == _frames(tmp_path / "virtual" / "bus.log")
