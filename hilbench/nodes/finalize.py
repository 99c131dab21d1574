"""The run directory of a bench run: trace.csv and metrics.json decoded from bus.log.

The metrics of a bench run come from its log (and the VCU's ``vcu.csv`` for what is not on the
bus: horizon, solver time), through the same ``RunRecorder`` as ``hilbench sim``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hilbench.metrics import write_metrics_json
from hilbench.replay.decode import LogDecoder, read_vcu_csv
from hilbench.scenario import Scenario
from hilbench.sim.record import ControllerInfo, RunRecorder
from hilbench.track import make_track
from hilbench.vehicle import VehicleParams

__all__ = ["decode_run", "finalize_run"]


def _infos(path: Path) -> Iterator[tuple[int, ControllerInfo]]:
    if path.exists():
        yield from read_vcu_csv(path)


def decode_run(
    log: Path,
    scn: Scenario,
    *,
    out_dir: Path | None,
    vcu_csv: Path | None = None,
    include_timing: bool = True,
) -> tuple[dict[str, object], LogDecoder]:
    """Metrics (and trace.csv into ``out_dir``) of the run recorded in ``log``."""
    params = VehicleParams.from_config(scn.vehicle)
    track = make_track(scn.track, speed_mps=scn.vx_mps, mu=params.mu)
    dec = LogDecoder(scn.ts_s)
    infos = _infos(vcu_csv) if vcu_csv is not None else iter(())
    nxt = next(infos, None)
    trace = None if out_dir is None else out_dir / "trace.csv"
    with RunRecorder(
        track, params, ts=scn.ts_s, trace_path=trace, include_timing=include_timing
    ) as rec:
        for r in dec.records(log):
            while nxt is not None and nxt[0] < r.k:
                nxt = next(infos, None)
            info = nxt[1] if nxt is not None and nxt[0] == r.k else None
            rec.add(dataclasses.replace(r, controller=info))
        result = rec.result(controller=scn.controller.kind, seed=scn.seed)
    st = dec.stats
    common = sorted(set(st.recovered_delays) & set(st.drawn_delays))
    errs = [abs(st.recovered_delays[s] - st.drawn_delays[s]) for s in common]
    result["bus"] = {
        "frames": st.frames,
        "foreign_frames": st.foreign,
        "crc_errors": st.crc_errors,
        "frames_by_name": dict(sorted(st.by_name.items())),
    }
    result["tau_recovery"] = {
        "commands": len(common),
        "max_abs_error_s": max(errs) if errs else None,
    }
    return result, dec


def finalize_run(
    out_dir: Path,
    scn: Scenario,
    *,
    node_stats: dict[str, dict[str, Any]],
    interface: str,
    include_timing: bool = True,
) -> dict[str, object]:
    """Decode ``out_dir/bus.log`` into trace.csv and metrics.json; return the metrics."""
    result, _ = decode_run(
        out_dir / "bus.log",
        scn,
        out_dir=out_dir,
        vcu_csv=out_dir / "vcu.csv",
        include_timing=include_timing,
    )
    bus = result["bus"]
    assert isinstance(bus, dict)
    bus["interface"] = interface
    bus["clock"] = scn.clock.mode
    nodes = {}
    for role, s in sorted(node_stats.items()):
        keep = dict(s)
        if not include_timing:
            keep.pop("release_error_ms", None)
            keep.pop("run_wall_s", None)
        nodes[role] = keep
    bus["nodes"] = nodes
    result["deadline_misses"] = sum(int(s.get("deadline_misses", 0)) for s in nodes.values())
    write_metrics_json(out_dir / "metrics.json", result)
    return result
