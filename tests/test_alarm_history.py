"""The alarm history: a slow consumer, a real process, misses no level change of a burst.

The monitor publishes every level change on ``seal/alarm_changes`` (and each indicator's on
``seal/indicator_changes``), numbered, reliable, transient-local, keep-last 1000. A burst of
changes: 1 N spikes at 50 Hz on the contact-force channel of a noncontacting seal, with the
contact-force setpoints at 0.5 / 0.9 N and no off-delay, so that the level moves between OK and
ERROR frame by frame (tens of changes a second). The consumer blocks 1 s inside its callback
several times during the burst, as a trip logic under load would; it must still receive every
change, in order, with the sequence the monitor gave it. The monitor's latched state reaches a
subscriber that joins afterwards.
"""

from __future__ import annotations

import itertools
import json
import signal
import subprocess
import sys
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray

from seal_sim_pkg.interface.contract import (
    ALARM_CHANGES_QOS_DEPTH,
    MONITOR_STATUS_NAME,
    TOPIC_ALARM,
    TOPIC_ALARM_CHANGES,
    TOPIC_INDICATOR_ALARMS,
    TOPIC_INDICATOR_CHANGES,
    monitor_indicator_status_name,
)
from seal_sim_pkg.ros.qos import indicator_alarms_qos
from seal_sim_pkg.testing import Listener, NodeProcess

from conftest import REPO

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CONFIG = REPO / "config"
CONSUMER = REPO / "tests" / "slow_alarm_consumer.py"
PRESET = CONFIG / "set1_no_contact.yaml"
#: the consumer is busy for this long inside its callback, at these level changes it sees
BLOCK_S = 1.0
BLOCK_AT = (10, 60, 110, 160)
#: changes the burst must reach before the stream stops
CHANGES = 220
OTHER_INDICATORS = (
    "film_margin",
    "nonsync_fraction",
    "harmonic_count",
    "poincare_scatter",
    "torque_rise",
    "temperature_rate",
)


def _monitor_args() -> list[str]:
    args = ["--params-file", str(CONFIG / "monitor.yaml"), "--params-file", str(PRESET)]
    for name, value in (
        ("off_delay_s", "0.0"),
        ("contact_force.alert", "0.5"),
        ("contact_force.danger", "0.9"),
        ("contact_force.deadband", "0.1"),
    ):
        args += ["-p", f"{name}:={value}"]
    for ind in OTHER_INDICATORS:  # only the contact force moves the level
        args += ["-p", f"{ind}.enabled:=false"]
    return args


def _consumer(env, log_path, topic: str, depth: int) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, str(CONSUMER), topic, str(depth), str(BLOCK_S), *map(str, BLOCK_AT)],
        env=env,
        stdout=open(log_path, "w"),
        stderr=subprocess.STDOUT,
    )


def _read(log_path) -> tuple[list[dict], list[list[float]]]:
    lines = [json.loads(x) for x in log_path.read_text().splitlines() if x.startswith("{")]
    return [x for x in lines if "change" in x], [x["blocked"] for x in lines if "blocked" in x]


def _key(sequence: int, level: int, t: float) -> tuple[int, int, float | None]:
    return sequence, level, None if t != t else t  # NaN: before the first data


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


def test_a_consumer_blocked_for_1_s_in_its_callback_receives_every_change_in_order(
    ros_env, tmp_path
):
    faults = tmp_path / "faults.yaml"
    faults.write_text(
        "simulator:\n  ros__parameters:\n    instrument_faults: "
        '"[{type: spikes, channel: f_z, at: 0.5, amplitude: 1.0, rate_hz: 50.0}]"\n'
    )
    sim_args = [
        "--params-file",
        str(PRESET),
        "--params-file",
        str(faults),
        "-p",
        "real_time_factor:=1.0",
        "-p",
        "wait_for_subscribers:=1",
    ]
    slow_log, old_log = tmp_path / "slow_consumer.log", tmp_path / "old_topic_consumer.log"
    with Listener() as L:
        reference = L.alarm_history()  # fast, in this process: what the monitor published
        indicators = L.alarm_history(TOPIC_INDICATOR_CHANGES)
        mon = NodeProcess("monitor", _monitor_args(), ros_env, tmp_path / "monitor.log")
        with mon:
            slow = _consumer(ros_env, slow_log, TOPIC_ALARM_CHANGES, ALARM_CHANGES_QOS_DEPTH)
            # for comparison: the same consumer on the latched status topic (depth 1 at the
            # monitor), as a trip logic subscribed before the history existed
            old = _consumer(ros_env, old_log, TOPIC_ALARM, 10)
            try:
                L.wait_for(
                    lambda: len(_read(slow_log)[0]) >= 1 and len(_read(old_log)[0]) >= 1,
                    60,
                    "both consumers hearing the monitor",
                )
                sim = NodeProcess("simulator", sim_args, ros_env, tmp_path / "sim.log")
                with sim:
                    L.wait_for(
                        lambda: len(reference.entries) >= CHANGES,
                        180,
                        f"{CHANGES} level changes of the monitor",
                    )
                with L.lock:
                    last = reference.entries[-1].sequence
                # the slow consumer catches up with everything published
                L.wait_for(
                    lambda: any(m["sequence"] >= last for m in _read(slow_log)[0]),
                    60,
                    f"the slow consumer reaching change {last}",
                )
            finally:
                _stop(slow)
                _stop(old)
    with L.lock:
        published = [_key(e.sequence, e.level, e.t) for e in reference.entries]
        assert reference.missed == 0 and len(reference.streams) == 1
        assert indicators.missed == 0
        contact_changes = [
            e for e in indicators.entries if e.values["indicator"] == "contact_force"
        ]
    got, blocks = _read(slow_log)
    # each change, in order, numbered 1..N without a gap, as the monitor published it
    received = [_key(m["sequence"], m["level"], m["t"]) for m in got]
    assert [s for s, _, _ in received] == list(range(1, len(received) + 1))
    assert len(received) >= last
    n = min(len(received), len(published))
    assert received[:n] == published[:n]
    # the blocks were real, inside a burst: changes were published while the consumer slept
    assert len(blocks) == len(BLOCK_AT), blocks
    during = [sum(1 for e in reference.entries if a <= e.arrived <= b) for a, b in blocks]
    assert max(during) >= 10, during
    # the indicator's own history moved with it, numbered the same way
    assert len(contact_changes) >= CHANGES // 2
    # the latched status topic, for comparison: what a depth-limited subscriber of it saw
    old_got, _ = _read(old_log)
    levels = [m["level"] for m in old_got]
    seen = sum(1 for a, b in itertools.pairwise(levels) if a != b)
    print(
        f"burst: {during} changes published during the slow consumer's 1 s blocks; "
        f"history consumer received {len(received)} of {len(published)}; the latched topic's "
        f"consumer saw {seen} level changes"
    )


def test_a_late_joiner_gets_the_history_and_the_current_state(ros_env, tmp_path):
    mon = NodeProcess("monitor", _monitor_args(), ros_env, tmp_path / "monitor.log")
    with mon:
        time.sleep(2.0)  # the monitor is up; nobody listened to it so far
        with Listener("late_joiner") as L:
            history = L.alarm_history()
            indicators = L.alarm_history(TOPIC_INDICATOR_CHANGES)
            state = L.subscribe(DiagnosticArray, TOPIC_INDICATOR_ALARMS, indicator_alarms_qos())
            L.wait_for(
                lambda: bool(history.entries) and len(indicators.entries) >= 7 and bool(state),
                60,
                "the monitor's history and its indicators' state",
            )
            first = history.entries[0]
            # sequence 1: the monitor's state at its start (no data yet: STALE), delivered late
            assert first.sequence == 1 and first.previous is None and first.level == 3
            assert first.name == MONITOR_STATUS_NAME and history.missed == 0
            # one sequence over all indicators: 1..7 their states at start
            assert [e.sequence for e in indicators.entries[:7]] == list(range(1, 8))
            names = {e.name for e in indicators.entries[:7]}
            expected = {
                monitor_indicator_status_name(n) for n in ("contact_force", *OTHER_INDICATORS)
            }
            assert names == expected and all(e.level == 0 for e in indicators.entries[:7])
            # the latched current state of every indicator
            arr = state[-1][1]
            assert {s.name for s in arr.status} == expected
