"""The vcan tier: tests that need a real SocketCAN vcan0 (run inside the VM by scripts/test.sh,
or on any Linux machine with vcan: see README)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers import HAVE_VCAN
from tests.vcan_run import ReadmeRun, readme_run

WHY = (
    "no vcan0 on this machine: run the vcan tier in the VM (bash scripts/test.sh) or create "
    "vcan0 (sudo modprobe vcan; sudo ip link add dev vcan0 type vcan; "
    "sudo ip link set vcan0 mtu 72 up)"
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.is_relative_to(Path(__file__).parent):
            item.add_marker(pytest.mark.vcan)
            if not HAVE_VCAN:
                item.add_marker(pytest.mark.skip(reason=WHY))


@pytest.fixture(scope="session")
def paper_run(tmp_path_factory: pytest.TempPathFactory) -> ReadmeRun:
    """The paper's scenario, lockstep, three processes on vcan0, with candump recording: the
    README's command itself (tests/vcan_run.py), run once for the whole tier."""
    return readme_run(tmp_path_factory.mktemp("readme-run"))
