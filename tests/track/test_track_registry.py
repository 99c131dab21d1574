"""Tracks by name."""

from __future__ import annotations

from pathlib import Path

import pytest

from hilbench.errors import ConfigError
from hilbench.scenario.model import TrackConfig
from hilbench.track import (
    Iso3888Centreline,
    Iso3888Followable,
    TanhDoubleLaneChange,
    Track,
    make_track,
    register_track,
    track_kinds,
)


def test_make_track_by_kind() -> None:
    cfg = TrackConfig(lead_in_m=150.0, run_out_m=30.0, vehicle_width_m=1.6)
    c = make_track(cfg, speed_mps=20.0, mu=0.85).graph
    assert isinstance(c, Iso3888Centreline)
    assert (c.x_start, c.x_end) == (-150.0, 91.0)
    assert c.layout.vehicle_width == 1.6
    t = make_track(cfg.model_copy(update={"kind": "tanh"}), speed_mps=20.0, mu=0.85).graph
    assert isinstance(t, TanhDoubleLaneChange) and t.x_end == 150.0
    f = make_track(
        cfg.model_copy(update={"kind": "iso3888-followable"}), speed_mps=15.0, mu=0.85
    ).graph
    assert isinstance(f, Iso3888Followable)
    assert f.speed_mps == 15.0 and f.accel_limit == pytest.approx(0.8 * 0.85 * 9.81)
    assert f.layout.vehicle_width == 1.6


def test_kinds_and_unknown_kind() -> None:
    assert track_kinds() == (
        "circle",
        "commonroad",
        "iso3888-1-centreline",
        "iso3888-centreline",
        "iso3888-followable",
        "opendrive",
        "tanh",
        "waypoints",
    )
    bogus = TrackConfig.model_construct(kind="figure-eight")
    with pytest.raises(ConfigError, match=r"track\.kind: expected one of"):
        make_track(bogus, speed_mps=20.0, mu=0.85)


def test_register_track() -> None:
    def straight(cfg: TrackConfig, speed: float, mu: float) -> Track:
        return Iso3888Centreline(lead_in=cfg.lead_in_m, run_out=0.0)

    register_track("test-straight", straight)
    try:
        bogus = TrackConfig.model_construct(kind="test-straight")
        path = make_track(bogus, speed_mps=1.0, mu=1.0)  # a y(x) track, adapted
        assert path.graph is not None and path.graph.x_end == 61.0
        assert path.s_end == pytest.approx(path.length) and path.length > 100.0
    finally:
        from hilbench.track import registry

        registry._REGISTRY.pop("test-straight")


def test_shared_track_is_built_once_per_configuration(tmp_path: object) -> None:
    from hilbench.track import shared_track

    cfg = TrackConfig(lead_in_m=150.0, run_out_m=30.0, vehicle_width_m=1.6)
    a = shared_track(cfg, speed_mps=20.0, mu=0.85)
    assert shared_track(cfg, speed_mps=20.0, mu=0.85) is a
    # another speed, friction or configuration: another path (followable depends on both)
    fol = cfg.model_copy(update={"kind": "iso3888-followable"})
    f1 = shared_track(fol, speed_mps=15.0, mu=0.85)
    assert shared_track(fol, speed_mps=25.0, mu=0.85) is not f1
    assert shared_track(fol, speed_mps=15.0, mu=0.5) is not f1
    assert (
        shared_track(cfg.model_copy(update={"lead_in_m": 100.0}), speed_mps=20.0, mu=0.85) is not a
    )
    # the same numbers as a fresh build
    fresh = make_track(cfg, speed_mps=20.0, mu=0.85)
    assert fresh is not a and (fresh.s_start, fresh.s_end) == (a.s_start, a.s_end)


def test_a_replaced_factory_is_not_served_from_the_cache() -> None:
    from hilbench.track import shared_track
    from hilbench.track.registry import _REGISTRY

    cfg = TrackConfig(kind="tanh")
    before = shared_track(cfg, speed_mps=20.0, mu=0.85)
    original = _REGISTRY["tanh"]
    try:
        register_track("tanh", lambda c, v, mu: TanhDoubleLaneChange(run_out=90.0))
        assert shared_track(cfg, speed_mps=20.0, mu=0.85) is not before
    finally:
        register_track("tanh", original)


def test_built_in_cores_share_the_track_a_plugin_gets_its_own(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A plugin may do anything with its track; the built-in cores share theirs."""
    from hilbench.core import build
    from hilbench.scenario import load_scenario
    from tests.helpers import PAPER
    from tests.plugins.conftest import write_scenario

    scn = load_scenario(PAPER)
    sbw_track = build.build_sbw(scn)[1]
    assert build.build_vcu(scn).controller.frame.path is sbw_track  # type: ignore[attr-defined]
    plug = load_scenario(write_scenario(tmp_path))
    shared: list[str] = []
    real = build.shared_track  # type: ignore[attr-defined]

    def spy(cfg: TrackConfig, *, speed_mps: float, mu: float) -> object:
        shared.append(cfg.kind)
        return real(cfg, speed_mps=speed_mps, mu=mu)

    monkeypatch.setattr(build, "shared_track", spy)
    build.build_vcu(plug)
    assert shared == []  # the plugin's VCU built its own
    build.build_sbw(plug)
    assert shared == [plug.track.kind]
