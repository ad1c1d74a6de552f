"""The pages a real run leaves, in Chromium: two scenarios on the rig (one passes, one fails on
purpose) and seal-rig analyze of a bag; the index against the JUnit file, result.json's keys."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import pytest
from test_report_pages import check_in_browser, rendered
from test_scenario_runner import seal_rig

from seal_monitor_pkg.core.pages import number

pytestmark = [pytest.mark.ros, pytest.mark.slow]

RESULT_KEYS = {
    "name",
    "description",
    "passed",
    "checks",
    "detection_latency_revs",
    "detection_latency_s",
    "false_alarms",
    "level_changes_per_min",
    "rig_time_s",
    "wall_time_s",
    "contact_spans",
    "fault_windows",
    "alarm_events",
    "error",
    "phases_s",
}


def test_a_real_catalogue_run_leaves_pages_that_agree_with_its_junit_and_results(tmp_path):
    """Two scenarios on the rig (one passes, one fails on purpose), then seal-rig analyze of
    a bag: the scenario reports, the index and the run report in Chromium."""
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text(
        "name: wrong_on_purpose\n"
        "description: heavy contact expected to stay quiet (it cannot)\n"
        "preset: set2_heavy_contact\n"
        "duration: 1.0\n"
        "expect: [{never: WARN}, {final: ERROR}]\n"
    )
    out, junit = tmp_path / "scen", tmp_path / "results.xml"
    res = seal_rig(
        "scenario", "run", "heavy_contact", str(wrong), "--junit", str(junit), "--out", str(out)
    )
    assert res.returncode == 1, res.stdout[-3000:] + res.stderr[-3000:]
    assert f"index: {out / 'index.html'}" in res.stdout
    results = {
        n: json.loads((out / n / "result.json").read_text())
        for n in ("heavy_contact", "wrong_on_purpose")
    }
    for r in results.values():
        assert set(r) == RESULT_KEYS  # result.json as before
    assert results["heavy_contact"]["passed"] and not results["wrong_on_purpose"]["passed"]
    an = tmp_path / "analysis"
    res = seal_rig("analyze", str(out / "heavy_contact" / "bag"), "--out", str(an), "--quiet")
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads((an / "summary.json").read_text())
    assert summary["report"][-1] == str(an / "report.html")
    seen = rendered(
        {
            "index": out / "index.html",
            "passed": out / "heavy_contact" / "report.html",
            "failed": out / "wrong_on_purpose" / "report.html",
            "run": an / "report.html",
        },
        tmp_path,
    )
    check_in_browser(
        seen,
        {
            n: [c["expectation"] for c in r["checks"]]
            for n, r in (
                ("passed", results["heavy_contact"]),
                ("failed", results["wrong_on_purpose"]),
            )
        },
        {"index": "FAIL", "passed": "PASS", "failed": "FAIL"},
    )
    assert "Steady second half of the run" in seen["run"]["text"]
    assert any(src == "alarms.png" for src, _, _ in seen["passed"]["images"])
    # the index shows the JUnit file's figures, failures first
    rows = seen["index"]["tables"][0][1:]
    assert [(r[0], r[1].split("\n")[0]) for r in rows] == [
        ("FAIL", "wrong_on_purpose"),
        ("PASS", "heavy_contact"),
    ]
    suite = ET.parse(junit).getroot().find("testsuite")
    assert f"{suite.get('tests')} scenarios" in seen["index"]["text"]
    for case in suite.iter("testcase"):
        cells = next(r for r in rows if r[1].split("\n")[0] == case.get("name"))
        figures = json.loads(case.find("system-out").text)
        assert cells[4] == str(figures["false_alarms"])
        assert cells[5] == number(figures["level_changes_per_min"])
        wall = float(cells[7].removesuffix(" s"))  # 4 digits here, 2 decimals in the JUnit
        assert wall == pytest.approx(float(case.get("time")), abs=0.006, rel=5e-4)
        revs = figures["detection_latency_revs"]
        assert (
            (f"({number(revs)} rev)" in cells[3]) if revs is not None else "no contact" in cells[3]
        )
        assert (case.find("failure") is not None) == cells[0].startswith("FAIL")
