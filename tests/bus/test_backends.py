"""The bus behaviour, once, on every backend (python-can's back-to-back pattern): virtual here,
udp-netns in a private network namespace where ``ip netns`` works, socketcan on vcan0 where it
exists (marked ``vcan``: the VM tier, scripts/test.sh).  The checks: tests/bus/backend_checks.py.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from hilbench.bus import netns_exec_prefix, private_netns
from hilbench.bus.netns import netns_available
from tests.bus.backend_checks import CHECKS
from tests.helpers import HAVE_VCAN, ROOT

#: checks a backend cannot make here, and why
_CANNOT: dict[tuple[str, str], str] = {}
if not Path("/sys/class/net/vcan1").exists():
    _CANNOT["socketcan", "separate_channels"] = "no second vcan link (vcan1) on this machine"


#: differences that are bugs, reported (strict: the test says when they are fixed)
# (backend, check) -> the known bug, run as a strict xfail (it fails here once fixed); the
# udp-netns channels heard each other until the bus set IP_MULTICAST_ALL=0 (bus/udp.py).
_KNOWN_BUGS: dict[tuple[str, str], str] = {}


def backends() -> list[object]:
    out: list[object] = ["virtual"]
    ok, why = netns_available()
    out.append(
        pytest.param("udp-netns", marks=pytest.mark.netns)
        if ok
        else pytest.param(
            "udp-netns", marks=[pytest.mark.netns, pytest.mark.skip(reason=f"ip netns: {why}")]
        )
    )
    vcan_marks = [pytest.mark.vcan]
    if not HAVE_VCAN:
        vcan_marks.append(pytest.mark.skip(reason="no vcan0 here: the VM tier runs these"))
    out.append(pytest.param("socketcan", marks=vcan_marks))
    return out


@pytest.fixture(scope="module")
def netns() -> Iterator[str]:
    """One private namespace (lo only) for the module's udp-netns checks."""
    with private_netns() as ns:
        yield ns


@pytest.mark.parametrize("check", list(CHECKS))
@pytest.mark.parametrize("backend", backends())
def test_bus_behaviour(backend: str, check: str, request: pytest.FixtureRequest) -> None:
    if (backend, check) in _CANNOT:
        pytest.skip(_CANNOT[backend, check])
    if (backend, check) in _KNOWN_BUGS:
        request.applymarker(pytest.mark.xfail(reason=_KNOWN_BUGS[backend, check], strict=True))
    if backend == "virtual":
        CHECKS[check](backend, f"hilbench-test-backend-{check}")
    elif backend == "socketcan":
        CHECKS[check](backend, "vcan0")
    else:  # udp-netns opens only inside a private namespace: run the check there
        ns = request.getfixturevalue("netns")
        cmd = [sys.executable, "-m", "tests.bus.backend_checks", check, backend, "vcan0"]
        r = subprocess.run(
            [*netns_exec_prefix(ns), *cmd],
            capture_output=True,
            text=True,
            check=False,
            timeout=120,
            cwd=ROOT,
        )
        assert r.returncode == 0, r.stdout + r.stderr
