"""Steer-by-wire actuator: designed step response, angle and rate limits, load rejection."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import signal

from hilbench.errors import ConfigError
from hilbench.vehicle import SteerByWire, VehicleParams

DT = 1e-3


def _step(
    params: VehicleParams, target_deg: float, duration: float, load: float = 0.0
) -> dict[str, np.ndarray]:
    sbw = SteerByWire(params)
    sbw.reset()
    delta, rate, ref = [], [], []
    for _ in range(round(duration / DT)):
        sbw.advance(math.radians(target_deg), DT, dt=DT, load_torque=load)
        delta.append(sbw.delta)
        rate.append(sbw.delta_rate)
        ref.append(sbw.reference_delta)
    t = DT * np.arange(1, len(delta) + 1)
    return {"t": t, "delta": np.degrees(delta), "rate": np.degrees(rate), "ref": np.degrees(ref)}


def _rise_and_overshoot(t: np.ndarray, y: np.ndarray, final: float) -> tuple[float, float]:
    t10 = float(t[np.argmax(y >= 0.1 * final)])
    t90 = float(t[np.argmax(y >= 0.9 * final)])
    return t90 - t10, float(y.max() / final - 1.0)


def test_linear_design_bandwidth_12hz() -> None:
    """Reference -> pinion angle transfer (no limits): -3 dB at 12 Hz, no resonance peak."""
    p = VehicleParams()
    g = SteerByWire(p).gains
    num = [g.b * g.kp, g.ki]
    den = [p.steer_inertia, p.steer_damping + g.kd, g.kp, g.ki]
    w, h = signal.freqs(num, den, worN=np.logspace(0, 4, 20000))
    mag = np.abs(h)
    bandwidth_hz = w[np.argmax(mag < 1.0 / math.sqrt(2.0))] / (2.0 * math.pi)
    assert bandwidth_hz == pytest.approx(12.0, abs=0.2)
    assert mag.max() < 1.0 + 1e-6
    assert all(np.roots(den).real < 0.0)


def test_small_step_matches_second_order_design() -> None:
    """Unsaturated step: zeta 0.707, wn 2 pi 12 -> 4.3 % overshoot, 10-90 % rise 28 ms."""
    p = dataclasses.replace(VehicleParams(), max_handwheel_rate=1e3, motor_torque_max=1e6)
    out = _step(p, 2.0, 0.3)
    rise, overshoot = _rise_and_overshoot(out["t"], out["delta"], 2.0)
    assert rise == pytest.approx(0.028, abs=0.003)
    assert overshoot == pytest.approx(0.043, abs=0.006)
    assert out["delta"][-1] == pytest.approx(2.0, abs=1e-4)


def test_two_degree_step_with_default_limits() -> None:
    """Default rate limit (500 deg/s handwheel = 27.8 deg/s wheel): 2 deg is a 72 ms ramp."""
    p = VehicleParams()
    out = _step(p, 2.0, 0.4)
    rise, overshoot = _rise_and_overshoot(out["t"], out["delta"], 2.0)
    t90 = float(out["t"][np.argmax(out["delta"] >= 1.8)])
    assert rise == pytest.approx(0.061, abs=0.005)
    assert t90 == pytest.approx(0.086, abs=0.005)
    assert 0.0 < overshoot < 0.025
    assert out["delta"][-1] == pytest.approx(2.0, abs=1e-3)


def test_angle_and_rate_limits() -> None:
    p = VehicleParams()
    out = _step(p, 25.0, 1.0)
    limit_rate = math.degrees(p.max_handwheel_rate / p.steering_ratio)
    assert np.abs(np.diff(out["ref"])).max() <= limit_rate * DT * (1.0 + 1e-9)
    assert out["ref"].max() == pytest.approx(10.0, abs=1e-12)
    assert out["delta"][-1] == pytest.approx(10.0, abs=1e-3)
    # The loop overshoots a ramp by its 4.3 % step overshoot, not more.
    assert out["delta"].max() < 10.0 * 1.01
    assert np.abs(out["rate"]).max() < limit_rate * 1.05
    assert np.abs(out["rate"]).max() > limit_rate * 0.99


def test_aligning_load_is_rejected_and_torque_limited() -> None:
    p = VehicleParams()
    sbw = SteerByWire(p)
    assert sbw.aligning_torque(3600.0) == pytest.approx(-3600.0 * 0.05 / 18.0)
    out = _step(p, 2.0, 1.0, load=-15.0)
    assert out["delta"][-1] == pytest.approx(2.0, abs=1e-3)
    # A load above the motor's torque cannot be held: the wheel is pushed back.
    weak = dataclasses.replace(p, motor_torque_max=5.0)
    pushed = _step(weak, 2.0, 1.0, load=-15.0)
    assert pushed["delta"][-1] < 0.0


def test_bad_inputs_raise() -> None:
    sbw = SteerByWire(VehicleParams())
    with pytest.raises(ConfigError):
        sbw.advance(math.nan, DT)
    with pytest.raises(ConfigError):
        sbw.advance(0.01, 0.0015, dt=DT)


def test_reset_off_centre_is_an_equilibrium() -> None:
    sbw = SteerByWire(VehicleParams())
    sbw.reset(math.radians(3.0))
    sbw.advance(math.radians(3.0), 0.5)
    assert sbw.delta == pytest.approx(math.radians(3.0), abs=1e-12)
    assert abs(sbw.delta_rate) < 1e-12
