"""The live panel's plane view as rich text (the raster is hilbench.live.plane's)."""

from __future__ import annotations

from rich.text import Text

from hilbench.live.plane import PlaneView

__all__ = ["plane_text"]

_PLANE_STYLES = {"r": "grey50", "d": "green", "v": "bold red"}


def plane_text(view: PlaneView) -> Text:
    """The road (grey), the driven path (green) and the vehicle (red) in the plane: runs of
    one style appended at a time (a style per cell would cost a span per character)."""
    out = Text(no_wrap=True, overflow="crop")
    out.append(f"plane view ({view.note}; grey road, green driven)\n", style="dim")
    for row, kinds in zip(view.rows, view.styles, strict=True):
        start = 0
        for k in range(1, len(row) + 1):
            if k == len(row) or kinds[k] != kinds[start]:
                out.append(row[start:k], style=_PLANE_STYLES.get(kinds[start], ""))
                start = k
        out.append("\n")
    out.rstrip()
    return out
