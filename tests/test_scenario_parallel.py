"""`seal-rig scenario run --jobs N`: scenarios side by side give the results of one at a time.

The same scenarios are played with ``--jobs 1`` and ``--jobs 2`` (each scenario on its own ROS
domain, nodes as processes, real bags) and their result files compared: the same files, the
same verdicts and checks, the same ground truth (the simulator's data does not depend on the
wall clock at these paces), the same alarm sequence, and detection latencies and alarm times
equal to within one frame (10 ms of data time: the monitor's resolution; a block that arrives a
frame late on a loaded machine moves an alarm by one frame, never more at 4x pace).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: a contact on each preset, a light one and an instrument fault: none paced to wall time
NAMES = ("heavy_contact", "light_contact", "probe_stuck")
FRAME_S = 0.01
CLI = (sys.executable, "-m", "seal_sim_pkg.app.cli", "scenario", "run")


def play(out: Path, jobs: int) -> subprocess.CompletedProcess:
    junit = str(out / "results.xml")
    return subprocess.run(
        [*CLI, *NAMES, "--jobs", str(jobs), "--junit", junit, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=900,
    )


def files(folder: Path) -> set[str]:
    """The run's result files (the nodes' and ROS's logs, named by process ids, and the bag's
    splits left out: the bag is read back by the report)."""
    skip = {"logs", "ros_log", "bag"}
    return {
        str(p.relative_to(folder))
        for p in folder.rglob("*")
        if p.is_file() and not skip & set(p.relative_to(folder).parts)
    }


def test_two_jobs_give_the_result_files_of_one(tmp_path):
    serial, parallel = tmp_path / "jobs1", tmp_path / "jobs2"
    res1 = play(serial, 1)
    assert res1.returncode == 0, res1.stdout[-3000:] + res1.stderr[-3000:]
    res2 = play(parallel, 2)
    assert res2.returncode == 0, res2.stdout[-3000:] + res2.stderr[-3000:]
    assert files(serial) == files(parallel)
    assert (parallel / "index.html").is_file()
    for name in NAMES:
        a = json.loads((serial / name / "result.json").read_text())
        b = json.loads((parallel / name / "result.json").read_text())
        assert a.keys() == b.keys()
        assert a["passed"] and b["passed"], (a, b)
        assert [(c["expectation"], c["passed"]) for c in a["checks"]] == [
            (c["expectation"], c["passed"]) for c in b["checks"]
        ]
        assert a["contact_spans"] == b["contact_spans"] and a["fault_windows"] == b["fault_windows"]
        assert a["rig_time_s"] == pytest.approx(b["rig_time_s"], abs=1e-9)
        assert [e["level"] for e in a["alarm_events"]] == [e["level"] for e in b["alarm_events"]]
        for ea, eb in zip(a["alarm_events"], b["alarm_events"], strict=True):
            assert abs(ea["data_time_s"] - eb["data_time_s"]) <= FRAME_S + 1e-9, (name, ea, eb)
        if a["detection_latency_s"] is None:
            assert b["detection_latency_s"] is None
        else:
            assert abs(a["detection_latency_s"] - b["detection_latency_s"]) <= FRAME_S + 1e-9
        assert set(a["phases_s"]) == {"start", "play", "stop", "report"}
        assert (parallel / name / "bag" / "metadata.yaml").is_file()
    cases = {}
    for folder in (serial, parallel):
        suite = ET.parse(folder / "results.xml").getroot().find("testsuite")
        assert suite is not None and suite.get("failures") == "0"
        cases[folder] = [c.get("name") for c in suite.iter("testcase")]
    assert cases[serial] == cases[parallel] == list(NAMES)  # the order asked, not of ending


def test_jobs_is_checked_before_anything_runs(tmp_path):
    res = subprocess.run(
        [*CLI, *NAMES, "--jobs", "0", "--out", str(tmp_path / "o")], capture_output=True, text=True
    )
    assert res.returncode == 2 and "--jobs = 0" in res.stderr and ">= 1" in res.stderr
    res = subprocess.run(
        [*CLI, *NAMES, "--jobs", "2", "--domain", "77", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2 and "one domain holds one rig" in res.stderr
    assert not (tmp_path / "o").exists()


def test_ctrl_c_stops_every_running_scenario_and_keeps_their_bags(tmp_path):
    """A SIGINT to the command alone (not its process group): the workers are told, each stops
    its scenario's nodes in order and closes its bag, the command exits 130."""
    from test_shutdown_signals import _assert_bag_closed, _finish, _start, _streaming

    from conftest import wait_until

    out = tmp_path / "o"
    names = ("speed_excursion", "chattering_at_setpoint")  # long enough to be interrupted
    proc = _start(["scenario", "run", *names, "--jobs", "2", "--no-report", "--out", str(out)])
    try:
        wait_until(lambda: all(_streaming(out / n / "logs") for n in names), 300, "both streams")
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
    finally:
        stdout, stderr = _finish(proc, timeout=180)
    assert proc.returncode == 130, stdout + stderr
    assert "interrupted; nodes stopped" in stderr
    for n in names:
        _assert_bag_closed(out / n / "bag")
        for node in ("simulator", "monitor", "recorder"):
            log = (out / n / "logs" / f"{node}.log").read_text()
            assert "Traceback" not in log and "stopped (SIG" in log, (n, node, log[-2000:])
