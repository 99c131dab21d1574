"""The DBC itself: strict load, layout rules, resolutions, value tables in sync with the code."""

from __future__ import annotations

from enum import IntEnum
from pathlib import Path

import cantools
import pytest
from cantools.database.can import Database

from hilbench.bus import GwFault, NodeId, NodeState, TickPhase, load_database
from hilbench.bus.codec import _CLASSES
from hilbench.bus.messages import E2EMessage

DBC = Path(__file__).resolve().parents[2] / "dbc" / "hilbench.dbc"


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


def test_e2e_frames_end_with_crc(db: Database) -> None:
    for m in db.messages:
        cls = _CLASSES[m.name][0]
        names = {s.name for s in m.signals}
        if issubclass(cls, E2EMessage):
            crc = m.get_signal_by_name("CRC")
            assert crc.start == 8 * (m.length - 1) and crc.length == 8, m.name
            assert m.get_signal_by_name("AliveCounter").length == 4, m.name
            assert m.dbc is not None and "E2EDataId" in m.dbc.attributes, m.name
        else:
            assert "CRC" not in names and m.name.startswith("VEH_"), m.name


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
        ("VEH_Heading", "Psi", 1e-5),
        ("VEH_Heading", "YawRate", 1e-5),
        ("VEH_Velocity", "Vx", 1e-4),
        ("VEH_Velocity", "Vy", 1e-4),
        ("VEH_Steering", "Delta", 1e-6),
        ("VEH_Steering", "DeltaRate", 1e-5),
        ("VCU_TargetAngle", "TargetAngle", 1e-7),
        ("VEH_Stamp", "Ay", 1e-3),
    ],
)
def test_resolutions(db: Database, frame: str, signal: str, resolution: float) -> None:
    assert db.get_message_by_name(frame).get_signal_by_name(signal).scale <= resolution


def test_x_range_covers_kilometres(db: Database) -> None:
    x = db.get_message_by_name("VEH_Position").get_signal_by_name("X")
    assert x.maximum is not None and x.maximum > 20_000.0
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
    ],
)
def test_value_tables_match_enums(
    db: Database, frame: str, signal: str, enum: type[IntEnum]
) -> None:
    choices = db.get_message_by_name(frame).get_signal_by_name(signal).choices
    assert choices is not None
    assert {int(k): str(v) for k, v in choices.items()} == {int(e): e.name for e in enum}
