"""The compiled centre-line lookups (hilbench.kernels) equal the numpy form to rounding, on
every ISO 3888 centre line that uses the two-transition smoothstep."""

from __future__ import annotations

import numpy as np
import pytest

from hilbench import kernels
from hilbench.track.iso3888 import Iso3888Centreline
from hilbench.track.iso3888_1 import Iso3888Part1Centreline

pytestmark = pytest.mark.skipif(
    not kernels.enabled(), reason="numba not installed (the fast extra): nothing compiled to test"
)


@pytest.mark.parametrize("make", [Iso3888Centreline, Iso3888Part1Centreline])
def test_compiled_lookups_equal_numpy(make: type, monkeypatch: pytest.MonkeyPatch) -> None:
    track = make()
    xs = np.linspace(track.x_start - 5.0, track.x_end + 5.0, 4001)
    fast = (track.reference(xs), track.y(xs), track.heading(xs), track.curvature(xs))
    scalar = (track.y(30.0), track.curvature(30.0))
    monkeypatch.setattr(kernels, "enabled", lambda: False)
    slow = (track.reference(xs), track.y(xs), track.heading(xs), track.curvature(xs))
    assert np.abs(slow[0][2]).max() > 0.01  # the transitions are in the range
    for got, want in zip(fast[1:], slow[1:], strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)
    for got, want in zip(fast[0], slow[0], strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)
    assert np.shape(scalar[0]) == () and np.shape(scalar[1]) == ()
    np.testing.assert_allclose(scalar, (track.y(30.0), track.curvature(30.0)), rtol=1e-13)
