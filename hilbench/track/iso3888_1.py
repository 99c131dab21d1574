"""ISO 3888-1 double lane change (the "severe lane-change manoeuvre", part 1): lanes, centre line.

Ground frame as for ISO 3888-2 (x along the lane, y to the left, first change to the left).
Sections (m): 1 lane 15, 2 transition 30, 3 lane 25, 4 transition 25, 5 lane 15; x boundaries
0, 15, 45, 70, 95, 110.  Lane widths for a vehicle of width w: section 1 1.1 w + 0.25, section
3 1.2 w + 0.25, section 5 1.3 w + 0.25.  Lateral placement: the right edge of lane 3 lies 3.5 m
left of lane 1's centre (centre y3 = w3 / 2 + 3.5); lanes 1 and 5 share their right edge
(y5 = (w5 - w1) / 2).  Cones stand on the lane edges at each lane's start, middle and end; the
table for w = 1.8 m is in docs/track-and-delay.md with its source.  The centre line joins the
lane centres with quintic smoothsteps over sections 2 and 4, like the ISO 3888-2 centre line.
"""

from __future__ import annotations

from dataclasses import dataclass

from hilbench.errors import ConfigError
from hilbench.track.base import Section
from hilbench.track.gated import Gate, lane_gates
from hilbench.track.iso3888 import Iso3888Centreline

__all__ = ["ISO3888_1_BOUNDARIES", "Iso3888Part1Centreline", "Iso3888Part1Layout"]

ISO3888_1_BOUNDARIES: tuple[float, ...] = (0.0, 15.0, 45.0, 70.0, 95.0, 110.0)
"""x of the section boundaries of ISO 3888-1, m."""
LANE3_OFFSET_M = 3.5
"""Lateral offset of lane 3's right edge from lane 1's centre, m."""


@dataclass(frozen=True, slots=True)
class Iso3888Part1Layout:
    """Lane widths, centres and cone positions of ISO 3888-1 for a vehicle of width w (m)."""

    vehicle_width: float = 1.8

    def __post_init__(self) -> None:
        if not (0 < self.vehicle_width < 3.0):
            raise ConfigError(
                f"vehicle_width: expected a width in (0, 3) m, got {self.vehicle_width}"
            )

    @property
    def widths(self) -> tuple[float, float, float]:
        w = self.vehicle_width
        return 1.1 * w + 0.25, 1.2 * w + 0.25, 1.3 * w + 0.25

    @property
    def centres(self) -> tuple[float, float, float]:
        w1, w3, w5 = self.widths
        return 0.0, w3 / 2 + LANE3_OFFSET_M, (w5 - w1) / 2

    def gates(self) -> tuple[Gate, Gate, Gate]:
        """The three lanes as bounds on the vehicle centre: half = lane width/2 - w/2."""
        return lane_gates(ISO3888_1_BOUNDARIES, self.widths, self.centres, self.vehicle_width)

    def cones(self) -> tuple[tuple[float, float, float], ...]:
        """(x, y_left, y_right) of each cone pair: start, middle and end of lanes 1, 3, 5."""
        b = ISO3888_1_BOUNDARIES
        out = []
        for (x0, x1), width, centre in zip(
            ((b[0], b[1]), (b[2], b[3]), (b[4], b[5])), self.widths, self.centres, strict=True
        ):
            for x in (x0, (x0 + x1) / 2, x1):
                out.append((x, centre + width / 2, centre - width / 2))
        return tuple(out)


class Iso3888Part1Centreline(Iso3888Centreline):
    """The centre line of the ISO 3888-1 lanes (quintic transitions over sections 2 and 4)."""

    def __init__(
        self, vehicle_width: float = 1.8, lead_in: float = 100.0, run_out: float = 60.0
    ) -> None:
        super().__init__(vehicle_width, lead_in, run_out)
        self.part1 = Iso3888Part1Layout(vehicle_width)
        self.name = "iso3888-1-centreline"
        b = ISO3888_1_BOUNDARIES
        self.boundaries = b
        self.x_end = b[5] + float(run_out)
        y1, y3, y5 = self.part1.centres
        self._ramps = ((b[1], b[2], y1, y3), (b[3], b[4], y3, y5))
        inner = tuple(Section(str(i + 1), b[i], b[i + 1]) for i in range(5))
        self.sections = (
            Section("lead-in", self.x_start, b[0]),
            *inner,
            Section("run-out", b[5], self.x_end),
        )
