"""hilbench.track: reference paths (ISO 3888-2 double lane change, G's tanh path) by name."""

from hilbench.track.base import FloatArray, Section, Track
from hilbench.track.gated import Gate
from hilbench.track.iso3888 import (
    DLC_BOUNDARIES,
    Iso3888Centreline,
    Iso3888Followable,
    Iso3888Layout,
)
from hilbench.track.registry import TrackFactory, make_track, register_track, track_kinds
from hilbench.track.tanh import TanhDoubleLaneChange

__all__ = [
    "DLC_BOUNDARIES",
    "FloatArray",
    "Gate",
    "Iso3888Centreline",
    "Iso3888Followable",
    "Iso3888Layout",
    "Section",
    "TanhDoubleLaneChange",
    "Track",
    "TrackFactory",
    "make_track",
    "register_track",
    "track_kinds",
]
