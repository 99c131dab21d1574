"""Report tables: colour only significant changes (and say the rule), fit 1024 px, show what
metrics.json has (no relaxations row for a bench run, its bus counts)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hilbench.cli.app import app
from hilbench.experiments.results import pct_significance
from hilbench.report.html import Cell, HtmlReport
from tests.chromium import dump_dom, pixels, screenshot
from tests.helpers import write_fast

runner = CliRunner()


def test_significance_is_an_interval_that_excludes_zero() -> None:
    assert pct_significance({"mean": -5.0, "lo": -8.0, "hi": -2.0}) == -1
    assert pct_significance({"mean": 5.0, "lo": 2.0, "hi": 8.0}) == 1
    assert pct_significance({"mean": -5.0, "lo": -12.0, "hi": 2.0}) == 0
    assert pct_significance({"mean": -5.0, "hi": 1.0}) == 0  # symmetric: lo = -11
    assert pct_significance({"mean": -5.0, "hi": -1.0}) == -1
    assert pct_significance(None) == 0 and pct_significance({"mean": float("nan")}) == 0


def test_only_cells_are_coloured() -> None:
    h = HtmlReport("t")
    h.table(["a", "b"], [["-5.0 %", Cell("1.0\n-5.0 ± 1.0 %", "neg")]])
    html = h.render()
    assert "<td>-5.0 %</td>" in html and '<td class="neg">1.0<br>-5.0 ± 1.0 %</td>' in html


#: the CSS colours of a significant improvement (.neg) and worsening (.pos) in the tables
NEG_RGB, POS_RGB = (0x1A, 0x7F, 0x37), (0xB4, 0x23, 0x18)


@pytest.mark.slow
def test_compare_report_colours_significant_cells_and_fits_1024(
    tmp_path: Path, shots: Path
) -> None:
    scn = write_fast(tmp_path)
    out = tmp_path / "cmp"
    res = runner.invoke(
        app,
        [
            "compare",
            str(scn),
            "--controllers",
            "mpc,ampc,um-ampc",
            "--distributions",
            "uniform",
            "--peaks",
            "2",
            "--seeds",
            "3",
            "-j",
            "1",
            "-o",
            str(out),
            "--no-svg",
            "-q",
        ],
    )
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "results.json").read_text(encoding="utf-8"))
    want = {"neg": 0, "pos": 0}
    for row in doc["table"]:
        for e in row.values():
            if isinstance(e, dict) and "pct" in e:
                sig = pct_significance(e["pct"])
                if sig:
                    want["neg" if sig < 0 else "pos"] += 1
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Colour marks a significant change only" in html
    assert "Fig. 5 (errors against the delay peak) needs two or more peaks" in html
    assert not (out / "figures" / "fig05_errors_vs_peak.png").exists()
    # the headline and the all-cells tables hold the same (one distribution, one peak) rows
    assert html.count('<td class="neg">') == 2 * want["neg"]
    assert html.count('<td class="pos">') == 2 * want["pos"]
    dom = dump_dom(out / "report.html")
    width = re.search(r'data-page-width="(\d+)"', dom)
    assert width is not None and int(width.group(1)) <= 1024
    # the screenshot the issue asks to see: 1024 px wide, tall enough for both tables
    shot = screenshot(out / "report.html", shots / "compare-report.png", height=2400)
    assert shot.stat().st_size > 50_000
    # coloured text in the screenshot exactly where a cell is significant
    for rgb, key in ((NEG_RGB, "neg"), (POS_RGB, "pos")):
        seen = pixels(shot, rgb, tol=12)
        assert (seen > 0) == (want[key] > 0), (key, seen, want)


@pytest.mark.slow
def test_bench_run_report_matches_its_metrics(tmp_path: Path, shots: Path) -> None:
    scn = write_fast(tmp_path)
    out = tmp_path / "bench"
    res = runner.invoke(app, ["run", str(scn), "-i", "virtual", "-o", str(out), "-q"])
    assert res.exit_code == 0, res.output
    metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert "relaxations" not in metrics
    res = runner.invoke(app, ["report", str(out), "--no-svg"])
    assert res.exit_code == 0, res.output
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "<td>relaxations</td>" not in html
    assert "<h2>Bus</h2>" in html
    bus = metrics["bus"]
    assert f"<td>frames in bus.log</td><td>{bus['frames']}</td>" in html
    assert f"<td>CRC errors</td><td>{bus['crc_errors']}</td>" in html
    n = bus["frames_by_name"]["SBW_TargetAngle"]
    assert f"<td>SBW_TargetAngle</td><td>{n}</td>" in html
    # the page as a user sees it: the Bus section is on it, nothing wider than 1024 px
    dom = dump_dom(out / "report.html")
    assert "<h2>Bus</h2>" in dom and "<td>relaxations</td>" not in dom
    status = re.search(r'data-total="(\d+)"[^>]*data-broken="(\d+)"', dom)
    assert status is not None and status.group(2) == "0" and int(status.group(1)) >= 2
    width = re.search(r'data-page-width="(\d+)"', dom)
    assert width is not None and int(width.group(1)) <= 1024
    shot = screenshot(out / "report.html", shots / "bench-run-report.png", height=2400)
    assert shot.stat().st_size > 50_000


def test_run_report_refuses_a_metrics_json_that_is_not_ours(tmp_path: Path) -> None:
    from hilbench.errors import InputError
    from hilbench.report import build_run_report

    (tmp_path / "metrics.json").write_text('{"controller": "mpc", "seed": 1}\n')
    (tmp_path / "trace.csv").write_text("k\n")
    with pytest.raises(InputError, match=r"not a hilbench metrics.json: track: Field required"):
        build_run_report(tmp_path, formats=("png",))
