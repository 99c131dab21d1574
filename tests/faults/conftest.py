"""Fault tests: short scenarios, the nothing-lost check, and the fault-table collector.

Every fault test records ``(fault, case, outcome)`` through the ``fault_table`` fixture.  With
``HILBENCH_WRITE_FAULT_TABLE=1`` the session writes them to ``tests/faults/fault_results.json``
and regenerates the table in ``docs/faults.md`` (``scripts/gen_fault_table.py``).
"""

from __future__ import annotations

import importlib.util
import json
import os
import sys
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can
import pytest

from hilbench.bus import Codec
from hilbench.bus.netns import netns_available

ROOT = Path(__file__).resolve().parents[2]
RESULTS_JSON = Path(__file__).with_name("fault_results.json")
WRITE_ENV = "HILBENCH_WRITE_FAULT_TABLE"

#: A short, steering scenario: the paper's MPC and Gaussian delay (peak 3 Ts), 200 km/h so the
#: lane change starts within the 2 s (100 periods) a fault test runs.
BASE_YAML = """\
name: {name}
seed: {seed}
speed_kmh: 200.0
ts_s: 0.02
duration_s: {duration}
controller: {{kind: mpc}}
delay: {{kind: gaussian, peak_ts: 3}}
clock: {{mode: {clock}, dilation: {dilation}}}
"""


def scenario_file(
    tmp: Path,
    extra: str = "",
    *,
    name: str = "fault",
    seed: int = 3,
    duration: float = 2.0,
    clock: str = "lockstep",
    dilation: float = 1.0,
) -> Path:
    """Write a short scenario (BASE_YAML plus ``extra`` YAML lines) and return its path."""
    tmp.mkdir(parents=True, exist_ok=True)
    path = tmp / f"{name}.yaml"
    text = BASE_YAML.format(name=name, seed=seed, duration=duration, clock=clock, dilation=dilation)
    text += extra
    path.write_text(text, encoding="utf-8")
    return path


def interfaces() -> list[str]:
    ok, _ = netns_available()
    return ["virtual", "udp-netns"] if ok else ["virtual"]


needs_netns = pytest.mark.skipif(not netns_available()[0], reason="needs root and ip netns")


def log_counts(
    log: Path, exclude: Counter[tuple[int, bytes]] | None = None
) -> dict[str, Counter[str]]:
    """Frames per sender node and DBC message in ``log`` (minus the frames in ``exclude``)."""
    codec = Codec()
    db = codec.database
    left = Counter(exclude or {})
    out: dict[str, Counter[str]] = {}
    for msg in can.CanutilsLogReader(str(log)):
        key = (msg.arbitration_id, bytes(msg.data))
        if left[key] > 0:
            left[key] -= 1
            continue
        name = codec.frame_name(msg.arbitration_id, msg.is_extended_id)
        if name is None:
            continue
        senders = db.get_message_by_name(name).senders
        out.setdefault(senders[0], Counter())[name] += 1
    return out


_ROLE_NODE = {"vcu": "VCU", "gateway": "GW", "plant": "SBW"}


def assert_nothing_lost(
    out_dir: Path,
    stats: dict[str, dict[str, Any]],
    *,
    exclude: Counter[tuple[int, bytes]] | None = None,
    skip: tuple[str, ...] = (),
) -> int:
    """Every frame a node reports having sent is in bus.log, once (issue: nothing lost).

    Returns how many nodes were compared."""
    counts = log_counts(out_dir / "bus.log", exclude)
    compared = 0
    for role, node in _ROLE_NODE.items():
        if role in skip or role not in stats:
            continue
        sent = {k: int(v) for k, v in stats[role]["sent_by_name"].items()}
        assert dict(counts.get(node, Counter())) == sent, role
        compared += 1
    return compared


def fuzz_frames(log: Path) -> Counter[tuple[int, bytes]]:
    """(ID, data) of every frame in a fuzzer's own log."""
    return Counter((m.arbitration_id, bytes(m.data)) for m in can.CanutilsLogReader(str(log)))


@dataclass
class FaultTable:
    """Collects (fault, case, outcome) rows for docs/faults.md."""

    rows: list[dict[str, str]] = field(default_factory=list)

    def record(self, fault: str, case: str, outcome: str) -> None:
        self.rows.append({"fault": fault, "case": case, "outcome": outcome})


_TABLE = FaultTable()


@pytest.fixture(scope="session")
def fault_table() -> Iterator[FaultTable]:
    yield _TABLE
    if os.environ.get(WRITE_ENV) == "1" and _TABLE.rows:
        RESULTS_JSON.write_text(
            json.dumps(sorted(_TABLE.rows, key=lambda r: (r["fault"], r["case"])), indent=1) + "\n",
            encoding="utf-8",
        )
        gen = load_script("gen_fault_table")
        gen.main(["--results", str(RESULTS_JSON)])


def load_script(name: str) -> Any:
    """Import ``scripts/<name>.py`` as a module."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
