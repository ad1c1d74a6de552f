"""Instrument faults on the meter stream, and what the monitor core makes of them: a faulty meter
is not OK, never a contact (seal_monitor_pkg/core/meter_checks.py).

The rig's meter channels (shaft_speed, leakage, friction_torque, friction_power,
face_temperature, coning) take every channel fault; the monitor reads the torque, the speed, the
face temperature and the coning for its torque_rise and temperature_rate indicators."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seal_monitor_pkg import MonitorSettings, SealAnalyser
from seal_monitor_pkg.core import meter_checks
from seal_monitor_pkg.core import meters as meters_module
from seal_sim_pkg import Simulation
from seal_sim_pkg.core.instruments import FaultSet, parse_faults
from seal_sim_pkg.core.rig import Rig
from seal_sim_pkg.interface.contract import OK, WARN

from conftest import preset

pytestmark = pytest.mark.unit


def _run(faults, seconds=4.5, name="set1_no_contact"):
    """The rig with ``faults`` on a noncontacting seal, every stream fed to the monitor core.

    Returns the analyser and, per frame, (t, overall level, torque_rise, temperature_rate,
    meter_problem, overall message).
    """
    p = preset(name)
    rig = Rig(Simulation(p), 0.01, faults=FaultSet(parse_faults(faults), seed=1))
    an = SealAnalyser(MonitorSettings(surface_sigma=p.surface_sigma, clearance=p.clearance))
    trace = []
    for b in rig.blocks(seconds):
        for kind, channels, rows in b.blocks.feeds():
            an.feed(kind, channels, rows)
        v = an.values
        trace.append(
            (
                b.blocks.t1,
                an.overall_level,
                v["torque_rise"],
                v["temperature_rate"],
                an.meter_problem,
                an.overall_message,
            )
        )
    return an, trace


#: the catalogue's three meter faults (config/scenarios/meter_*.yaml), earlier and shorter
DROPOUT = {
    "type": "dropout",
    "channel": "friction_torque",
    "at": 1.5,
    "duration": 1.5,
    "value": 0.0,
}
STUCK = {"type": "stuck", "channel": "face_temperature", "at": 1.0, "duration": 2.0}
DRIFT = {"type": "drift", "channel": "friction_torque", "at": 1.5, "duration": 3.0, "rate": 2.5e-3}


def _levels(trace):
    return {lvl for _, lvl, *_ in trace}


@pytest.mark.slow  # the rig run with its faults into the monitor
def test_a_torque_meter_reading_zero_is_not_ok_and_no_contact():
    _, trace = _run([DROPOUT])
    assert _levels(trace) == {OK}
    during = [row for row in trace if 1.6 <= row[0] < 2.95]
    assert all(row[4] and "friction_torque dropped out" in row[4] for row in during)
    assert all("meters not OK: friction_torque dropped out" in row[5] for row in during)
    assert all(row[4] is None and "not OK" not in row[5] for row in trace if row[0] > 3.05)
    # the baseline kept its value: after the meter's return the rise is what it was before
    after = [row[2] for row in trace if row[0] > 3.2]
    assert np.nanmax(after) < 0.1


@pytest.mark.slow  # the rig run with its faults into the monitor
def test_a_stuck_thermocouple_is_not_ok_and_its_jump_back_is_no_rate():
    _, trace = _run([STUCK])
    assert _levels(trace) == {OK}
    stuck = [row for row in trace if 1.55 <= row[0] < 2.99]
    assert all(row[4] and "face_temperature stuck" in row[4] for row in stuck)
    assert all(math.isnan(row[3]) for row in stuck)  # the rate withheld while it is not OK
    jump = [row for row in trace if 3.0 <= row[0] < 3.02]
    assert any(row[4] and "face_temperature stepped by" in row[4] for row in jump)
    # the rate again, from the readings after the jump only: the warm-up's, below 4 K/s
    later = [row[3] for row in trace if row[0] > 3.6]
    assert later and all(0.5 < r < 3.0 for r in later)


@pytest.mark.slow  # the rig run with its faults into the monitor
def test_a_slow_drift_of_the_torque_meter_is_followed_by_its_baseline():
    _, trace = _run([DRIFT])
    assert _levels(trace) == {OK}
    assert np.nanmax([row[2] for row in trace]) < 0.1  # alert 0.15
    assert all(row[4] is None for row in trace)  # a drift is no implausible reading


@pytest.mark.slow  # the rig run with its faults into the monitor
def test_without_the_meter_checks_the_same_faults_raise_contact_alarms(monkeypatch):
    """The checks are what keeps these faults from alarming (the test can fail)."""
    monkeypatch.setattr(meters_module, "torque_dropped_out", lambda *a: False)
    _, trace = _run([DROPOUT])
    assert max(lvl for _, lvl, *_ in trace) >= WARN  # the return reads as a torque rise

    def no_steps(self, t, temp):
        steps, _, _ = original(self, t, temp)
        return np.zeros_like(steps), False, None

    original = meter_checks.TemperatureCheck.check
    monkeypatch.setattr(meter_checks.TemperatureCheck, "check", no_steps)
    _, trace = _run([STUCK])
    assert max(lvl for _, lvl, *_ in trace) >= WARN  # the jump back reads as a heating rate


def test_the_checks_of_one_reading():
    assert meter_checks.torque_dropped_out(0.0, 1000.0, 0.0, None)
    assert meter_checks.torque_dropped_out(0.0, -1000.0, 0.0, 2e-3)  # reverse rotation too
    assert meter_checks.torque_dropped_out(-0.1, 1000.0, -1e-3, 2e-3)
    assert not meter_checks.torque_dropped_out(-0.1, -1000.0, -1e-3, None)  # reverse: negative
    assert meter_checks.torque_dropped_out(0.01, 1000.0, 1e-4, 1e-3)  # a tenth of its baseline
    assert not meter_checks.torque_dropped_out(0.1, 1000.0, 5e-4, 1e-3)  # half: a film can
    assert meter_checks.coning_stepped(1e-4, 3e-4)
    assert not meter_checks.coning_stepped(1e-4, 1.05e-4) and not meter_checks.coning_stepped(
        None, 1
    )
    check = meter_checks.TemperatureCheck(stuck_time_s=0.5)
    t = np.arange(0.0, 0.3, 0.01)
    steps, stuck, why = check.check(t, 300.0 + 0.1 * t)
    assert not steps.any() and not stuck and why is None
    temp = np.full(t.size, 300.03)
    temp[10:] = 305.0  # a step, then constant
    steps, stuck, why = check.check(t + 0.3, temp)
    assert steps.tolist() == [False] * 10 + [True] + [False] * 19 and "stepped by 4.97 K" in why
    steps, stuck, why = check.check(t + 0.6, np.full(t.size, 305.0))  # constant since 0.4 s
    assert not stuck and why is None  # for 0.49 s
    steps, stuck, why = check.check(t + 0.9, np.full(t.size, 305.0))
    assert stuck and "face_temperature stuck for 0.79 s" in why and not steps.any()
    check.reset()
    assert check.check(t, np.full(t.size, 305.0))[1] is False  # a restarted stream


#: each channel fault on each meter channel the monitor reads, sized for the channel (set 1: a
#: friction torque of 0.25 N m, 250 W, 293-301 K, coning 1e-4 rad, 1000 rad/s)
SIZES = {
    "friction_torque": {"offset": 0.1, "rate": 2.5e-3, "amplitude": 0.2, "std": 0.02, "high": 0.1},
    "friction_power": {
        "offset": 50.0,
        "rate": 10.0,
        "amplitude": 100.0,
        "std": 10.0,
        "high": 100.0,
    },
    "shaft_speed": {
        "offset": -200.0,
        "rate": -20.0,
        "amplitude": 300.0,
        "std": 20.0,
        "high": 900.0,
    },
    "face_temperature": {"offset": 3.0, "rate": 1.0, "amplitude": 20.0, "std": 0.5, "high": 296.0},
    "leakage": {"offset": 1e-6, "rate": 1e-6, "amplitude": 1e-5, "std": 1e-6, "high": 0.0},
    "coning": {"offset": 2e-4, "rate": 2e-5, "amplitude": 1e-3, "std": 1e-5, "high": 5e-5},
}


def _fault(kind, channel):
    size = SIZES[channel]
    f = {"type": kind, "channel": channel, "at": 1.5, "duration": 2.0}
    key = {"bias": "offset", "drift": "rate", "spikes": "amplitude", "noise": "std"}.get(kind)
    if key:
        f[key] = size[key]
    if kind == "dropout":
        f["value"] = 0.0
    if kind == "clip":
        f["high"] = size["high"]
    return f


#: what no rule tells from the seal (docs/alarm_testing.md, "Faulty meters"): the torque indicator
#: is a rise of T / (n J) over its baseline, so a torque or speed reading off by a sizeable
#: amount (a bias, spikes, noise, a clipped range) reads as a rise, as contact does
READ_AS_A_RISE = {
    (kind, channel)
    for kind in ("bias", "spikes", "noise", "clip")
    for channel in ("friction_torque", "shaft_speed")
}


KINDS = ("dropout", "stuck", "bias", "drift", "spikes", "noise", "clip")


@pytest.mark.slow
@pytest.mark.parametrize(
    ("kind", "channel"),
    [(k, c) for k in KINDS for c in sorted(SIZES) if (k, c) not in READ_AS_A_RISE],
)
def test_no_meter_fault_raises_a_contact_alarm_on_a_noncontacting_seal(kind, channel):
    _, trace = _run([_fault(kind, channel)], seconds=5.0)
    assert _levels(trace) == {OK}, (kind, channel)
    # a dropout to NaN (the default) as well: those blocks are left out
    if kind == "dropout":
        f = _fault(kind, channel)
        del f["value"]
        assert _levels(_run([f], seconds=4.0)[1]) == {OK}, channel
