"""G's tanh double lane change."""

from __future__ import annotations

import numpy as np
import pytest

from hilbench.errors import ConfigError
from hilbench.track import TanhDoubleLaneChange, Track


def g_formula(x: np.ndarray) -> np.ndarray:
    z1 = 2.4 / 25 * (x - 27.19) - 1.2
    z2 = 2.4 / 21.95 * (x - 56.46) - 1.2
    out: np.ndarray = 4.05 / 2 * (1 + np.tanh(z1)) - 5.7 / 2 * (1 + np.tanh(z2))
    return out


def test_matches_g_formula_and_sections() -> None:
    t = TanhDoubleLaneChange()
    assert isinstance(t, Track)
    xs = np.linspace(-100.0, 180.0, 2801)
    np.testing.assert_allclose(t.y(xs), g_formula(xs), atol=1e-12)
    assert (t.x_start, t.x_end) == (-100.0, 180.0)
    assert [(s.name, s.x0, s.x1) for s in t.sections] == [
        ("lead-in", -100.0, 0.0),
        ("change-1", 0.0, 50.0),
        ("change-2", 50.0, 100.0),
        ("run-out", 100.0, 180.0),
    ]
    assert float(t.y(180.0)) == pytest.approx(4.05 - 5.7, abs=1e-6)


def test_heading_and_curvature_are_the_derivatives() -> None:
    t = TanhDoubleLaneChange(lead_in=150.0, run_out=10.0)
    assert t.x_start == -150.0 and t.x_end == 130.0
    xs = np.linspace(-20.0, 130.0, 1501)
    h = 1e-3
    y_m, y_0, y_p = t.y(xs - h), t.y(xs), t.y(xs + h)
    d1 = (y_p - y_m) / (2 * h)
    d2 = (y_p - 2 * y_0 + y_m) / h**2
    np.testing.assert_allclose(np.tan(t.heading(xs)), d1, atol=1e-7)
    np.testing.assert_allclose(t.curvature(xs), d2 / (1 + d1**2) ** 1.5, atol=2e-6)
    peak = np.max(np.abs(t.curvature(np.linspace(50.0, 100.0, 50001))))
    assert peak == pytest.approx(0.02713, abs=1e-4)


def test_negative_run_out_raises() -> None:
    with pytest.raises(ConfigError, match="run_out"):
        TanhDoubleLaneChange(run_out=-5.0)
