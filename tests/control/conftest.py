"""Fixtures for controller tests: a simple smooth path and a linear 3-DOF 'plant'."""

from __future__ import annotations

import numpy as np
import pytest

from hilbench.control.model import ModelParams
from hilbench.track.base import FloatArray, Section


class SinePath:
    """y = A (1 - cos(2 pi x / L)) / 2 for x >= 0, straight before: smooth and followable."""

    name = "sine"
    x_start = -30.0
    x_end = 200.0
    sections: tuple[Section, ...] = (Section("all", -30.0, 200.0),)

    def __init__(self, amplitude: float = 2.0, length: float = 80.0) -> None:
        self.a, self.l = amplitude, length

    def y(self, x: FloatArray | float) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        return np.where(x > 0, self.a * (1 - np.cos(2 * np.pi * x / self.l)) / 2, 0.0)

    def heading(self, x: FloatArray | float) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        k = 2 * np.pi / self.l
        return np.where(x > 0, np.arctan(self.a * k * np.sin(k * x) / 2), 0.0)

    def curvature(self, x: FloatArray | float) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        k = 2 * np.pi / self.l
        d1 = self.a * k * np.sin(k * x) / 2
        d2 = self.a * k * k * np.cos(k * x) / 2
        return np.where(x > 0, d2 / (1 + d1**2) ** 1.5, 0.0)


@pytest.fixture
def path() -> SinePath:
    return SinePath()


@pytest.fixture
def params() -> ModelParams:
    return ModelParams(mass=1416, iz=1523, lf=1.016, lr=1.562, cf=96415, cr=80417)
