"""Random streams derived from the scenario seed, one per purpose, identical in sim and bench."""

from __future__ import annotations

import zlib

import numpy as np

__all__ = ["stream"]


def stream(seed: int, purpose: str) -> np.random.Generator:
    """A PCG64 generator for ``purpose`` (e.g. "delay"), independent of the other purposes."""
    key = zlib.crc32(purpose.encode())
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, key])))
