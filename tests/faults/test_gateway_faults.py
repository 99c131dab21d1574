"""Gateway fault injection (netem vocabulary): statistics, GW_Diag records, sim == bench."""

from __future__ import annotations

import csv
from pathlib import Path

import can
import numpy as np
import pytest

from hilbench.bus import Codec, GwDiag, GwFault
from hilbench.core.seeds import stream
from hilbench.faults import GATEWAY_FAULT_KINDS, FaultInjector
from hilbench.nodes import run_bench
from hilbench.scenario import load_scenario
from hilbench.scenario.model import (
    CorruptConfig,
    DuplicateConfig,
    FaultsConfig,
    GilbertElliottConfig,
    LossConfig,
    ReorderConfig,
)
from hilbench.sim.runner import simulate
from tests.helpers import assert_nothing_lost, interfaces, log_counts, scenario_file

from .conftest import FaultTable

ALL_FAULTS = """\
sbw: {timeout_cycles: 5, safe_reaction: ramp-to-zero}
faults:
  loss: {p: 0.05}
  gilbert_elliott: {p_good_to_bad: 0.05, p_bad_to_good: 0.3}
  duplicate: {p: 0.1}
  reorder: {p: 0.1, extra_delay_s: 0.05}
  corrupt: {p: 0.1, bits: 3}
  outages:
    - {start_s: 0.8, duration_s: 0.3}
"""
N = 20000


def _plans(cfg: FaultsConfig, n: int = N) -> list[tuple[GwFault, ...]]:
    inj = FaultInjector(cfg, stream(11, "faults"))
    return [inj.plan(0.02 * k, 0.01).faults for k in range(n)]


@pytest.mark.parametrize(
    ("kind", "cfg", "code", "rate"),
    [
        ("loss", FaultsConfig(loss=LossConfig(p=0.1)), GwFault.DROP, 0.1),
        ("duplicate", FaultsConfig(duplicate=DuplicateConfig(p=0.2)), GwFault.DUPLICATE, 0.2),
        (
            "reorder",
            FaultsConfig(reorder=ReorderConfig(p=0.15, extra_delay_s=0.05)),
            GwFault.EXTRA_DELAY,
            0.15,
        ),
        ("corrupt", FaultsConfig(corrupt=CorruptConfig(p=0.05, bits=5)), GwFault.CORRUPT, 0.05),
        (
            # stationary loss of the Gilbert-Elliott chain: p / (p + r) with loss 1 in bad
            "gilbert_elliott",
            FaultsConfig(
                gilbert_elliott=GilbertElliottConfig(p_good_to_bad=0.02, p_bad_to_good=0.2)
            ),
            GwFault.BURST_DROP,
            0.02 / 0.22,
        ),
    ],
)
def test_injection_rates(
    kind: str, cfg: FaultsConfig, code: GwFault, rate: float, fault_table: FaultTable
) -> None:
    plans = _plans(cfg)
    n = sum(p.count(code) for p in plans)
    sigma = (rate * (1 - rate) / N) ** 0.5
    assert abs(n / N - rate) < 5 * sigma + (0.01 if kind == "gilbert_elliott" else 0.0), n
    fault_table.record(kind, f"{N} commands, p={rate:.3g} (injector)", f"rate {n / N:.4f}")


def test_gilbert_elliott_losses_come_in_bursts() -> None:
    cfg = FaultsConfig(gilbert_elliott=GilbertElliottConfig(p_good_to_bad=0.02, p_bad_to_good=0.2))
    lost = np.array([GwFault.BURST_DROP in p for p in _plans(cfg)])
    edges = np.flatnonzero(np.diff(np.r_[0, lost.astype(int), 0]))
    bursts = edges[1::2] - edges[::2]
    assert bursts.mean() == pytest.approx(1 / 0.2, rel=0.15)  # mean sojourn in bad: 1 / r
    bernoulli = np.random.default_rng(1).random(N) < lost.mean()
    b_edges = np.flatnonzero(np.diff(np.r_[0, bernoulli.astype(int), 0]))
    assert (b_edges[1::2] - b_edges[::2]).mean() < 0.5 * bursts.mean()


def test_outage_drops_every_release_inside_the_window(
    tmp_path: Path, fault_table: FaultTable
) -> None:
    path = scenario_file(tmp_path, "faults:\n  outages:\n    - {start_s: 0.5, duration_s: 0.3}\n")
    res = simulate(load_scenario(path), base_dir=tmp_path, out_dir=tmp_path / "sim")
    with (tmp_path / "sim" / "trace.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    inside = [r for r in rows if 0.5 <= float(r["t"]) + float(r["drawn_delay"]) < 0.8 - 1e-12]
    arrived = [float(r["applied_arrived"]) for r in rows if r["applied_arrived"]]
    assert inside and not any(0.5 <= a < 0.8 for a in arrived)
    faults = res.metrics["faults"]
    assert faults["injected"]["outages"] == len(inside)  # type: ignore[index]
    fault_table.record(
        "outages", "0.3 s outage (sim)", f"{len(inside)} commands dropped, none arrived"
    )


def test_faults_use_their_own_stream(tmp_path: Path) -> None:
    """The delays of a faulty run are those of the clean run (faults draw from 'faults')."""
    clean = scenario_file(tmp_path / "a", name="clean")
    faulty = scenario_file(tmp_path / "b", "faults:\n  loss: {p: 0.3}\n", name="faulty")
    a = simulate(load_scenario(clean), out_dir=tmp_path / "a" / "out")
    b = simulate(load_scenario(faulty), out_dir=tmp_path / "b" / "out")
    assert a.out_dir is not None and b.out_dir is not None

    def delays(d: Path) -> list[str]:
        with (d / "trace.csv").open() as fh:
            return [r["drawn_delay"] for r in csv.DictReader(fh)]

    assert delays(a.out_dir) == delays(b.out_dir)


def _column(path: Path, name: str) -> list[str]:
    with path.open() as fh:
        return [row[name] for row in csv.DictReader(fh)]


@pytest.mark.slow
@pytest.mark.parametrize("interface", interfaces())
def test_bench_injects_exactly_as_the_simulation(
    tmp_path: Path, interface: str, fault_table: FaultTable
) -> None:
    """All faults at once: the bench's trace and fault account equal the bus-quantised sim's;
    every corrupted frame is rejected; every frame a node sent is in the log."""
    path = scenario_file(tmp_path, ALL_FAULTS)
    scn = load_scenario(path)
    sim = simulate(scn, base_dir=tmp_path, out_dir=tmp_path / "sim", bus_quantisation=True)
    bench = run_bench(scn, out_dir=tmp_path / "bench", base_dir=tmp_path, interface=interface)
    assert sim.out_dir is not None
    for col in ("cmd", "cmd_seq", "drawn_delay", "applied_seq", "applied_arrived", "overwritten"):
        assert _column(bench.out_dir / "trace.csv", col) == _column(sim.out_dir / "trace.csv", col)
    fb, fs = bench.metrics["faults"], sim.metrics["faults"]
    assert isinstance(fb, dict) and isinstance(fs, dict)
    for key in ("injected", "rejected_crc", "rejected_counter", "safe_reactions"):
        assert fb[key] == fs[key], key
    injected = fb["injected"]
    assert all(injected[k] > 0 for k in GATEWAY_FAULT_KINDS), injected
    # issue point 9: the SBW rejects every corrupted frame (its own count and on the bus)
    plant = bench.node_stats["plant"]
    assert plant["rejected_crc"] == fb["rejected_crc"] == injected["corrupt"]
    assert bench.node_stats["gateway"]["injected"] == injected
    assert fb["safe_reactions"] >= 1  # the 0.3 s outage outlasts timeout_cycles (5)
    assert bench.metrics["complete"] is True
    # GW_Diag: one frame per injected fault, one NONE frame per clean command
    diag = log_counts(bench.out_dir / "bus.log")["GW"]["GW_Diag"]
    commands = int(bench.metrics["samples"])  # type: ignore[call-overload]
    clean = commands - len([r for r in _faulty_seqs(bench.out_dir / "bus.log")])
    assert diag == sum(injected.values()) + clean
    assert assert_nothing_lost(bench.out_dir, bench.node_stats) == 3
    fault_table.record(
        "all gateway faults",
        f"bench on {interface} vs sim, {commands} commands",
        "trace and fault account identical; "
        f"{injected['corrupt']} corrupted = {plant['rejected_crc']} rejected; nothing lost",
    )


def _faulty_seqs(log: Path) -> set[int]:
    """Seqs of the commands some GW_Diag reports a fault for."""
    codec = Codec()
    out = set()
    for m in can.CanutilsLogReader(str(log)):
        msg = codec.decode(m)
        if isinstance(msg, GwDiag) and msg.fault != GwFault.NONE:
            out.add(msg.seq)
    return out


def test_duplicates_are_rejected_by_their_counter(tmp_path: Path, fault_table: FaultTable) -> None:
    path = scenario_file(tmp_path, "faults:\n  duplicate: {p: 0.3}\n")
    res = simulate(load_scenario(path), base_dir=tmp_path)
    f = res.metrics["faults"]
    assert isinstance(f, dict)
    assert f["injected"]["duplicate"] > 10
    assert f["rejected_counter"] == f["injected"]["duplicate"] and f["rejected_crc"] == 0
    fault_table.record(
        "duplicate",
        f"{f['injected']['duplicate']} duplicates (sim, p=0.3)",
        "every copy rejected by the SBW's alive-counter check (REPEATED)",
    )


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["loss", "gilbert_elliott", "reorder", "corrupt"])
def test_each_fault_alone_matches_on_the_bench(
    tmp_path: Path, kind: str, fault_table: FaultTable
) -> None:
    extra = {
        "loss": "faults:\n  loss: {p: 0.2}\n",
        "gilbert_elliott": "faults:\n  gilbert_elliott: {p_good_to_bad: 0.1, p_bad_to_good: 0.3}\n",
        "reorder": "faults:\n  reorder: {p: 0.3, extra_delay_s: 0.045}\n",
        "corrupt": "faults:\n  corrupt: {p: 0.2, bits: 4}\n",
    }[kind]
    path = scenario_file(tmp_path, extra, duration=1.5)
    scn = load_scenario(path)
    sim = simulate(scn, base_dir=tmp_path, bus_quantisation=True)
    bench = run_bench(scn, out_dir=tmp_path / "bench", base_dir=tmp_path, interface="virtual")
    fb, fs = bench.metrics["faults"], sim.metrics["faults"]
    assert isinstance(fb, dict) and isinstance(fs, dict)
    assert fb["injected"] == fs["injected"] and fb["injected"][kind] > 0
    assert fb["rejected_crc"] == fs["rejected_crc"] == fb["injected"]["corrupt"]
    assert fb["rejected_counter"] == fs["rejected_counter"]
    assert bench.metrics["overwritten_commands"] == sim.metrics["overwritten_commands"]
    assert assert_nothing_lost(bench.out_dir, bench.node_stats) == 3
    fault_table.record(
        kind,
        f"bench (virtual) vs sim, {fb['injected'][kind]} injected",
        "identical fault account and latches; nothing lost",
    )
