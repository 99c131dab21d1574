"""Headless Chromium for the tests: DOM dumps and screenshots of the HTML the tests produce.

Chromium comes from ``scripts/setup_test_deps.sh``. Where it is absent a test is skipped,
except in CI (``CI=true``), where a missing browser fails the test instead of hiding it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

__all__ = ["chromium", "dump_dom", "pixels", "screenshot"]


def chromium() -> str:
    """The browser's executable; skips the test (fails it in CI) when there is none."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        exe = shutil.which(name)
        if exe:
            return exe
    reason = "chromium not installed (Debian package 'chromium'; scripts/setup_test_deps.sh)"
    if os.environ.get("CI") == "true":
        pytest.fail(reason)
    pytest.skip(reason)


def _run(page: Path, width: int, height: int, *extra: str) -> str:
    exe = chromium()
    with tempfile.TemporaryDirectory(prefix="hilbench-chromium-") as profile:
        return _run_in(exe, page, Path(profile), width, height, *extra)


def _run_in(exe: str, page: Path, profile: Path, width: int, height: int, *extra: str) -> str:
    cmd = [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--disable-dev-shm-usage",
        "--hide-scrollbars",
        f"--window-size={width},{height}",
        "--run-all-compositor-stages-before-draw",
        "--virtual-time-budget=5000",
        f"--user-data-dir={profile}",
        *extra,
        page.as_uri(),
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout


def dump_dom(page: Path, *, width: int = 1024, height: int = 900) -> str:
    """The page's DOM after its scripts ran."""
    return _run(page, width, height, "--dump-dom")


def screenshot(page: Path, shot: Path, *, width: int = 1024, height: int = 900) -> Path:
    """A PNG of ``page`` at ``width`` x ``height`` CSS px, written to ``shot``."""
    shot.parent.mkdir(parents=True, exist_ok=True)
    shot.unlink(missing_ok=True)
    _run(page, width, height, f"--screenshot={shot}")
    assert shot.is_file() and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", shot
    return shot


def pixels(shot: Path, rgb: tuple[int, int, int], tol: int = 0) -> int:
    """How many pixels of the screenshot are within ``tol`` (per channel) of ``rgb``."""
    import numpy as np
    from PIL import Image

    with Image.open(shot) as im:
        a = np.asarray(im.convert("RGB"), dtype=np.int16)
    return int(np.all(np.abs(a - np.asarray(rgb, dtype=np.int16)) <= tol, axis=-1).sum())
