"""Tracks by name: ``make_track(cfg, speed_mps=..., mu=...)`` picks the factory of ``cfg.kind``.

Every kind is a :class:`~hilbench.track.path.Path` in arc length; the y(x) kinds through
:func:`~hilbench.track.curves.graph_path` (docs/paths.md)."""

from __future__ import annotations

import os
from collections.abc import Callable

from hilbench.errors import ConfigError
from hilbench.scenario.model import TrackConfig
from hilbench.track.base import Track
from hilbench.track.curves import Circle, as_path, graph_path
from hilbench.track.iso3888 import Iso3888Centreline, Iso3888Followable
from hilbench.track.iso3888_1 import Iso3888Part1Centreline
from hilbench.track.path import Path, path_from_evaluator
from hilbench.track.stretched import StretchedLaneChange
from hilbench.track.tanh import TanhDoubleLaneChange
from hilbench.track.waypoints import WaypointPath

__all__ = ["TrackFactory", "make_track", "register_track", "shared_track", "track_kinds"]

TrackFactory = Callable[[TrackConfig, float, float], Path | Track]
"""(config, speed in m/s, road friction mu) -> path (a y(x) track is adapted to one)."""


def _centreline(cfg: TrackConfig, speed_mps: float, mu: float) -> Path:
    return graph_path(Iso3888Centreline(cfg.vehicle_width_m, cfg.lead_in_m, cfg.run_out_m))


def _followable(cfg: TrackConfig, speed_mps: float, mu: float) -> Path:
    """Through the gates where that is followable, else the stretched lane change."""
    gated = Iso3888Followable(
        cfg.vehicle_width_m, cfg.lead_in_m, cfg.run_out_m, speed_mps=speed_mps, mu=mu
    )
    if gated.feasible:
        return graph_path(gated)
    return graph_path(
        StretchedLaneChange(
            cfg.vehicle_width_m, cfg.lead_in_m, cfg.run_out_m, speed_mps=speed_mps, mu=mu
        )
    )


def _tanh(cfg: TrackConfig, speed_mps: float, mu: float) -> Path:
    return graph_path(TanhDoubleLaneChange(cfg.lead_in_m, cfg.run_out_m))


def _waypoints(cfg: TrackConfig, speed_mps: float, mu: float) -> Path:
    if cfg.waypoints is None:
        raise ConfigError(
            "track.waypoints: expected the points (load the scenario file so that "
            f"waypoints_file {cfg.waypoints_file!r} is read), got none"
        )
    return WaypointPath(cfg.waypoints, smoothing=cfg.smoothing, closed=cfg.closed, laps=cfg.laps)


def _iso3888_1(cfg: TrackConfig, speed_mps: float, mu: float) -> Path:
    return graph_path(Iso3888Part1Centreline(cfg.vehicle_width_m, cfg.lead_in_m, cfg.run_out_m))


def _circle(cfg: TrackConfig, speed_mps: float, mu: float) -> Path:
    return Path(Circle(cfg.radius_m), name="circle", closed=True, laps=cfg.laps)


def _road(cfg: TrackConfig, speed_mps: float, mu: float) -> Path:
    # imported here: the readers pull in scipy and the XML layer, which a node of another
    # track kind never needs (docs/roads.md)
    from pathlib import Path as FilePath

    from hilbench.track.road_frame import StartFrameCurve, check_frame_ranges
    from hilbench.track.roads import read_road

    if cfg.file is None:
        raise ConfigError(f"track.file: expected the road file of kind {cfg.kind!r}, got null")
    road = read_road(cfg, FilePath(cfg.file))
    moved = StartFrameCurve(road, name=road.name)
    check_frame_ranges(moved, what=f"track.file {FilePath(cfg.file).name}")
    return path_from_evaluator(moved, name=road.name)


_REGISTRY: dict[str, TrackFactory] = {
    "iso3888-centreline": _centreline,
    "iso3888-followable": _followable,
    "tanh": _tanh,
    "waypoints": _waypoints,
    "iso3888-1-centreline": _iso3888_1,
    "circle": _circle,
    "opendrive": _road,
    "commonroad": _road,
}


def register_track(kind: str, factory: TrackFactory) -> None:
    """Add (or replace) the factory for ``kind``."""
    _REGISTRY[kind] = factory
    _SHARED.clear()


def track_kinds() -> tuple[str, ...]:
    """The registered track kinds, sorted."""
    return tuple(sorted(_REGISTRY))


def make_track(cfg: TrackConfig, *, speed_mps: float, mu: float) -> Path:
    """Build the path ``cfg.kind`` for a run at ``speed_mps`` (m/s) on a road of friction mu.

    Only ``iso3888-followable`` uses the speed and mu (its lateral-acceleration limit).
    """
    factory = _REGISTRY.get(cfg.kind)
    if factory is None:
        raise ConfigError(
            f"track.kind: expected one of {', '.join(track_kinds())}, got {cfg.kind!r}"
        )
    path = as_path(factory(cfg, speed_mps, mu))
    if cfg.laps != 1 and not path.closed:
        raise ConfigError(f"track.laps: expected 1 for the open path {cfg.kind!r}, got {cfg.laps}")
    return path


_SHARED: dict[tuple[str, float, float, tuple[int, int] | None], Path] = {}
_SHARED_MAX = 8


def _file_stamp(cfg: TrackConfig) -> tuple[int, int] | None:
    """(size, mtime ns) of the road file a kind reads at build time (None: none, or gone)."""
    if cfg.file is None:
        return None
    try:
        st = os.stat(cfg.file)
    except OSError:
        return None
    return st.st_size, st.st_mtime_ns


def shared_track(cfg: TrackConfig, *, speed_mps: float, mu: float) -> Path:
    """:func:`make_track`, built once per process for the same configuration, speed, friction
    (and road file contents): the built-in cores of a run and the runs of a sweep worker share
    it.  A :class:`Path` is never changed after it is built (its tables are read only), so
    sharing it cannot change a run; a plugin controller gets a track of its own
    (``make_track``), whatever it does with it.  At most 8 kept, the oldest dropped."""
    key = (cfg.model_dump_json(), float(speed_mps), float(mu), _file_stamp(cfg))
    path = _SHARED.get(key)
    if path is None:
        path = make_track(cfg, speed_mps=speed_mps, mu=mu)
        if len(_SHARED) >= _SHARED_MAX:
            _SHARED.pop(next(iter(_SHARED)))
        _SHARED[key] = path
    return path
