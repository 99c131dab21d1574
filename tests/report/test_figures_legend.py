"""No legend, and no matplotlib "No artists with labels found" warning, on axes without a
labelled artist (a compare whose only cells are its baseline, issue 26)."""

from __future__ import annotations

import warnings

from matplotlib.figure import Figure

from hilbench.report.figures import _legend


def test_axes_without_labels_get_no_legend_and_no_warning() -> None:
    ax = Figure().subplots()
    ax.plot([0, 1], [0, 1])  # no label
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the old ax.legend() warned here
        _legend(ax, fontsize=8)
    assert ax.get_legend() is None


def test_axes_with_a_labelled_line_get_their_legend() -> None:
    ax = Figure().subplots()
    ax.plot([0, 1], [0, 1], label="mpc")
    _legend(ax, fontsize=8)
    legend = ax.get_legend()
    assert legend is not None and [t.get_text() for t in legend.get_texts()] == ["mpc"]
