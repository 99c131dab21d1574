"""Without delay, every built-in controller tracks the followable path generated for the speed
within 5 cm mean at every speed and Ts of the robustness study, with its default horizons."""

from __future__ import annotations

import pytest

from hilbench.control.registry import CONTROLLERS
from hilbench.scenario.load import scenario_from_text
from hilbench.sim.runner import simulate

BASE = """
speed_kmh: 80.0
track: {kind: iso3888-followable}
delay: {kind: none}
"""


@pytest.mark.slow
@pytest.mark.parametrize("ts", [0.01, 0.02, 0.05])
@pytest.mark.parametrize("kmh", [40.0, 80.0, 120.0])
def test_defaults_track_within_5_cm_without_delay(kmh: float, ts: float) -> None:
    for kind in sorted(CONTROLLERS):
        scn = scenario_from_text(
            BASE,
            source="defaults",
            overrides={"speed_kmh": kmh, "ts_s": ts, "controller.kind": kind},
        )
        assert scn.controller.np is None and scn.controller.np_s is None  # the defaults
        m = simulate(scn, include_timing=False).metrics
        err = m["tracking_error_m"]
        assert isinstance(err, dict)
        assert m["solver_failures"] == 0, kind
        assert err["mean"] < 0.05, f"{kind} at {kmh} km/h, Ts {ts}: mean {err['mean']:.4f} m"
