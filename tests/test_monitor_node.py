"""Simulator + monitor as separate processes + a test subscriber on seal/contact_alarm."""

from __future__ import annotations

import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from seal_sim_pkg.interface.blocks import unpack_block
from seal_sim_pkg.testing import Listener, NodeProcess

from conftest import REPO

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CONFIG = REPO / "config"
MONITOR_YAML = CONFIG / "monitor.yaml"
ALARM_SUB_QOS = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
OK, WARN, ERROR, STALE = 0, 1, 2, 3


def alarm_view(msg: DiagnosticStatus):
    level = msg.level if isinstance(msg.level, int) else msg.level[0]
    return level, msg.message, {kv.key: kv.value for kv in msg.values}


def start(L: Listener, env, tmp_path, preset: str, sim_args=(), mon_args=()):
    """Monitor and simulator given the same preset (its '/**' section holds the seal's sigma)."""
    alarms = L.subscribe(DiagnosticStatus, "seal/contact_alarm", ALARM_SUB_QOS, alarm_view)
    mon = NodeProcess(
        "monitor",
        [
            "--params-file",
            str(MONITOR_YAML),
            "--params-file",
            str(CONFIG / f"{preset}.yaml"),
            *mon_args,
        ],
        env,
        tmp_path / "monitor.log",
    )
    sim = NodeProcess(
        "simulator",
        [
            "--params-file",
            str(CONFIG / f"{preset}.yaml"),
            "-p",
            "wait_for_subscribers:=1",
            *sim_args,
        ],
        env,
        tmp_path / "sim.log",
    )
    return alarms, mon, sim


def levels(alarms):
    return [a[0] for _, a in alarms]


def last_level(alarms):
    """Level of the newest alarm message, None before the first has arrived."""
    return alarms[-1][1][0] if alarms else None


def test_heavy_contact_raises_error_with_the_onset(ros_env, tmp_path):
    with Listener() as L:
        spectra = L.subscribe(
            Float64MultiArray, "seal/spectrum", 10, lambda m: unpack_block(m, row_label="order")
        )
        diags = L.subscribe(
            DiagnosticArray,
            "/diagnostics",
            100,
            lambda m: [s.name for s in m.status if s.hardware_id == "seal_rig"],
        )
        alarms, mon, sim = start(
            L,
            ros_env,
            tmp_path,
            "set2_heavy_contact",
            sim_args=["-p", "real_time_factor:=0.0"],
        )
        with mon:
            # matched on the alarm before data flows: a late match of the transient-local depth-1
            # alarm would deliver only the latest status, not the change at the onset
            L.wait_for(lambda: len(alarms) > 0, timeout=60, what="the monitor's first status")
            with sim:
                L.wait_for(
                    lambda: ERROR in levels(alarms),
                    timeout=90,
                    what="ERROR on seal/contact_alarm",
                )
                L.wait_for(
                    lambda: len(spectra) > 0 and any(diags_ for _, diags_ in diags),
                    timeout=30,
                    what="spectrum and diagnostics",
                )
        with L.lock:
            err = next(a for _, a in alarms if a[0] == ERROR)
            channels, rows = spectra[-1][1]
            names = [n for _, d in diags for n in d]
    _level, message, values = err
    assert "heavy contact" in message and ("film_margin" in message or "contact_force" in message)
    onset = float(values["onset_time_s"])
    assert (
        0.0 <= onset <= float(values["data_time_s"]) < 1.0
    )  # set 2 touches within its first revolutions
    assert values["level"] == "ERROR" and float(values["film_margin"]) < 3.0
    assert (
        channels == ("order", "gamma_xi", "gamma_eta", "whirl")
        and rows[:, 0].min() < 0 < rows[:, 0].max()
    )
    assert "seal_rig monitor: contact" in names and "seal_rig monitor: poincare_scatter" in names


@pytest.mark.timing  # STALE within 3.5 s of the stall
def test_no_contact_stays_ok_and_a_stalled_stream_turns_stale(ros_env, tmp_path):
    with Listener() as L:
        tilt = L.subscribe(
            Float64MultiArray, "seal/tilt", 1000, lambda m: unpack_block(m)[1][-1, 0]
        )
        # x2, not flat out: at x0 the core (15x real time on set 1) outruns the monitor, which then
        # works through a backlog of blocks and cannot show the stall on time
        alarms, mon, sim = start(
            L,
            ros_env,
            tmp_path,
            "set1_no_contact",
            sim_args=["-p", "real_time_factor:=2.0"],
        )
        with mon, sim:
            L.wait_for(
                lambda: len(tilt) > 0 and tilt[-1][1] > 8.0, timeout=120, what="8 s of rig time"
            )
            L.wait_for(lambda: OK in levels(alarms), timeout=20, what="OK from the monitor")
            with L.lock:
                before = list(alarms)
            # stall the stream: STALE within the stale timeout and the next 1 Hz status
            assert L.call(SetBool, "seal/pause", SetBool.Request(data=True)).success
            t_pause = time.monotonic()
            L.wait_for(lambda: last_level(alarms) == STALE, timeout=10, what="STALE")
            stale_after = time.monotonic() - t_pause
            with L.lock:
                stale_msg = alarms[-1][1][1]
            assert L.call(SetBool, "seal/pause", SetBool.Request(data=False)).success
            L.wait_for(
                lambda: last_level(alarms) == OK, timeout=20, what="OK after the stream resumed"
            )
    seen = [a[0] for _, a in before]
    assert OK in seen and WARN not in seen and ERROR not in seen, [
        a for _, a in before if a[0] != OK
    ]
    # the preset gave the monitor the seal's own sigma: no false WARN, no mismatch reported
    last_values = before[-1][1][2]
    assert float(last_values["surface_sigma_m"]) == 1.0e-7 and last_values["seal_mismatch"] == ""
    assert "no data" in stale_msg and stale_after < 3.5


def test_latched_alarm_clears_only_through_alarm_reset(ros_env, tmp_path):
    with Listener() as L:
        alarms, mon, sim = start(
            L,
            ros_env,
            tmp_path,
            "set1_light_contact",
            sim_args=["-p", "real_time_factor:=0.0"],
            mon_args=["-p", "latching:=true"],
        )
        with mon, sim:
            L.wait_for(lambda: WARN in levels(alarms), timeout=90, what="WARN (light contact)")
            # a bad setpoint change is refused with the reason
            res = L.set_parameters("monitor", **{"film_margin.alert": 2.0})
            assert not res[0].successful and "film_margin" in res[0].reason
            # move the setpoints so that the condition is gone: the alarm stays latched
            res = L.set_parameters(
                "monitor", **{"film_margin.alert": 3.2, "contact_force.alert": 30.0}
            )
            assert all(r.successful for r in res), [r.reason for r in res]
            # the live level clears after the 1 s off-delay; the reported one stays, latched
            L.wait_for(lambda: "latched" in alarms[-1][1][1], timeout=20, what="a latched alarm")
            with L.lock:
                last = alarms[-1][1]
            assert last[0] == WARN
            res = L.call(Trigger, "seal/alarm_reset", Trigger.Request())
            assert res.success and "cleared" in res.message
            L.wait_for(lambda: last_level(alarms) == OK, timeout=10, what="OK after alarm_reset")


def test_bad_monitor_and_recorder_parameters_stop_with_a_clear_message(ros_env, tmp_path):
    import subprocess

    from seal_sim_pkg.testing import BIN

    cases = [
        (
            "monitor",
            ["--params-file", str(MONITOR_YAML), "-p", "surface_sigma:=-1.0"],
            ("surface_sigma", "-1.0"),
        ),
        (
            "monitor",
            ["--params-file", str(MONITOR_YAML), "-p", "film_margin.alert:=2.0"],
            ("film_margin", "danger"),
        ),
        (
            "monitor",
            ["--params-file", str(MONITOR_YAML), "-p", "off_delay_s:=-3.0"],
            ("off_delay_s", "-3.0"),
        ),
        ("recorder", ["-p", "split_duration_s:=1.0"], ("bag_path",)),  # no bag_path given
        (
            "recorder",
            ["-p", f"bag_path:={tmp_path / 'b'}", "-p", "split_duration_s:=0.0"],
            ("split_duration_s", "0.0"),
        ),
    ]
    for exe, args, words in cases:
        proc = subprocess.run(
            [str(BIN / exe), "--ros-args", *args],
            env=ros_env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert proc.returncode == 2, (exe, args, proc.stdout + proc.stderr)
        for w in words:
            assert w in proc.stderr, (exe, w, proc.stderr)
