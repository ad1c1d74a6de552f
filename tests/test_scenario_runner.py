"""`seal-rig scenario` on the real rig: nodes as processes on a private domain, real bags.

CI plays a quick subset of the catalogue here (each scenario well under 20 s of wall time on
an idle machine); the whole catalogue is ``make scenarios``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from seal_monitor_pkg.core.bag import read_bag

pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: the CI subset: a clean seal, a contact, a probe fault, a restarted simulator (at the default
#: pace, their expectations in data time), and a stalled stream (paced to wall time: played alone)
QUICK = ("no_contact_steady", "heavy_contact", "probe_stuck", "simulator_restart")
PACED = ("stream_stall",)


def load_duration(name: str) -> float:
    from seal_sim_pkg.core.scenario import load_scenario

    return load_scenario(name).duration_s


def seal_rig(*args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "seal_sim_pkg.app.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_list_names_every_scenario_with_its_description():
    res = seal_rig("scenario", "list")
    assert res.returncode == 0, res.stderr
    rows = [line.split("\t") for line in res.stdout.splitlines()]
    names = [r[0] for r in rows]
    assert len(names) >= 20 and "heavy_contact" in names and all(len(r) == 2 and r[1] for r in rows)


def _play_and_check(names: tuple[str, ...], tmp_path) -> Path:
    """``seal-rig scenario run NAMES --junit``: every one passes, with its JUnit case, its
    result.json, its report and its whole rig time; returns the runs' folder."""
    out = tmp_path / "scen"
    junit = tmp_path / "results.xml"
    res = seal_rig("scenario", "run", *names, "--junit", str(junit), "--out", str(out))
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite is not None
    assert suite.get("tests") == str(len(names)) and suite.get("failures") == "0"
    assert {c.get("name") for c in suite.iter("testcase")} == set(names)
    for name in names:
        result = json.loads((out / name / "result.json").read_text())
        assert result["passed"] and all(c["passed"] for c in result["checks"]), result
        assert result["rig_time_s"] == pytest.approx(load_duration(name), abs=0.05)
        assert (out / name / "report.html").is_file() and (out / name / "alarms.png").is_file()
    return out


@pytest.mark.timing  # paced to wall time: STALE within 2 s of the stall, OK within 3 s after
def test_the_stalled_stream_scenario_passes_with_junit_results_bags_and_reports(tmp_path):
    _play_and_check(PACED, tmp_path)


def test_the_quick_subset_passes_with_junit_results_bags_and_reports(tmp_path):
    out = _play_and_check(QUICK, tmp_path)
    # the truth is recorded, and it is the answer key the verdict used
    heavy = json.loads((out / "heavy_contact" / "result.json").read_text())
    assert heavy["contact_spans"] and heavy["detection_latency_revs"] is not None
    assert heavy["detection_latency_revs"] < 20
    run = read_bag(out / "heavy_contact" / "bag")
    assert run.truth and any(t["contact"] == "true" for t in run.truth)
    stuck = json.loads((out / "probe_stuck" / "result.json").read_text())
    assert stuck["fault_windows"][0][0] == "stuck:probe_0" and not stuck["contact_spans"]
    assert not any(e["level"] in ("WARN", "ERROR") for e in stuck["alarm_events"])
    restart = json.loads((out / "simulator_restart" / "result.json").read_text())
    assert restart["rig_time_s"] == pytest.approx(8.0, abs=0.05)  # across the restart
    assert (out / "simulator_restart" / "logs" / "simulator-2.log").is_file()


def test_a_failed_expectation_gives_exit_1_and_a_junit_failure_naming_it(tmp_path):
    scenario = tmp_path / "wrong.yaml"
    scenario.write_text(
        "name: wrong_on_purpose\n"
        "description: heavy contact expected to stay quiet (it cannot)\n"
        "preset: set2_heavy_contact\n"
        "duration: 1.0\n"
        "expect: [{never: WARN}, {final: ERROR}]\n"
    )
    junit = tmp_path / "r.xml"
    res = seal_rig(
        "scenario",
        "run",
        str(scenario),
        "--no-report",
        "--junit",
        str(junit),
        "--out",
        str(tmp_path / "o"),
    )
    assert res.returncode == 1, res.stdout + res.stderr
    assert "FAIL wrong_on_purpose" in res.stdout and "{never: WARN}" in res.stdout
    case = ET.parse(junit).getroot().find("testsuite/testcase")
    failure = case.find("failure")
    assert failure is not None and "{never: WARN}" in failure.get("message")
    assert "{final: ERROR}" not in failure.get("message")  # that one held


def test_bad_input_is_refused_before_anything_runs(tmp_path):
    res = seal_rig("scenario", "run", "no_such_scenario", "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "neither a file nor in the catalogue" in res.stderr
    assert not (tmp_path / "o").exists()
    res = seal_rig("scenario", "run", "heavy_contact")
    assert res.returncode == 2 and "--out" in res.stderr
    (tmp_path / "o2" / "heavy_contact").mkdir(parents=True)
    (tmp_path / "o2" / "heavy_contact" / "result.json").write_text("{}")
    res = seal_rig("scenario", "run", "heavy_contact", "--out", str(tmp_path / "o2"))
    assert res.returncode == 2 and "holds a previous run" in res.stderr


def test_seal_rig_run_on_the_no_contact_preset_gives_only_ok(tmp_path):
    """The monitor gets the seal's sigma from the preset: the false WARN of sigma 7e-7 is gone."""
    out = tmp_path / "run"
    res = seal_rig("run", "set1_no_contact", "--duration", "3", "--out", str(out), timeout=300)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    levels = {e["level"] for e in summary["alarm_events"]}
    assert levels == {"OK"}, summary["alarm_events"]
