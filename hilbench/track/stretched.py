"""The ISO 3888-2 lane offsets with transitions long enough for a car to follow.

When no path through the ISO 3888-2 gates is followable at the scenario's speed (for w = 1.8 m
and mu = 0.85 none exists above about 65 km/h at 0.8 mu g, see ``Iso3888Followable``), the
followable variant keeps the lanes' centres and the lengths of sections 1, 3 and 5, and
stretches the two quintic transitions (sections 2 and 4) until the path asks at most
``margin mu g`` of lateral acceleration and at most ``steer_rate_max`` of kinematic
front-wheel-angle rate at the speed.  For a quintic smoothstep of height h over length L:
max |y''| = (10 / sqrt 3) h / L^2 and max |y'''| = 60 h / L^3, so

    L >= sqrt(10/sqrt(3) h v^2 / a_max)   and   L >= (60 h wheelbase v / steer_rate_max)^(1/3).
"""

from __future__ import annotations

import math

from hilbench.track.base import Section
from hilbench.track.iso3888 import DLC_BOUNDARIES, Iso3888Centreline

__all__ = ["StretchedLaneChange", "transition_length"]

_QUINTIC_Y2 = 10.0 / math.sqrt(3.0)  # max |P''| of the quintic smoothstep
_QUINTIC_Y3 = 60.0  # max |P'''|


def transition_length(
    height: float, speed: float, accel_max: float, *, steer_rate_max: float | None, wheelbase: float
) -> float:
    """The shortest quintic transition of ``height`` m within both limits at ``speed`` m/s."""
    h = abs(height)
    length = math.sqrt(_QUINTIC_Y2 * h * speed**2 / accel_max)
    if steer_rate_max is not None:
        length = max(length, (_QUINTIC_Y3 * h * wheelbase * speed / steer_rate_max) ** (1 / 3))
    return length


class StretchedLaneChange(Iso3888Centreline):
    """ISO 3888-2 centreline shape with sections 2 and 4 stretched to be followable.

    Sections keep their names "1".."5"; their boundaries move (section 1 still starts at
    x = 0).  ``feasible`` is always True; ``gates_kept`` is False.
    """

    gates_kept = False
    feasible = True

    def __init__(
        self,
        vehicle_width: float = 1.8,
        lead_in: float = 100.0,
        run_out: float = 60.0,
        *,
        speed_mps: float,
        mu: float,
        margin: float = 0.8,
        g: float = 9.81,
        steer_rate_max: float | None = 0.296,
        wheelbase: float = 2.578,
    ) -> None:
        super().__init__(vehicle_width, lead_in, run_out)
        self.name = "iso3888-followable"
        self.accel_limit = margin * mu * g
        y1, y3, y5 = self.layout.centres
        b = DLC_BOUNDARIES

        def span(section: float, rise: float) -> float:
            """The section's length, or the transition's if that needs more."""
            need = transition_length(
                rise,
                speed_mps,
                self.accel_limit,
                steer_rate_max=steer_rate_max,
                wheelbase=wheelbase,
            )
            return max(section, need)

        l2 = span(b[2] - b[1], y3 - y1)
        l4 = span(b[4] - b[3], y5 - y3)
        x = [b[0], b[1]]
        x.append(x[-1] + l2)
        x.append(x[-1] + (b[3] - b[2]))
        x.append(x[-1] + l4)
        x.append(x[-1] + (b[5] - b[4]))
        self.boundaries = tuple(x)
        self.x_end = x[5] + float(run_out)
        self._ramps = ((x[1], x[2], y1, y3), (x[3], x[4], y3, y5))
        inner = tuple(Section(str(i + 1), x[i], x[i + 1]) for i in range(5))
        self.sections = (
            Section("lead-in", self.x_start, x[0]),
            *inner,
            Section("run-out", x[5], self.x_end),
        )

    def peak_lateral_accel(self, speed: float) -> float:
        """v^2 max |curvature| over the two transitions, m/s^2."""
        import numpy as np

        xs = np.linspace(self.boundaries[0], self.boundaries[5], 20001)
        return float(speed * speed * np.max(np.abs(self.curvature(xs))))
