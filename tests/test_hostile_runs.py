"""Hostile timelines on the real rig: calls at one data time, the first a simulator restart
(docs/reliability.md). Nodes as processes on a private domain, `seal-rig scenario run`."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _stamps(log: str, pattern: str) -> list[float]:
    """ROS log times (s) of the lines matching ``pattern``."""
    return [
        float(m.group(1))
        for line in log.splitlines()
        if re.search(pattern, line) and (m := re.search(r"\[(\d+\.\d+)\]", line))
    ]


def test_calls_at_one_time_after_a_restart_are_done_in_order(tmp_path):
    """`{at: 1, restart_simulator}, {at: 1, alarm_reset}, {at: 2, reset}` on set1_no_contact,
    3 s: the next call timed out after 30 s (the restarted simulator never held at 2 s)."""
    f = tmp_path / "same_time.yaml"
    f.write_text(
        "preset: set1_no_contact\nduration: 3.0\n"
        "timeline:\n"
        "  - {at: 1.0, call: restart_simulator}\n"
        "  - {at: 1.0, call: alarm_reset}\n"
        "  - {at: 2.0, call: reset}\n"
        "expect:\n  - {final: OK}\n  - {reset: accepted, at_call: 1}\n"
    )
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "seal_sim_pkg.app.cli", "scenario", "run", str(f)]
    r = subprocess.run(
        [*cmd, "--out", str(out), "--no-report"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    # the domain the run claimed is said first
    assert re.match(r"same_time: ROS domain \d+$", r.stdout.splitlines()[0]), r.stdout
    result = json.loads((out / "same_time" / "result.json").read_text())
    assert result["passed"] and not result["error"], result
    assert result["rig_time_s"] == pytest.approx(3.0, abs=0.05)
    logs = out / "same_time" / "logs"
    first = (logs / "simulator.log").read_text()
    second = (logs / "simulator-2.log").read_text()
    monitor = (logs / "monitor.log").read_text()
    # one hold for both calls at 1 s; the restarted process holds for the reset at its 1 s
    assert "schedule step 'call restart_simulator, alarm_reset' at node time 1.0000 s" in first
    assert "schedule step 'call reset' at node time 1.0000 s" in second
    assert "restarted from the initial state at node time 1.000000 s" in second
    # in order: the restart (its parameter file is written as the new process starts), then
    # the alarm reset (on the monitor), then the reset (on the new process)
    restarted = (out / "same_time" / "simulator_params-2.yaml").stat().st_mtime
    (alarm_reset,) = _stamps(monitor, r"alarm reset:")
    (reset,) = _stamps(second, r"restarted from the initial state")
    assert restarted < alarm_reset < reset
