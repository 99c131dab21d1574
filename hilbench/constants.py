"""Values shared by the CLI and the packages behind it, with no dependencies.

The CLI imports only light modules at start-up (hilbench/cli/common.py), so the few values a
command *signature* needs live here, and their owners (``hilbench.nodes.context``,
``hilbench.convert.export``) import them from here: one definition, no copies.
Standard library only.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["ROLES", "ExportFormat"]

ROLES: tuple[str, ...] = ("recorder", "vcu", "gateway", "plant")
"""Bench node roles, in start order."""


class ExportFormat(StrEnum):
    """Target formats of ``hilbench export``."""

    BLF = "blf"
    ASC = "asc"
    CSV = "csv"
    MF4 = "mf4"

    @property
    def binary(self) -> bool:
        """True for formats that cannot go to a text stream (stdout)."""
        return self in (ExportFormat.BLF, ExportFormat.MF4)
