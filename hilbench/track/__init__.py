"""hilbench.track: reference paths in arc length (ISO 3888, tanh, waypoints, circles, roads)."""

from hilbench.track.base import FloatArray, Section, Track
from hilbench.track.curves import Circle, GraphCurve, PointSpline, as_path, graph_path
from hilbench.track.gated import Gate
from hilbench.track.iso3888 import (
    DLC_BOUNDARIES,
    Iso3888Centreline,
    Iso3888Followable,
    Iso3888Layout,
)
from hilbench.track.path import Curve, Path, PathSection, path_from_evaluator
from hilbench.track.projection import Frenet, PathTracker, wrap_angle
from hilbench.track.registry import (
    TrackFactory,
    make_track,
    register_track,
    shared_track,
    track_kinds,
)
from hilbench.track.tanh import TanhDoubleLaneChange

__all__ = [
    "DLC_BOUNDARIES",
    "Circle",
    "Curve",
    "FloatArray",
    "Frenet",
    "Gate",
    "GraphCurve",
    "Iso3888Centreline",
    "Iso3888Followable",
    "Iso3888Layout",
    "Path",
    "PathSection",
    "PathTracker",
    "PointSpline",
    "Section",
    "TanhDoubleLaneChange",
    "Track",
    "TrackFactory",
    "as_path",
    "graph_path",
    "make_track",
    "path_from_evaluator",
    "register_track",
    "shared_track",
    "track_kinds",
    "wrap_angle",
]
