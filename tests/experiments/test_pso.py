"""The PSO itself on analytic functions: convergence, bounds, bit-identical resume."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from hilbench.errors import ConfigError
from hilbench.experiments.pso import (
    FloatArray,
    PsoSettings,
    init_swarm,
    load_checkpoint,
    pso_step,
    save_checkpoint,
)

LO = [-5.0, -5.0, -5.0]
HI = [5.0, 5.0, 5.0]
TARGET = np.array([1.0, -2.0, 0.5])


def sphere(x: FloatArray) -> FloatArray:
    out: FloatArray = np.sum((x - TARGET) ** 2, axis=1)
    return out


def test_pso_converges_on_a_sphere_and_stays_in_bounds() -> None:
    s = PsoSettings(particles=16, iterations=60, w=0.7, c1=1.5, c2=1.5, seed=3)
    st = init_swarm(s, LO, HI)
    for _ in range(s.iterations):
        pso_step(st, s, sphere)
        assert np.all(st.x >= LO) and np.all(st.x <= HI)
    assert st.gbest_f < 1e-3
    np.testing.assert_allclose(st.gbest_x, TARGET, atol=0.05)
    best = [h["best"] for h in st.history]
    assert all(b2 <= b1 for b1, b2 in itertools.pairwise(best))  # type: ignore[operator]


def test_start_point_is_particle_zero() -> None:
    s = PsoSettings(particles=4, iterations=1, seed=0)
    st = init_swarm(s, LO, HI, start=[1.0, 2.0, 9.0])
    np.testing.assert_array_equal(st.x[0], [1.0, 2.0, 5.0])  # clipped into the box


def test_checkpoint_resume_is_bit_identical(tmp_path: Path) -> None:
    s = PsoSettings(particles=6, iterations=8, seed=11)
    full = init_swarm(s, LO, HI)
    for _ in range(8):
        pso_step(full, s, sphere)
    part = init_swarm(s, LO, HI)
    for _ in range(3):
        pso_step(part, s, sphere)
    ck = tmp_path / "ck.json"
    save_checkpoint(ck, part, {"note": "x"})
    meta, resumed = load_checkpoint(ck)
    assert meta == {"note": "x"}
    for _ in range(5):
        pso_step(resumed, s, sphere)
    assert resumed.gbest_f == full.gbest_f
    np.testing.assert_array_equal(resumed.x, full.x)
    np.testing.assert_array_equal(resumed.gbest_x, full.gbest_x)
    assert resumed.history == json.loads(json.dumps(full.history))


def test_checkpoint_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        load_checkpoint(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"kind": "other"}', encoding="utf-8")
    with pytest.raises(ConfigError, match="not a hilbench tune checkpoint"):
        load_checkpoint(bad)
    with pytest.raises(ConfigError, match="--particles"):
        PsoSettings(particles=0)
