"""A heavy-contact scenario streamed flat out (``pace: 0``): the monitor node keeps up.

The simulator streams set 2 in heavy contact as fast as it computes; the monitor (blocks taken
as CDR bytes, the events executor) must analyse every frame: no frame dropped for a block its
queue lost (``frames_incomplete`` 0 in every status it published, recorded in the bag), never
STALE, ERROR within 20 revolutions of the contact onset, ERROR at the end.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from seal_monitor_pkg.core.bag import read_bag

# timing: the monitor keeps up with a flat-out stream
pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timing]


def test_the_monitor_keeps_up_with_heavy_contact_streamed_flat_out(tmp_path):
    out = tmp_path / "o"
    cli = [sys.executable, "-m", "seal_sim_pkg.app.cli", "scenario", "run"]
    res = subprocess.run(
        [*cli, "heavy_contact_flat_out", "--no-report", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    result = json.loads((out / "heavy_contact_flat_out" / "result.json").read_text())
    assert res.returncode == 0, (res.stdout[-3000:], res.stderr[-3000:], result["checks"])
    assert result["passed"] and result["rig_time_s"] == pytest.approx(6.0, abs=0.05)
    assert not any(e["level"] == "STALE" for e in result["alarm_events"])
    run = read_bag(out / "heavy_contact_flat_out" / "bag")
    statuses = [a["values"] for a in run.alarms if "frames_incomplete" in a["values"]]
    assert statuses, "no monitor status recorded"
    assert {s["frames_incomplete"] for s in statuses} == {"0"}
    assert {s["late_blocks"] for s in statuses} == {"0"}
    assert float(statuses[-1]["data_time_s"]) >= 6.0 - 0.011  # every frame analysed
