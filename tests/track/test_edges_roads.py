"""Bad road files at the command line (issue 28): `hilbench sim` in a child process, with the
hard-edge suite's memory cap, on OpenDRIVE and CommonRoad files a user could bring: one
`error:` line naming the file and what was expected, exit 2, no run directory written."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from tests.edges import assert_clean, assert_one_error, hilbench_cli
from tests.track.test_commonroad import NET, _problem
from tests.track.xodr import geometry, lane, road_xml, section

LINE = geometry(0.0, 0.0, 0.0, 0.0, 100.0, "<line/>")
GOOD = road_xml([LINE])

#: (case, file name, text, extra track fields, words the error line must hold)
CASES = [
    ("malformed-xml", "r.xodr", GOOD.replace("</planView>", ""), {}, ["r.xodr", "XML"]),
    ("not-opendrive", "r.xodr", "<commonRoad/>", {}, ["r.xodr", "OpenDRIVE"]),
    ("unknown-road", "r.xodr", GOOD, {"road": "7"}, ["r.xodr", "road[@id='7']"]),
    ("unknown-lane", "r.xodr", GOOD, {"lane": -4}, ["r.xodr", "lane[@id='-4']"]),
    (
        "lane-ends-inside",
        "r.xodr",
        road_xml([LINE], sections=[section(0.0, right=lane(-2) + lane(-1)), section(60.0)]),
        {"lane": -2},
        ["r.xodr", "ends at s 60"],
    ),
    (
        "zero-length",
        "r.xodr",
        road_xml([geometry(0.0, 0.0, 0.0, 0.0, 0.0, "<line/>")]),
        {},
        ["r.xodr", "geometry[1]@length", "length > 0"],
    ),
    (
        "non-finite",
        "r.xodr",
        road_xml([geometry(0.0, 0.0, float("nan"), 0.0, 100.0, "<line/>")]),
        {},
        ["r.xodr", "geometry[1]@y", "finite number"],
    ),
    (
        "too-long",  # 300 bytes that would sample 1e9 m of road: refused, not out of memory
        "r.xodr",
        road_xml([geometry(0.0, 0.0, 0.0, 0.0, 1e9, "<line/>")]),
        {},
        ["r.xodr", "geometry[1]@length", "at most 1000 km"],
    ),
    (
        "commonroad-no-route",
        "scn.xml",
        f'<?xml version="1.0"?>\n<commonRoad commonRoadVersion="2020a">{NET}</commonRoad>\n',
        {},
        ["scn.xml", "planningProblem"],
    ),
    (
        "commonroad-goal-off-road",
        "scn.xml",
        '<?xml version="1.0"?>\n<commonRoad commonRoadVersion="2020a">'
        f"{NET}{_problem(60.0, 30.0)}</commonRoad>\n",
        {},
        ["scn.xml", "on a lanelet"],
    ),
]


@pytest.mark.parametrize(
    ("name", "fname", "text", "extra", "needles"), CASES, ids=[c[0] for c in CASES]
)
def test_a_bad_road_file_is_one_line_and_exit_2(
    tmp_path: Path, name: str, fname: str, text: str, extra: dict[str, object], needles: list[str]
) -> None:
    (tmp_path / fname).write_text(text, encoding="utf-8")
    kind = "commonroad" if fname.endswith(".xml") else "opendrive"
    scn = {
        "name": f"bad-road-{name}",
        "speed_kmh": 40.0,
        "duration_s": 1.0,
        "track": {"kind": kind, "file": fname, **extra},
        "controller": {"kind": "mpc"},
        "delay": {"kind": "none"},
    }
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(scn), encoding="utf-8")
    res = hilbench_cli("sim", "s.yaml", "-o", "out", cwd=tmp_path)
    assert_one_error(res, *needles)
    assert_clean(tmp_path, "out")
