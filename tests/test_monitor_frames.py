"""The monitor frame by frame as recorded: levels, indicators, messages, statuses and events.

tests/data/monitor_frames.json.gz holds the records of the cases of tests/monitor_cases.py (a
seal whirling into contact with the film from h_min and from the probes, hostile input, blocks
lost, late and repeated, the meter stream around its frames, two sources, live timing, no contact
channel, the node's calls) as the analyser of before the monitor became a pipeline of stages gave
them (``bench/monitor_equivalence.py store --tree <that tree>``). Today's analyser must give the
same: after every frame its data time, every indicator, every channel's level and onset, the
overall level, message and data quality, the status values that changed; after every call its
result (alarm events, statuses, level changes). Floats to 1e-12 (the same bits on this machine;
the margin is for another CPU's FFT and LAPACK kernels), everything else exactly.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import monitor_cases
import pytest

from seal_monitor_pkg.core.analyser import SealAnalyser

pytestmark = pytest.mark.unit

STORED = Path(__file__).parent / "data" / "monitor_frames.json.gz"


@pytest.fixture(scope="module")
def stored() -> dict:
    with gzip.open(STORED, "rt") as f:
        return json.load(f)


def test_the_stored_cases_are_the_cases(stored):
    assert sorted(stored) == sorted(monitor_cases.CASES)
    # each is a real case: frames analysed, some STALE, some alarms, the node's calls answered
    levels = {lv for rec in stored.values() for lv in (f[3][0] for f in rec["frames"])}
    assert levels == {0, 1, 2, 3}
    assert sum(len(rec["frames"]) for rec in stored.values()) > 1500


@pytest.mark.parametrize("name", sorted(monitor_cases.CASES))
def test_every_frame_is_as_recorded(stored, name):
    got = json.loads(json.dumps(monitor_cases.run_case(name, SealAnalyser)))
    want = stored[name]
    assert len(got["frames"]) == len(want["frames"]), name
    diffs = list(monitor_cases.differences(got, want, name, rel=1e-12))
    assert not diffs, "\n".join(diffs[:20])


def test_a_changed_analyser_is_seen(stored, monkeypatch):
    """The comparison can fail: an analyser whose film margin is off by one part in 1e9, or
    whose overall message differs, is caught."""
    from seal_monitor_pkg.core import analyser

    real = analyser.min_of_median5
    monkeypatch.setattr(analyser, "min_of_median5", lambda h: real(h) * (1.0 + 1e-9))
    got = json.loads(json.dumps(monitor_cases.run_case("hostile", SealAnalyser)))
    assert any(monitor_cases.differences(got, stored["hostile"], "hostile", rel=1e-12))
