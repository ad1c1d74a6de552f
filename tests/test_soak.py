"""The soak's short version, 100 s: the rig at x1 under every fault type, a simulator and a monitor
restart and operating steps, checked against the truth in the bag (bench/soak.py; the hour-long
run and its table: docs/reliability.md).

100 s holds what seed 1's schedule asserts with room to spare (the schedule replayed on a fake
clock): the 13th fault type is injected at 59-62 s, the restarts come at 37 s and 72 s, a step at
49-52 s; all of it holds with each restart taking up to 20 s (it takes the old process's stop, a
few seconds). The timing marker: it asserts the monitor's recovery times after each restart.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import REPO

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timing]


def test_a_hundred_seconds_of_chaos_lose_nothing_and_raise_no_alarm_without_a_cause(tmp_path):
    out = tmp_path / "soak"
    res = subprocess.run(
        [
            sys.executable,
            str(REPO / "bench" / "soak.py"),
            "--duration",
            "100",
            "--seed",
            "1",
            "--out",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    report = res.stdout + res.stderr[-3000:]
    assert res.returncode == 0, report
    r = json.loads((out / "soak.json").read_text())
    # what it did: every fault type, both restarts, a step of the operating point
    assert len(r["faults"]["by_type"]) == 13 and r["faults"]["accepted"] == r["faults"]["count"]
    assert r["restarts"] == {"simulator": 1, "monitor": 1} and r["steps"] >= 1
    # what it checked
    b = r["blocks"]
    assert b["runs"] == 2 and b["truth_gaps"] == 0 and b["meter_gaps"] == 0
    for stream in ("tilt", "film", "contact"):
        st = b["streams"][stream]
        assert st["lost"] == 0 and st["extra"] == 0, (stream, st)
        # every block in the bag: those published, less what faults dropped and a stop cut off
        sent = st["expected"] - st["lost_to_faults"] - st["unsent_at_stop"]
        assert st["in_bag"] == sent + st["after_last_truth"], st
        assert st["unsent_at_stop"] + st["after_last_truth"] <= b["runs"], st
    assert r["alarms"]["unexplained"] == 0, r["alarms"]["unexplained_list"]
    assert r["history"]["gaps"] == 0 and r["live_missed"] == 0
    assert all(x["ok"] for x in r["recovery"]), r["recovery"]
    assert r["exit_codes"] == {"simulator": 0, "monitor": 0, "recorder": 0}
    assert "| verdict | PASS |" in res.stdout
    assert not (out / "bag").exists()  # a passed soak leaves no bag behind
