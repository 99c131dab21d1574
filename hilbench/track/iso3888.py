"""The ISO 3888-2 double lane change (the paper's Table 1): its gates and two reference paths.

Ground frame: x along the test lane (m), y to the left (m); the first lane change goes left.
Section boundaries x = 0, 12, 25.5, 36.5, 49, 61 (sections 1..5 of 12, 13.5, 11, 12.5, 12 m).
Lane widths for a vehicle of width w: w1 = 1.1 w + 0.25, w3 = w + 1, w5 = max(1.3 w + 0.25, 3);
lane centres y1 = 0, y3 = w1/2 + 1 + w3/2, y5 = (w5 - w1)/2 (right edges of lanes 1 and 5
aligned).  For w = 1.8: widths 2.23, 2.80, 3.00 m, y3 = 3.515 m, y5 = 0.385 m.

* :class:`Iso3888Centreline` is the centre line of the lanes (the paper's target), with quintic
  transitions over sections 2 and 4.
* :class:`Iso3888Followable` is a path through the same gates that a car can follow at a given
  speed, or the least demanding one if none can (see docs/track-and-delay.md).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from hilbench import kernels
from hilbench.errors import ConfigError
from hilbench.track import ramp_kernel
from hilbench.track.base import FloatArray, GraphTrack, Section
from hilbench.track.gated import Gate, GatedFit, UniformQuinticSpline, fit_gated_path, lane_gates

__all__ = [
    "DLC_BOUNDARIES",
    "Iso3888Centreline",
    "Iso3888Followable",
    "Iso3888Layout",
]

DLC_BOUNDARIES: tuple[float, ...] = (0.0, 12.0, 25.5, 36.5, 49.0, 61.0)
"""x of the section boundaries of the double lane change, m."""


def _as_array(x: FloatArray | float) -> FloatArray:
    return np.asarray(x, dtype=np.float64)


def smoothstep5(s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Quintic smoothstep P(s) = 10 s^3 - 15 s^4 + 6 s^5 on s clipped to [0, 1], with P', P''.

    P(0) = 0, P(1) = 1 and P', P'' vanish at both ends, so a transition built from it joins
    straight lines with continuous heading and curvature.
    """
    s = np.clip(s, 0.0, 1.0)
    p = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
    dp = 30.0 * s * s * (1.0 - s) ** 2
    ddp = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)
    return p, dp, ddp


@dataclass(frozen=True, slots=True)
class Iso3888Layout:
    """Lane widths and centres of ISO 3888-2 for a vehicle of width ``vehicle_width`` (m)."""

    vehicle_width: float = 1.8

    def __post_init__(self) -> None:
        if not (math.isfinite(self.vehicle_width) and self.vehicle_width > 0):
            raise ConfigError(f"vehicle_width: expected a width > 0 m, got {self.vehicle_width}")

    @property
    def widths(self) -> tuple[float, float, float]:
        """Lane widths (w1, w3, w5) of sections 1, 3, 5, m."""
        w = self.vehicle_width
        return 1.1 * w + 0.25, w + 1.0, max(1.3 * w + 0.25, 3.0)

    @property
    def centres(self) -> tuple[float, float, float]:
        """Lane centres (y1, y3, y5) of sections 1, 3, 5, m."""
        w1, w3, w5 = self.widths
        return 0.0, w1 / 2 + 1.0 + w3 / 2, (w5 - w1) / 2

    def gates(self) -> tuple[Gate, Gate, Gate]:
        """The three lanes as bounds on the vehicle centre: half = lane width/2 - w/2."""
        return lane_gates(DLC_BOUNDARIES, self.widths, self.centres, self.vehicle_width)


def _dlc_sections(x_start: float, x_end: float) -> tuple[Section, ...]:
    b = DLC_BOUNDARIES
    inner = tuple(Section(str(i + 1), b[i], b[i + 1]) for i in range(5))
    return (Section("lead-in", x_start, b[0]), *inner, Section("run-out", b[5], x_end))


def _check_lengths(lead_in: float, run_out: float) -> None:
    if not (math.isfinite(lead_in) and lead_in >= 0):
        raise ConfigError(f"lead_in: expected a length >= 0 m, got {lead_in}")
    if not (math.isfinite(run_out) and run_out >= 0):
        raise ConfigError(f"run_out: expected a length >= 0 m, got {run_out}")


class Iso3888Centreline(GraphTrack):
    """The centre line of the ISO 3888-2 lanes: the paper's target path.

    y = y1 = 0 on the lead-in and section 1, y3 in section 3, y5 in section 5 and the run-out;
    over sections 2 and 4: y = ya + (yb - ya) P((x - xa) / (xb - xa)) with the quintic
    smoothstep P (zero slope and curvature at both ends).  Peak |curvature| for w = 1.8:
    0.1050 1/m in section 2, 0.1095 1/m in section 4 (51.8 / 54.1 m/s^2 at 80 km/h, 116.6 /
    121.6 m/s^2 at 120 km/h): far above mu g, as the paper's target is the centre line.
    """

    def __init__(
        self, vehicle_width: float = 1.8, lead_in: float = 100.0, run_out: float = 60.0
    ) -> None:
        _check_lengths(lead_in, run_out)
        self.layout = Iso3888Layout(vehicle_width)
        self.name = "iso3888-centreline"
        self.x_start = -float(lead_in)
        self.x_end = DLC_BOUNDARIES[5] + float(run_out)
        self.sections = _dlc_sections(self.x_start, self.x_end)
        y1, y3, y5 = self.layout.centres
        b = DLC_BOUNDARIES
        # (xa, xb, ya, yb) of the two transitions
        self._ramps = ((b[1], b[2], y1, y3), (b[3], b[4], y3, y5))

    def _ramp_arrays(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(xa, 1 / length) as (2, 1) columns and the (3, 2) weights of P, P', P'' in y, y',
        y'' of the two transitions; rebuilt when ``_ramps`` is replaced (subclasses)."""
        cached: tuple[object, tuple[FloatArray, FloatArray, FloatArray]] | None = getattr(
            self, "_ramp_cache", None
        )
        if cached is not None and cached[0] is self._ramps:
            return cached[1]
        r = np.array(self._ramps, dtype=np.float64)  # (2, 4): xa, xb, ya, yb
        length = r[:, 1] - r[:, 0]
        rise = r[:, 3] - r[:, 2]
        arrays = (
            r[:, :1].copy(),
            (1.0 / length)[:, None],
            np.stack([rise, rise / length, rise / length**2]),
        )
        self._ramp_cache = (self._ramps, arrays)
        return arrays

    def _ramp_table(self) -> FloatArray:
        """``_ramps`` as an (n, 4) array (cached like ``_ramp_arrays``)."""
        cached: tuple[object, FloatArray] | None = getattr(self, "_ramp_table_cache", None)
        if cached is not None and cached[0] is self._ramps:
            return cached[1]
        table = np.array(self._ramps, dtype=np.float64)
        self._ramp_table_cache = (self._ramps, table)
        return table

    def _derivs(self, x: FloatArray | float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """y, y', y'' at ``x``: both transitions as one (2, n) evaluation of the smoothstep
        (the controller calls this every step on its horizon's points)."""
        xs = _as_array(x)
        if kernels.enabled():
            y, dy, ddy = ramp_kernel.ramp_derivs(xs.reshape(-1), self._ramp_table())
            return y.reshape(xs.shape), dy.reshape(xs.shape), ddy.reshape(xs.shape)
        xa, inv_len, w = self._ramp_arrays()
        s = np.clip((xs.reshape(1, -1) - xa) * inv_len, 0.0, 1.0)  # (2, n)
        s2 = s * s
        t = 1.0 - s
        p = s2 * s * (10.0 + s * (6.0 * s - 15.0))
        dp = 30.0 * s2 * (t * t)
        ddp = 60.0 * s * t * (1.0 - 2.0 * s)
        y = (w[0] @ p + self._ramps[0][2]).reshape(xs.shape)
        return y, (w[1] @ dp).reshape(xs.shape), (w[2] @ ddp).reshape(xs.shape)

    def reference(self, x: FloatArray | float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(y, heading, curvature) at ``x`` in one evaluation (the controller's lookup).

        Element for element the same numbers as :meth:`y`, :meth:`heading`, :meth:`curvature`.
        """
        if kernels.enabled():
            xs = _as_array(x)
            if xs.ndim == 1:  # the controller's horizon: no reshapes
                return ramp_kernel.ramp_reference(xs, self._ramp_table())
            y, heading, curv = ramp_kernel.ramp_reference(xs.reshape(-1), self._ramp_table())
            return y.reshape(xs.shape), heading.reshape(xs.shape), curv.reshape(xs.shape)
        return super().reference(x)


@functools.lru_cache(maxsize=32)
def _followable_fit(
    width: float,
    span_in: float,
    span_out: float,
    curvature_max: float,
    curvature_rate_max: float | None,
    knot: float,
) -> GatedFit:
    """Cached :func:`fit_gated_path` for the DLC (sweeps rebuild the same track often)."""
    centre = Iso3888Centreline(width, span_in, span_out)
    fit = fit_gated_path(
        x0=-span_in,
        x1=DLC_BOUNDARIES[5] + span_out,
        knot=knot,
        gates=centre.layout.gates(),
        target=centre.y,
        curvature_max=curvature_max,
        curvature_rate_max=curvature_rate_max,
    )
    fit.spline.coef.setflags(write=False)
    return fit


class Iso3888Followable:
    """A path through the ISO 3888-2 gates that a car can follow at ``speed_mps``.

    The path is a uniform quintic B-spline (knots every ``knot_m``; C4, so heading, curvature
    and curvature rate are continuous), y = 0 before x = -min(lead_in, 40) and constant after
    x = 61 + min(run_out, 40).  Its coefficients come from two linear programs (HiGHS) using
    the small-slope bounds |curvature| <= |y''| and |d curvature/dx| ~ |y'''|:

    1. the least demand ratio s* = min max(v^2 |y''| / a_max, |y'''| / j_max) over paths that
       keep the vehicle centre inside every gate (|y - lane centre| <= lane width/2 - w/2, with
       a 1 mm guard band), where a_max = margin mu g and j_max = steer_rate_max /
       (wheelbase v) is the curvature rate per metre that a kinematic front-wheel-angle rate
       limit allows (``steer_rate_max=None`` drops that term);
    2. among the paths with ratio s = max(0.995, 1.01 s*), the one with the least total
       curvature variation (integral of |y'''|, i.e. the least steering travel; curvature
       comes out trapezoidal, clothoid-like), plus 1e-3 x the integral of |y - y_centreline|
       to settle the free levels on the straights.

    s* <= 0.985 means a path within 99.5 % of both limits exists and this is it.  Otherwise
    no path through the gates is feasible at this speed: the gates are kept, the path asks
    for 1.01 s* times the limits, and :attr:`feasible` is False.  For w = 1.8, mu 0.85,
    margin 0.8: s* = 1.54 at 80 km/h (10.4 m/s^2), 3.43 at 120 km/h (23.1 m/s^2); without the
    rate term the lateral-acceleration bound alone is 10.0 m/s^2 at 80 km/h (feasible up to
    65 km/h).  See docs/track-and-delay.md.
    """

    def __init__(
        self,
        vehicle_width: float = 1.8,
        lead_in: float = 100.0,
        run_out: float = 60.0,
        speed_mps: float = 80.0 / 3.6,
        mu: float = 0.85,
        margin: float = 0.8,
        g: float = 9.81,
        *,
        steer_rate_max: float | None = 0.296,
        wheelbase: float = 2.578,
        knot_m: float = 1.0,
    ) -> None:
        _check_lengths(lead_in, run_out)
        for label, val in (
            ("speed_mps", speed_mps),
            ("mu", mu),
            ("margin", margin),
            ("g", g),
            ("wheelbase", wheelbase),
            ("knot_m", knot_m),
        ):
            if not (math.isfinite(val) and val > 0):
                raise ConfigError(f"{label}: expected a number > 0, got {val}")
        if steer_rate_max is not None and not (
            math.isfinite(steer_rate_max) and steer_rate_max > 0
        ):
            raise ConfigError(f"steer_rate_max: expected a rate > 0 rad/s, got {steer_rate_max}")
        self.layout = Iso3888Layout(vehicle_width)
        self.name = "iso3888-followable"
        self.x_start = -float(lead_in)
        self.x_end = DLC_BOUNDARIES[5] + float(run_out)
        self.sections = _dlc_sections(self.x_start, self.x_end)
        self.speed_mps = float(speed_mps)
        self.accel_limit = margin * mu * g
        """The lateral-acceleration limit margin mu g, m/s^2."""
        self.curvature_rate_limit = (
            None if steer_rate_max is None else steer_rate_max / (wheelbase * self.speed_mps)
        )
        """j_max: the limit on |d curvature / dx|, 1/m^2 (None: not constrained)."""
        fit = _followable_fit(
            float(vehicle_width),
            min(float(lead_in), 40.0),
            min(float(run_out), 40.0),
            self.accel_limit / self.speed_mps**2,
            self.curvature_rate_limit,
            float(knot_m),
        )
        self.spline: UniformQuinticSpline = fit.spline
        self.min_demand_ratio = fit.min_ratio
        """s*: the least demand ratio of any path through the gates (<= 1: feasible)."""
        self.demand_ratio = fit.ratio
        """The demand ratio the path was built with."""
        self.wheelbase = float(wheelbase)
        self.feasible = self.peak_lateral_accel(self.speed_mps) <= self.accel_limit
        """True when the peak lateral acceleration at ``speed_mps`` is <= margin mu g."""

    def y(self, x: FloatArray | float) -> FloatArray:
        """Reference lateral position y_ref(x), m."""
        return self.spline.eval(_as_array(x), 0)

    def heading(self, x: FloatArray | float) -> FloatArray:
        """Reference heading atan(dy/dx), rad."""
        return np.arctan(self.spline.eval(_as_array(x), 1))

    def curvature(self, x: FloatArray | float) -> FloatArray:
        """Signed curvature y'' / (1 + y'^2)^1.5, 1/m."""
        xs = _as_array(x)
        dy = self.spline.eval(xs, 1)
        out: FloatArray = self.spline.eval(xs, 2) / (1.0 + dy * dy) ** 1.5
        return out

    def reference(self, x: FloatArray | float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(y, heading, curvature) at ``x`` with one evaluation per derivative (the controller's
        lookup); element for element the same numbers as the three methods."""
        xs = _as_array(x)
        y, dy, ddy = self.spline.eval_many(xs, (0, 1, 2))
        curv: FloatArray = ddy / (1.0 + dy * dy) ** 1.5
        return y, np.arctan(dy), curv

    def curvature_rate(self, x: FloatArray | float) -> FloatArray:
        """d curvature / dx = y''' / (1 + y'^2)^1.5 - 3 y' y''^2 / (1 + y'^2)^2.5, 1/m^2."""
        xs = _as_array(x)
        d1, d2, d3 = (self.spline.eval(xs, nu) for nu in (1, 2, 3))
        q = 1.0 + d1 * d1
        out: FloatArray = d3 / q**1.5 - 3.0 * d1 * d2 * d2 / q**2.5
        return out

    def _grid(self) -> FloatArray:
        return np.arange(self.spline.x0, self.spline.x1 + 0.005, 0.01)

    def peak_curvature(self) -> float:
        """max |curvature| over the curved part of the path (1 cm grid), 1/m."""
        return float(np.max(np.abs(self.curvature(self._grid()))))

    def peak_lateral_accel(self, speed: float) -> float:
        """v^2 max|curvature| at ``speed`` (m/s): the lateral acceleration the path asks, m/s^2."""
        return speed * speed * self.peak_curvature()

    def peak_steer_rate(self, speed: float) -> float:
        """Kinematic front-wheel-angle rate wheelbase v max|d curvature/dx| at ``speed``, rad/s."""
        return self.wheelbase * speed * float(np.max(np.abs(self.curvature_rate(self._grid()))))
