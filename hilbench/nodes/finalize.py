"""The run directory of a bench run: trace.csv and metrics.json decoded from bus.log.

The metrics of a bench run come from its log (and the VCU's ``vcu.csv`` for what is not on the
bus: horizon, solver time), through the same ``RunRecorder`` as ``hilbench sim``.  A run that
failed or was interrupted is decoded as far as its log goes: metrics.json then says
``"complete": false`` and gives the reason in ``"failure"``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hilbench.bus.codec import Codec
from hilbench.core.build import controller_label
from hilbench.core.record import ControllerInfo, RunRecorder, faults_block
from hilbench.metrics import build_run_metrics, write_metrics_json
from hilbench.nodes.external import external_report
from hilbench.realtime.attribution import Miss, attribute
from hilbench.realtime.probe import ProbeReport
from hilbench.replay.decode import LogDecoder, read_vcu_csv
from hilbench.scenario import Scenario
from hilbench.track import make_track
from hilbench.vehicle import VehicleParams

__all__ = ["decode_run", "finalize_run", "realtime_section"]


def _infos(path: Path) -> Iterator[tuple[int, ControllerInfo]]:
    if path.exists():
        yield from read_vcu_csv(path)


def _int_or_none(stats: dict[str, Any] | None, key: str) -> int | None:
    if stats is None or key not in stats:
        return None
    return int(stats[key])


@dataclasses.dataclass(frozen=True)
class _Decoded:
    """What bus.log (and vcu.csv) give: the parts of :func:`build_run_metrics` they know."""

    accumulated: dict[str, object]
    bus: dict[str, object]
    tau_recovery: dict[str, object]
    faults: dict[str, object]
    controller_guard: dict[str, object] | None
    decoder: LogDecoder


def _decode(
    log: Path,
    scn: Scenario,
    *,
    out_dir: Path | None,
    vcu_csv: Path | None,
    include_timing: bool,
    codec: Codec | None,
    vcu_stats: dict[str, Any] | None,
) -> _Decoded:
    params = VehicleParams.from_config(scn.vehicle)
    track = make_track(scn.track, speed_mps=scn.vx_mps, mu=params.mu)
    dec = LogDecoder(scn.ts_s, codec=codec)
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
        accumulated = rec.result(controller=controller_label(scn), seed=scn.seed)
    st = dec.stats
    common = sorted(set(st.recovered_delays) & set(st.drawn_delays))
    errs = [abs(st.recovered_delays[s] - st.drawn_delays[s]) for s in common]
    guard = (vcu_stats or {}).get("controller_guard")
    return _Decoded(
        accumulated=accumulated,
        bus={
            "frames": st.frames,
            "foreign_frames": st.foreign,
            "crc_errors": st.crc_errors,
            "counter_errors": st.counter_errors,
            "truncated_lines": st.truncated_lines,
            "frames_by_name": dict(sorted(st.by_name.items())),
        },
        tau_recovery={"commands": len(common), "max_abs_error_s": max(errs) if errs else None},
        faults=faults_block(
            injected=st.injected,
            rejected_crc=st.rejected_crc,
            rejected_counter=st.rejected_counter,
            safe_reactions=st.safe_reactions,
            command_fallbacks=_int_or_none(vcu_stats, "command_fallbacks"),
            state_holds=_int_or_none(vcu_stats, "state_holds"),
        ),
        controller_guard=guard if isinstance(guard, dict) else None,
        decoder=dec,
    )


def decode_run(
    log: Path,
    scn: Scenario,
    *,
    out_dir: Path | None,
    vcu_csv: Path | None = None,
    include_timing: bool = True,
    codec: Codec | None = None,
    vcu_stats: dict[str, Any] | None = None,
) -> tuple[dict[str, object], LogDecoder]:
    """Metrics (and trace.csv into ``out_dir``) of the run recorded in ``log``."""
    d = _decode(
        log,
        scn,
        out_dir=out_dir,
        vcu_csv=vcu_csv,
        include_timing=include_timing,
        codec=codec,
        vcu_stats=vcu_stats,
    )
    metrics = build_run_metrics(
        d.accumulated,
        faults=d.faults,
        controller_guard=d.controller_guard,
        bus=d.bus,
        tau_recovery=d.tau_recovery,
    )
    return metrics.as_dict(), d.decoder


def finalize_run(
    out_dir: Path,
    scn: Scenario,
    *,
    node_stats: dict[str, dict[str, Any]],
    interface: str,
    include_timing: bool = True,
    codec: Codec | None = None,
    failure: str | None = None,
    probe: ProbeReport | None = None,
    calibration: dict[str, object] | None = None,
    bridge: dict[str, object] | None = None,
) -> dict[str, object]:
    """Decode ``out_dir/bus.log`` into trace.csv and metrics.json; return the metrics.

    ``failure`` (None for a run that ended with the plant's STOP) marks the metrics as
    partial: ``"complete": false`` and the reason.  An external VCU (``bus.external``) gets
    the ``external_vcu`` block from the log (:func:`~hilbench.nodes.external.external_report`);
    ``bridge`` (a python-can interface's :class:`~hilbench.bus.bridge.BusBridge`) goes to
    ``bus.bridge``.
    """
    d = _decode(
        out_dir / "bus.log",
        scn,
        out_dir=out_dir,
        vcu_csv=out_dir / "vcu.csv",
        include_timing=include_timing,
        codec=codec,
        vcu_stats=node_stats.get("vcu"),
    )
    nodes = {}
    network = None
    for role, s in sorted(node_stats.items()):
        keep = dict(s)
        keep.pop("miss_records", None)  # attributed below; kept whole in node-ROLE.json
        # the timed bus of a lockstep run is the plant node's (docs/network.md)
        network = keep.pop("network", None) or network
        if not include_timing:
            keep.pop("costs_ms", None)
            keep.pop("release_error_ms", None)
            keep.pop("run_wall_s", None)
        nodes[role] = keep
    external = "vcu" in scn.bus.external  # the scenario's controller did not run
    metrics = build_run_metrics(
        d.accumulated,
        faults=d.faults,
        complete=failure is None,
        failure=failure,
        controller="external" if external else None,
        deadline_misses=sum(int(s.get("deadline_misses", 0)) for s in nodes.values()),
        controller_guard=d.controller_guard,
        bus={
            **d.bus,
            "interface": interface,
            "clock": scn.clock.mode,
            "bridge": bridge,
            "nodes": nodes,
        },
        tau_recovery=d.tau_recovery,
        network=network,
        external_vcu=external_report(out_dir / "bus.log", scn, codec=codec) if external else None,
        realtime=(
            realtime_section(node_stats, probe, calibration, scn)
            if scn.clock.mode == "realtime"
            else None
        ),
    )
    result = metrics.as_dict()
    write_metrics_json(out_dir / "metrics.json", result)
    return result


def realtime_section(
    node_stats: dict[str, dict[str, Any]],
    probe: ProbeReport | None,
    calibration: dict[str, object] | None,
    scn: Scenario,
) -> dict[str, object]:
    """metrics.json ``realtime``: every deadline miss attributed (hilbench.realtime), the
    verdict, the probe's figures and, for ``dilation: auto``, what the calibration chose."""
    misses = [
        Miss(**{**rec, "node": role})
        for role, s in sorted(node_stats.items())
        for rec in s.get("miss_records", ())
    ]
    counted = {role: int(s.get("deadline_misses", 0)) for role, s in node_stats.items()}
    ok = probe is not None and probe.ok
    gaps = [] if probe is None else probe.gaps
    att = attribute(misses, gaps, counted=counted, probe_ok=ok)
    out: dict[str, object] = {"dilation": scn.clock.factor, **att.as_dict()}
    out["probe"] = probe.summary() if probe is not None else {"ok": False, "problem": "off"}
    if calibration is not None:
        out["calibration"] = calibration
    return out
