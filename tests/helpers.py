"""What the test directories share: the repository's paths, the buses a test can run on, the
short scenarios, the bench-log counts and the script loader (one place; conftest.py files hold
fixtures only)."""

from __future__ import annotations

import importlib.util
import random
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import can
import pytest

from hilbench.bus import (
    BusMessage,
    ClockAck,
    ClockTick,
    Codec,
    GwDiag,
    GwFault,
    Heartbeat,
    NodeId,
    NodeState,
    SbwArrival,
    SbwFault,
    SbwStatus,
    SbwStatusEcho,
    SbwStatusMailbox,
    SbwTargetAngle,
    TickPhase,
    VcuTargetAngle,
    VehHeading,
    VehLateral,
    VehPosition,
    VehStamp,
    VehSteering,
    VehVelocity,
)
from hilbench.bus.netns import netns_available

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
PAPER = SCENARIOS / "paper-dlc-120.yaml"
SCRIPTS = ROOT / "scripts"
DBC = ROOT / "dbc" / "hilbench.dbc"

#: A real SocketCAN vcan0 exists here (the VM tier; README "vcan tier").
HAVE_VCAN = Path("/sys/class/net/vcan0").exists()

needs_netns = pytest.mark.skipif(not netns_available()[0], reason="needs root and ip netns")


def interfaces(*, socketcan: bool = False) -> list[Any]:
    """The buses a bench test runs on here: virtual, udp-netns where ip netns works and, with
    ``socketcan``, real socketcan on vcan0 where it exists (marked ``vcan``: the VM tier)."""
    out: list[Any] = ["virtual", "udp-netns"] if netns_available()[0] else ["virtual"]
    if socketcan and HAVE_VCAN:
        out.append(pytest.param("socketcan", marks=pytest.mark.vcan))
    return out


def load_script(name: str) -> Any:
    """Import ``scripts/<name>.py`` as a module."""
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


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


FAST_SCENARIO = """\
name: fast
seed: 3
speed_kmh: 120.0
ts_s: 0.04
duration_s: {duration}
track:
  kind: iso3888-centreline
controller:
  kind: mpc
delay:
  kind: gaussian
  peak_ts: 3
"""


def write_fast(tmp: Path, duration: float = 3.6) -> Path:
    """A 120 km/h ISO 3888-2 run of ``duration`` s at Ts 40 ms (90 periods: ~0.5 s a run)."""
    p = tmp / "fast.yaml"
    p.write_text(FAST_SCENARIO.format(duration=duration), encoding="utf-8")
    return p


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
        logged = dict(counts.get(node, Counter()))
        diff = {k: (sent.get(k, 0), logged.get(k, 0)) for k in set(sent) | set(logged)}
        diff = {k: v for k, v in diff.items() if v[0] != v[1]}
        assert logged == sent, f"{role}: (sent, in bus.log) per message: {diff}"
        compared += 1
    return compared


def fuzz_frames(log: Path) -> Counter[tuple[int, bytes]]:
    """(ID, data) of every frame in a fuzzer's own log."""
    return Counter((m.arbitration_id, bytes(m.data)) for m in can.CanutilsLogReader(str(log)))


def random_messages(rng: random.Random) -> list[BusMessage]:
    """One of every bench message (a heartbeat and an ack per node), random fields in range."""
    u = rng.uniform
    t = u(0.0, 4000.0)
    return [
        ClockTick(rng.randrange(2**32), rng.choice(list(TickPhase))),
        *(ClockAck(n, rng.randrange(2**32), rng.choice(list(TickPhase))) for n in NodeId),
        VcuTargetAngle(rng.randrange(2**16), u(-1.0, 1.0), t),
        SbwTargetAngle(rng.randrange(2**16), u(-1.0, 1.0), t),
        SbwStatus(
            t,
            rng.randrange(2**16),
            rng.random() < 0.5,
            rng.random() < 0.5,
            rng.random() < 0.5,
            rng.random() < 0.5,
        ),
        SbwStatusEcho(rng.randrange(2**16), t),
        SbwStatusMailbox(rng.randrange(2**16), t, rng.randrange(16)),
        SbwArrival(rng.randrange(2**16), t),
        VehStamp(t, u(-52.0, 52.0)),
        VehPosition(u(-1.3e4, 1.3e4), u(-800.0, 800.0)),
        VehHeading(u(-200.0, 200.0)),
        VehVelocity(u(-130.0, 130.0)),
        VehLateral(u(-130.0, 130.0), u(-8.0, 8.0)),
        VehSteering(u(-0.83, 0.83), u(-130.0, 130.0)),
        SbwFault(rng.randrange(2**16), rng.randrange(2**16), rng.randrange(2**16)),
        GwDiag(rng.randrange(2**16), u(0.0, 4000.0), rng.choice(list(GwFault))),
        *(Heartbeat(n, rng.choice(list(NodeState)), rng.randrange(2**16)) for n in NodeId),
    ]
