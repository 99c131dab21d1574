"""The CAN bench reproduces the in-process simulation (issue: same physics as the core)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from tests.helpers import interfaces

from .conftest import bench_cases, bench_run, sim_run

SEEDS = [1, 2, 3]
# Bound on the mean tracking error from the signal quantisation alone (docs/can.md): the
# bench's metrics come from the logged state, quantised to 1e-4 m in y (half a step: 5e-5 m
# per sample), while the plant's exact state feeds the simulation's.  Both runs have the same
# controller inputs when the simulation quantises like the bus (--bus-quantisation), so the
# difference of mean |e_y| is at most 5e-5 m.  Against the unquantised simulation the
# trajectories may also differ by what 1e-4 m .. 1e-7 rad of measurement noise does to the
# controller: 1 % at most (the bound), measured ~0.005 %.
QUANT_BOUND_M = 5e-5


def _column(path: Path, name: str) -> list[str]:
    with path.open() as fh:
        return [row[name] for row in csv.DictReader(fh)]


@pytest.mark.slow
@pytest.mark.parametrize(("interface", "seed"), bench_cases(SEEDS))
def test_bench_equals_bus_quantised_simulation(bench_dir: Path, interface: str, seed: int) -> None:
    b = bench_run(bench_dir, interface, seed)
    s = sim_run(bench_dir, seed, quantised=True)
    assert s.out_dir is not None
    # the same delays, drawn from the same seeded stream, in the same order
    assert _column(b.out_dir / "trace.csv", "drawn_delay") == _column(
        s.out_dir / "trace.csv", "drawn_delay"
    )
    # the same commands and the same SBW latches, to the printed digit
    for col in ("cmd", "cmd_seq", "applied_seq", "overwritten"):
        assert _column(b.out_dir / "trace.csv", col) == _column(s.out_dir / "trace.csv", col), col
    bm, sm = b.metrics, s.metrics
    assert bm["samples"] == sm["samples"]
    assert bm["overwritten_commands"] == sm["overwritten_commands"]
    te_b = bm["tracking_error_m"]["mean"]  # type: ignore[index]
    te_s = sm["tracking_error_m"]["mean"]  # type: ignore[index]
    assert abs(te_b - te_s) <= QUANT_BOUND_M
    if interface != "virtual":  # node processes: the clocked ones share one CPU (bench.md)
        cpus = {role: st.get("lockstep_cpu") for role, st in b.node_stats.items()}
        assert cpus["recorder"] is None and isinstance(cpus["plant"], int)
        assert cpus["plant"] == cpus["vcu"] == cpus["gateway"]


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_bench_within_one_percent_of_plain_simulation(bench_dir: Path, seed: int) -> None:
    b = bench_run(bench_dir, "virtual", seed)
    s = sim_run(bench_dir, seed, quantised=False)
    assert s.out_dir is not None
    assert _column(b.out_dir / "trace.csv", "drawn_delay") == _column(
        s.out_dir / "trace.csv", "drawn_delay"
    )
    for key in ("tracking_error_m", "yaw_rate_error_rad_s", "sideslip_error_rad"):
        vb = b.metrics[key]["mean"]  # type: ignore[index]
        vs = s.metrics[key]["mean"]  # type: ignore[index]
        assert abs(vb - vs) <= 0.01 * abs(vs), key


@pytest.mark.slow
def test_two_lockstep_runs_give_identical_logs(bench_dir: Path) -> None:
    a = bench_run(bench_dir, "virtual", 1, "a")
    b = bench_run(bench_dir, "virtual", 1, "b")
    la = (a.out_dir / "bus.log").read_bytes()
    lb = (b.out_dir / "bus.log").read_bytes()
    assert len(la) > 10000
    assert la == lb  # identical IDs, payloads and (virtual) timestamps
    assert (a.out_dir / "trace.csv").read_bytes() == (b.out_dir / "trace.csv").read_bytes()


@pytest.mark.slow
@pytest.mark.parametrize("interface", interfaces(socketcan=True))
def test_vcu_recovers_every_drawn_delay(bench_dir: Path, interface: str) -> None:
    """Every command that reached the SBW before the run ended: the VCU's recovered delay
    (SBW arrival stamp - its own send stamp) equals the gateway's GW_Diag delay to 1 us."""
    b = bench_run(bench_dir, interface, 1)
    tau = b.metrics["tau_recovery"]
    ts, n = 0.02, int(b.metrics["samples"])  # type: ignore[call-overload]
    t = [float(v) for v in _column(b.out_dir / "trace.csv", "t")]
    d = [float(v) for v in _column(b.out_dir / "trace.csv", "drawn_delay")]
    last_latch = (n - 1) * ts  # the SBW reports an arrival at the next cycle start
    arrived = sum(1 for ti, di in zip(t, d, strict=True) if ti + di <= last_latch + 1e-9)
    assert arrived >= n - 4  # all but the last few, still in flight when the run ends
    assert tau["commands"] == arrived  # type: ignore[index]
    assert tau["max_abs_error_s"] <= 1e-6  # type: ignore[index]


@pytest.mark.parametrize("interface", [i for i in interfaces(socketcan=True) if i != "virtual"])
def test_the_virtual_runs_tap_logs_what_a_recorder_process_reads(
    bench_dir: Path, interface: object
) -> None:
    """On ``virtual`` the recorder is a tap of the in-process bus (frames logged in the
    sender's thread); on a process bus it is a process reading its socket.  A lockstep run is
    one total order on either, so one seed gives the same bus.log, byte for byte."""
    assert isinstance(interface, str)
    v = (bench_run(bench_dir, "virtual", 1).out_dir / "bus.log").read_bytes()
    p = (bench_run(bench_dir, interface, 1).out_dir / "bus.log").read_bytes()
    assert len(v) > 10000
    assert v == p
