"""Delay traces from files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hilbench.delay import TraceDelay, load_trace, make_sampler
from hilbench.errors import ScenarioError
from hilbench.scenario.model import DelayConfig


def write(tmp_path: Path, text: str, name: str = "trace.txt") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_trace_repeats_cyclically_with_comments(tmp_path: Path) -> None:
    write(tmp_path, "# measured on the bench\n0.010\n\n0.025  # a slow one\n   0.0\n")
    cfg = DelayConfig(kind="trace", trace_file="trace.txt")
    s = make_sampler(cfg, ts=0.02, base_dir=tmp_path)
    rng = np.random.default_rng(0)
    before = rng.bit_generator.state
    got = [s.draw(rng) for _ in range(4)] + list(s.draw_many(rng, 4))
    assert got == [0.010, 0.025, 0.0, 0.010, 0.025, 0.0, 0.010, 0.025]
    assert rng.bit_generator.state == before
    assert s.mean() == pytest.approx(0.035 / 3)
    np.testing.assert_allclose(
        s.cdf(np.array([-1.0, 0.0, 0.01, 0.02, 0.03])), [0, 1 / 3, 2 / 3, 2 / 3, 1]
    )


@pytest.mark.parametrize("bad", ["abc", "-0.001", "nan", "inf", "0.01 0.02"])
def test_bad_line_names_file_field_and_line(tmp_path: Path, bad: str) -> None:
    p = write(tmp_path, f"0.01\n# ok\n{bad}\n")
    with pytest.raises(ScenarioError) as err:
        load_trace(p)
    assert err.value.file == str(p)
    assert err.value.field == "delay.trace_file"
    assert err.value.expected == f"line 3: expected a delay in seconds >= 0, got '{bad}'"


def test_empty_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="at least one delay"):
        load_trace(write(tmp_path, "# nothing\n\n"))
    with pytest.raises(ScenarioError, match="readable"):
        make_sampler(DelayConfig(kind="trace", trace_file="nope.txt"), ts=0.02, base_dir=tmp_path)


def test_trace_clip_to_peak(tmp_path: Path) -> None:
    write(tmp_path, "0.01\n0.05\n0.02\n")
    trunc = make_sampler(
        DelayConfig(kind="trace", trace_file="trace.txt", peak_ts=1.5), ts=0.02, base_dir=tmp_path
    )
    sat = make_sampler(
        DelayConfig(kind="trace", trace_file="trace.txt", peak_s=0.03, clip="saturate"),
        ts=0.02,
        base_dir=tmp_path,
    )
    rng = np.random.default_rng(0)
    np.testing.assert_array_equal(trunc.draw_many(rng, 4), [0.01, 0.02, 0.01, 0.02])
    np.testing.assert_array_equal(sat.draw_many(rng, 3), [0.01, 0.03, 0.02])
    with pytest.raises(ScenarioError, match="<= the peak"):
        TraceDelay(np.array([0.05]), peak=0.01)


def test_timed_csv_trace_is_a_zero_order_hold_resampled_at_ts(tmp_path: Path) -> None:
    # records at 0, 0.05 and 0.06 s: span 0.06 + last spacing 0.01 = 0.07 s = 7 commands at 10 ms
    write(tmp_path, "t,delay\n0.00, 0.010\n0.05, 0.030  # a burst\n0.06, 0.000\n", "t.csv")
    s = make_sampler(DelayConfig(kind="trace", trace_file="t.csv"), ts=0.01, base_dir=tmp_path)
    rng = np.random.default_rng(0)
    got = list(s.draw_many(rng, 9))
    assert got == [0.010] * 5 + [0.030, 0.000] + [0.010] * 2


@pytest.mark.parametrize(
    ("text", "line", "want"),
    [
        ("0.0,0.01\n0.0,0.02\n", 2, "t increasing"),
        ("0.0,0.01\n0.02\n", 2, "expected t, delay"),
        ("0.01\n0.0,0.02\n", 2, "expected one delay"),
        ("0.0,0.01\n0.1,-0.02\n", 2, "delay >= 0"),
        ("0.0,0.01,0.3\n", 1, "a delay or t, delay"),
    ],
)
def test_bad_timed_trace_names_the_line(tmp_path: Path, text: str, line: int, want: str) -> None:
    p = write(tmp_path, text, "bad.csv")
    with pytest.raises(ScenarioError) as err:
        load_trace(p, 0.02)
    msg = str(err.value)
    assert "\n" not in msg and str(p) in msg and f"line {line}:" in msg and want in msg
