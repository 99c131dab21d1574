"""The DBC itself: strict load, layout rules, resolutions, value tables in sync with the code."""

from __future__ import annotations

from enum import IntEnum

import cantools
import pytest
from cantools.database.can import Database

from hilbench.bus import GwFault, NodeId, NodeState, SafeReaction, TickPhase, load_database
from hilbench.bus.codec import _CLASSES
from hilbench.bus.messages import E2EMessage
from tests.helpers import DBC


@pytest.fixture(scope="module")
def db() -> Database:
    loaded = cantools.database.load_file(str(DBC), strict=True)
    assert isinstance(loaded, Database)
    return loaded


def test_loads_strict_and_via_codec(db: Database) -> None:
    assert load_database(DBC) is load_database(str(DBC))  # cached
    assert {m.name for m in db.messages} == set(_CLASSES)
    assert [n.name for n in db.nodes] == ["VCU", "GW", "SBW"]
    assert len({m.frame_id for m in db.messages}) == len(db.messages)


def test_fd_only_for_the_target_angle(db: Database) -> None:
    fd = {m.name for m in db.messages if m.is_fd}
    assert fd == {"VCU_TargetAngle", "SBW_TargetAngle"}
    assert all(m.length <= 8 for m in db.messages if not m.is_fd)


def test_target_angle_layouts_identical(db: Database) -> None:
    vcu = db.get_message_by_name("VCU_TargetAngle")
    sbw = db.get_message_by_name("SBW_TargetAngle")
    key = [
        (s.name, s.start, s.length, s.is_signed, s.scale, s.offset, s.minimum, s.maximum)
        for s in vcu.signals
    ]
    assert key == [
        (s.name, s.start, s.length, s.is_signed, s.scale, s.offset, s.minimum, s.maximum)
        for s in sbw.signals
    ]
    assert vcu.length == sbw.length == 12
    assert vcu.dbc is not None and sbw.dbc is not None
    assert vcu.dbc.attributes["E2EDataId"].value == sbw.dbc.attributes["E2EDataId"].value


def test_every_frame_is_e2e_protected_and_ends_with_crc(db: Database) -> None:
    for m in db.messages:
        cls = _CLASSES[m.name][0]
        assert issubclass(cls, E2EMessage), m.name
        crc = m.get_signal_by_name("CRC")
        assert crc.start == 8 * (m.length - 1) and crc.length == 8, m.name
        assert m.get_signal_by_name("AliveCounter").length == 4, m.name
        assert m.dbc is not None and "E2EDataId" in m.dbc.attributes, m.name


def test_state_frames_share_one_layout_of_counter_and_crc(db: Database) -> None:
    """The six VEH_* frames of a sample are tied by equal alive counters (docs/can.md)."""
    veh = [m for m in db.messages if m.name.startswith("VEH_")]
    assert len(veh) == 6
    for m in veh:
        alive = m.get_signal_by_name("AliveCounter")
        assert (m.length, alive.start) == (8, 52), m.name
        assert max(s.start + s.length for s in m.signals if s.name != "AliveCounter") <= 64


def test_ranges_fit_the_raw_integers(db: Database) -> None:
    for m in db.messages:
        for s in m.signals:
            lo_raw = -(1 << (s.length - 1)) if s.is_signed else 0
            hi_raw = (1 << (s.length - 1)) - 1 if s.is_signed else (1 << s.length) - 1
            assert s.minimum is not None and s.maximum is not None, (m.name, s.name)
            assert s.minimum >= lo_raw * s.scale + s.offset - 1e-9, (m.name, s.name)
            assert s.maximum <= hi_raw * s.scale + s.offset + 1e-9, (m.name, s.name)


@pytest.mark.parametrize(
    ("frame", "signal", "resolution"),
    [
        ("VEH_Position", "X", 1e-4),
        ("VEH_Position", "Y", 1e-4),
        ("VEH_Heading", "Psi", 1e-7),
        ("VEH_Lateral", "YawRate", 1e-6),
        ("VEH_Velocity", "Vx", 1e-6),
        ("VEH_Lateral", "Vy", 1e-6),
        ("VEH_Steering", "Delta", 1e-7),
        ("VEH_Steering", "DeltaRate", 1e-6),
        ("VCU_TargetAngle", "TargetAngle", 1e-7),
        ("VEH_Stamp", "Ay", 1e-4),
    ],
)
def test_resolutions(db: Database, frame: str, signal: str, resolution: float) -> None:
    assert db.get_message_by_name(frame).get_signal_by_name(signal).scale <= resolution


def test_ranges_cover_every_valid_scenario(db: Database) -> None:
    """x spans [-lead_in, 61 + run_out] (both at most 10 km, TrackConfig); |ay| <= mu g with
    mu <= 1.5; the actuator clamps its reference to 10 deg."""
    from hilbench.scenario.model import TrackConfig, VehicleConfig

    lead = TrackConfig.model_fields["lead_in_m"].metadata
    out = TrackConfig.model_fields["run_out_m"].metadata
    lead_max = max(getattr(c, "le", 0) or 0 for c in lead)
    out_max = max(getattr(c, "le", 0) or 0 for c in out)
    x = db.get_message_by_name("VEH_Position").get_signal_by_name("X")
    assert x.maximum is not None and x.minimum is not None
    assert x.minimum < -lead_max and x.maximum > 61.0 + out_max + 1000.0
    mu_max = max(getattr(c, "le", 0) or 0 for c in VehicleConfig.model_fields["mu"].metadata)
    ay = db.get_message_by_name("VEH_Stamp").get_signal_by_name("Ay")
    assert ay.maximum is not None and ay.maximum > 3 * mu_max * 9.81
    delta = db.get_message_by_name("VEH_Steering").get_signal_by_name("Delta")
    assert delta.maximum is not None and delta.maximum > 4 * 0.1746
    vx = db.get_message_by_name("VEH_Velocity").get_signal_by_name("Vx")
    assert vx.maximum is not None and vx.maximum > 300 / 3.6


def test_cycle_times_and_stamps(db: Database) -> None:
    for name in ("CLK_Tick", "VCU_TargetAngle", "SBW_Status", "VEH_Stamp", "HB_VCU"):
        assert db.get_message_by_name(name).cycle_time, name
    for m in db.messages:
        for s in m.signals:
            if s.unit == "us":
                assert (s.length, s.is_signed, s.scale) == (32, False, 1), (m.name, s.name)


@pytest.mark.parametrize(
    ("frame", "signal", "enum"),
    [
        ("CLK_Tick", "Phase", TickPhase),
        ("CLK_Ack_GW", "NodeId", NodeId),
        ("HB_SBW", "State", NodeState),
        ("GW_Diag", "FaultCode", GwFault),
        ("SBW_Fault", "SafeReaction", SafeReaction),
    ],
)
def test_value_tables_match_enums(
    db: Database, frame: str, signal: str, enum: type[IntEnum]
) -> None:
    choices = db.get_message_by_name(frame).get_signal_by_name(signal).choices
    assert choices is not None
    assert {int(k): str(v) for k, v in choices.items()} == {int(e): e.name for e in enum}
