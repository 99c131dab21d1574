"""The network section of a scenario, resolved and checked before a run writes anything
(docs/network.md, "Restbus" and "Checks").

:func:`network_plan` resolves ``bus.timing`` against the bench's DBC (null bit rates default
to its ``Baudrate`` / ``BaudrateCANFD`` attributes) and lists the bench's identifiers;
:func:`check_network` also builds the restbus once, so that every problem with the network
section is one line and exit 2 before ``hilbench sim`` or ``hilbench run`` creates a
directory.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hilbench.errors import ScenarioError
from hilbench.network.restbus import build_restbus
from hilbench.network.restbus_dbc import load_dbc
from hilbench.network.types import RestbusSource
from hilbench.scenario.files import resolve_dbc
from hilbench.scenario.model import Scenario
from hilbench.scenario.network import MAX_BITRATE, MAX_DATA_BITRATE

__all__ = [
    "NetworkPlan",
    "bench_identifiers",
    "bus_bitrates",
    "check_network",
    "network_plan",
    "restbus_stream",
]


@dataclass(frozen=True)
class NetworkPlan:
    """The bus's resolved bit rates (bit/s) and the bench DBC's identifiers."""

    bitrate: int
    data_bitrate: int
    bench_ids: dict[tuple[int, bool], str]
    dbc_path: Path


def bench_identifiers(db: Any) -> dict[tuple[int, bool], str]:
    """(identifier, extended) -> message name of every message of a cantools database."""
    return {(int(m.frame_id), bool(m.is_extended_frame)): str(m.name) for m in db.messages}


def _attribute(db: Any, name: str) -> object:
    attrs = getattr(getattr(db, "dbc", None), "attributes", None) or {}
    attr = attrs.get(name)
    return None if attr is None else attr.value


def _rate(given: int | None, db: Any, attr: str, dbc: Path, field: str, limit: int) -> int | None:
    if given is not None:
        return given
    value = _attribute(db, attr)
    if value is None:
        return None
    if not isinstance(value, int) or isinstance(value, bool) or not 0 < value <= limit:
        raise ScenarioError(
            str(dbc),
            field,
            f"expected {field} or the DBC's {attr} attribute in (0, {limit}] bit/s, got null "
            f"and {attr} {value!r}",
        )
    return value


def bus_bitrates(scn: Scenario, db: Any) -> tuple[int, int] | None:
    """The bus's (nominal, data) bit rates for a figure of load, never an error: the rates of
    ``bus.timing`` where given, else the DBC's ``Baudrate`` / ``BaudrateCANFD`` (the data rate
    defaults to the nominal); None when no valid nominal rate is known (a view then shows no
    load).  A run with ``bus.timing`` has passed :func:`network_plan`, so the two agree."""
    timing = scn.bus.timing
    given = (None, None) if timing is None else (timing.bitrate, timing.data_bitrate)

    def rate(value: object, limit: int) -> int | None:
        ok = isinstance(value, int) and not isinstance(value, bool) and 0 < value <= limit
        return value if ok else None  # type: ignore[return-value]

    nominal = rate(given[0] if given[0] is not None else _attribute(db, "Baudrate"), MAX_BITRATE)
    if nominal is None:
        return None
    raw = given[1] if given[1] is not None else _attribute(db, "BaudrateCANFD")
    data = rate(raw, MAX_DATA_BITRATE)
    return nominal, data if data is not None and data >= nominal else nominal


def network_plan(scn: Scenario, scenario_dir: Path | None) -> NetworkPlan | None:
    """The resolved network of ``scn`` (None when ``bus.timing`` is off).

    A bit rate left null takes the bench DBC's ``Baudrate`` (nominal) or ``BaudrateCANFD``
    (data phase; else the nominal rate).  A nominal rate that is neither given nor in the DBC,
    an attribute out of range, or a data rate below the nominal is a ScenarioError naming the
    file and the field.
    """
    timing = scn.bus.timing
    if timing is None:
        return None
    dbc = resolve_dbc(scn, scenario_dir)  # a ConfigError naming bus.dbc_file
    db = load_dbc(dbc, "bus.dbc_file")
    nominal = _rate(timing.bitrate, db, "Baudrate", dbc, "bus.timing.bitrate", MAX_BITRATE)
    if nominal is None:
        raise ScenarioError(
            str(dbc),
            "bus.timing.bitrate",
            "expected a bit rate, or a Baudrate attribute in the bench's DBC, got null and none",
        )
    data = _rate(
        timing.data_bitrate,
        db,
        "BaudrateCANFD",
        dbc,
        "bus.timing.data_bitrate",
        MAX_DATA_BITRATE,
    )
    data = nominal if data is None else data
    if data < nominal:
        src = "given" if timing.data_bitrate is not None else "the DBC's BaudrateCANFD"
        raise ScenarioError(
            str(dbc),
            "bus.timing.data_bitrate",
            f"expected a data bit rate >= the nominal {nominal} bit/s, got {data} ({src})",
        )
    return NetworkPlan(nominal, data, bench_identifiers(db), dbc)


def restbus_stream(seed: int) -> np.random.Generator:
    """The restbus's random stream of a seed: ``hilbench.core.seeds.stream(seed, "restbus")``
    (the same derivation, written here because ``network`` sits below ``core``)."""
    key = zlib.crc32(b"restbus")
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, key])))


def check_network(
    scn: Scenario,
    scenario_dir: Path | None,
    *,
    scenario_file: str | None = None,
    rng: np.random.Generator | None = None,
) -> list[RestbusSource]:
    """Resolve and check the whole network section (bit rates, restbus) without running
    anything; the restbus sources, ready to run (drawn from ``rng``, default
    :func:`restbus_stream` of ``scn.seed``), or an empty list when ``bus.timing`` is off.

    Raises the one-line ScenarioError of :func:`network_plan` or
    :func:`~hilbench.network.restbus.build_restbus` (a ConfigError for a bad ``bus.dbc_file``).
    """
    plan = network_plan(scn, scenario_dir)
    if plan is None:
        return []
    rng = restbus_stream(scn.seed) if rng is None else rng
    return build_restbus(
        scn.bus.restbus,
        scenario_dir,
        plan.bench_ids,
        rng,
        plan.bitrate,
        plan.data_bitrate,
        scenario_file=scenario_file,
    )
