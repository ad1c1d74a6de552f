"""Scenarios without ROS: the catalogue, validation of files, the timeline, scoring."""

from __future__ import annotations

import pytest

from seal_sim_pkg.core.scenario import (
    Scenario,
    TruthRecord,
    catalogue,
    load_scenario,
    parse_schedule,
    score,
    simulator_timeline,
)
from seal_sim_pkg.interface.contract import ERROR, OK, STALE, WARN
from seal_sim_pkg.interface.paramspec import ParameterError

pytestmark = pytest.mark.unit

REQUIRED = {
    "no_contact_steady",
    "light_contact",
    "heavy_contact",
    "flat_face_failure",
    "speed_ramp_contact_onset",
    "shutdown_to_stop",
    "probe_dropout",
    "probe_stuck",
    "probe_drift",
    "keyphasor_loss",
    "stream_stall",
    "simulator_restart",
    "chattering_at_setpoint",
    "latched_danger_reset",
}


@pytest.fixture(scope="module")
def scenarios() -> dict[str, Scenario]:
    return {sc.name: sc for sc in (load_scenario(p) for p in catalogue())}


def test_the_catalogue_has_the_required_scenarios_and_every_file_validates(scenarios):
    assert len(scenarios) >= 20
    assert set(scenarios) >= REQUIRED, REQUIRED - set(scenarios)
    for sc in scenarios.values():
        assert sc.description and "\n" not in sc.description.splitlines()[0]
        assert sc.expect


def _contact_scenario(sc: Scenario) -> bool:
    return any(e.kind == "alarm" for e in sc.expect)


def test_fault_scenarios_forbid_alarms_without_contact_and_contact_scenarios_demand_one(scenarios):
    """The catalogue encodes the rule: a fault alone raises no WARN/ERROR; contact raises one."""
    for sc in scenarios.values():
        kinds = {e.kind for e in sc.expect}
        if sc.faults and not _contact_scenario(sc):
            assert "never" in kinds or "no_alarm_without_contact" in kinds, sc.name
            never = [e for e in sc.expect if e.kind == "never"]
            assert any(e.level == WARN for e in never) or "no_alarm_without_contact" in kinds
        if sc.faults and _contact_scenario(sc):
            assert "never_ok_in_contact" in kinds, sc.name  # a fault must not hide the contact
        if _contact_scenario(sc):
            assert any(e.kind == "alarm" and e.after == "contact_onset" for e in sc.expect) or (
                sc.name == "speed_excursion"
            ), sc.name


def _write(tmp_path, text: str):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return p


BASE = "preset: set1_no_contact\nduration: 2.0\nexpect: [{final: OK}]\n"


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        ("colour: red\n", ["unknown key(s) colour"]),
        (
            "set: {viscosity: 1.0e-3}\ntimeline: [{at: 1.0, set: {viscosity: 2.0e-3}}]\n",
            ["viscosity", "cannot change while the stream runs"],
        ),
        ("timeline: [{at: 1.0, set: {shaft_speed: -5.0}}]\n", ["shaft_speed", "-5"]),
        ("timeline: [{at: 1.0, call: dance}]\n", ["call must be one of", "alarm_reset"]),
        ("faults: [{type: melt, channel: probe_0}]\n", ["unknown fault type 'melt'"]),
        ("faults: [{type: stuck, channel: probe_9}]\n", ["unknown channel 'probe_9'"]),
        ("set: {warp_factor: 9}\n", ["unknown simulator parameter(s) warp_factor"]),
        ("pace: 500\n", ["'pace' = 500"]),
    ],
)
def test_bad_scenarios_are_refused_naming_what_is_wrong(tmp_path, extra, words):
    with pytest.raises(ParameterError) as info:
        load_scenario(_write(tmp_path, BASE + extra))
    for w in words:
        assert w in str(info.value), (w, str(info.value))
    assert "s.yaml" in str(info.value)


@pytest.mark.parametrize(
    ("expect", "words"),
    [
        ("[{never: LOUD}]", ["level 'LOUD'", "OK, WARN, ERROR, STALE"]),
        ("[{alarm: WARN}]", ["needs within_s or within_revs"]),
        ("[{alarm: WARN, after: lunch, within_s: 1}]", ["'after' = 'lunch'"]),
        ("[{stale: true}]", ["needs within_s"]),
        ("[{reset: maybe}]", ["accepted or refused"]),
        ("[{final: OK, within_s: 3}]", ["unknown key(s) within_s"]),
        ("[{wish: pony}]", ["is not an expectation"]),
        ("[]", ["at least one expectation"]),
    ],
)
def test_bad_expectations_are_refused(tmp_path, expect, words):
    text = f"preset: set1_no_contact\nduration: 2.0\nexpect: {expect}\n"
    with pytest.raises(ParameterError) as info:
        load_scenario(_write(tmp_path, text))
    for w in words:
        assert w in str(info.value), (w, str(info.value))


def test_a_monitor_setting_it_would_refuse_is_refused_before_anything_runs(tmp_path):
    from seal_sim_pkg.app.monitor_overrides import check_monitor_overrides

    sc = load_scenario(_write(tmp_path, BASE + "monitor: {film_source: tea_leaves}\n"))
    with pytest.raises(ParameterError, match="film_source"):
        check_monitor_overrides(sc)
    sc = load_scenario(
        _write(tmp_path, BASE + "monitor: {film_margin: {alert: 2.0, danger: 3.0}}\n")
    )
    with pytest.raises(ParameterError, match="film_margin"):
        check_monitor_overrides(sc)


def test_schedule_steps_are_validated_and_sorted():
    steps = parse_schedule(
        [
            {"at": 3.0, "set": {"shaft_speed": 500.0}},
            {"at": 1.0, "name": "hold here", "hold": True},
        ]
    )
    assert [(s.at, s.hold) for s in steps] == [(1.0, True), (3.0, False)]
    with pytest.raises(ParameterError, match="needs 'set"):
        parse_schedule([{"at": 1.0}])
    with pytest.raises(ParameterError, match="'hold' = 'yes'"):
        parse_schedule([{"at": 1.0, "hold": "yes", "set": {}}])


def test_after_a_restart_the_rest_of_the_timeline_and_faults_move_onto_the_new_clock(tmp_path):
    sc = load_scenario(
        _write(
            tmp_path,
            BASE.replace("duration: 2.0", "duration: 6.0")  # the timeline must end before the end
            + "timeline: [{at: 1.0, set: {coning: 2.0e-4}}, {at: 3.0, call: restart_simulator},"
            " {at: 4.0, set: {shaft_speed: 800.0}}, {at: 5.0, call: alarm_reset}]\n"
            "faults: [{type: stuck, channel: probe_0, at: 2.0, duration: 2.5},"
            " {type: bias, channel: probe_1, at: 0.5, duration: 1.0, offset: 1.0e-6}]\n",
        )
    )
    steps, faults = simulator_timeline(sc, 0.0)
    assert [(s["at"], s.get("hold", False)) for s in steps] == [
        (1.0, False),
        (3.0, True),
        (4.0, False),
        (5.0, True),
    ]
    steps, faults = simulator_timeline(sc, 3.0)
    assert [(s["at"], s.get("hold", False)) for s in steps] == [(1.0, False), (2.0, True)]
    assert faults == [{"type": "stuck", "channel": "probe_0", "at": 0.0, "duration": 1.5}]


# ---------------------------------------------------------------------- scoring
def truth(spans, t_end=10.0, faults=(), speed=1000.0, dt=0.01):
    """Ground truth in blocks of ``dt``: contact inside ``spans``, faults inside their windows."""
    out = []
    n = round(t_end / dt)
    for k in range(n):
        t0, t1 = k * dt, (k + 1) * dt - 1e-6
        contact = any(a <= t0 < b for a, b in spans)
        active = tuple(name for name, a, b in faults if a <= t0 < b)
        out.append(TruthRecord(t0, t1, contact, 3.0 if contact else 20.0, 0.0, active, "", speed))
    return out


def run_score(expect: str, alarms, tr, resets=()):

    sc = load_scenario_text(expect)
    return score(sc, alarms, tr, resets)


def load_scenario_text(expect: str) -> Scenario:
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "x.yaml"
        # two alarm_reset calls and a fault: the expectations of them must be possible (the
        # scoring below is of the truth and the answers given, not of these)
        p.write_text(
            "preset: set1_no_contact\nduration: 10.0\n"
            "timeline: [{at: 5.0, call: alarm_reset}, {at: 6.0, call: alarm_reset}]\n"
            "faults: [{type: stall, at: 2.0, duration: 0.01}]\n"
            f"expect: {expect}\n"
        )
        return load_scenario(p)


def test_alarm_latency_is_measured_in_revolutions_from_the_truths_onset():
    tr = truth([(2.0, 6.0)])
    alarms = [(0.01, OK, ""), (2.05, WARN, ""), (2.2, ERROR, "")]
    (c,) = run_score("[{alarm: WARN, after: contact_onset, within_revs: 10}]", alarms, tr)
    # 0.05 s at 1000 rad/s = 7.96 revolutions
    assert c.passed and c.measured["latency_revs"] == pytest.approx(0.05 * 1000 / 6.2832, rel=1e-3)
    (c,) = run_score("[{alarm: ERROR, after: contact_onset, within_revs: 10}]", alarms, tr)
    assert not c.passed and "rev after contact_onset" in c.why
    (c,) = run_score("[{alarm: WARN, after: contact_onset, within_s: 0.01}]", [(0.01, OK, "")], tr)
    assert not c.passed and "no WARN" in c.why


def test_false_alarms_and_never_count_what_they_say():
    tr = truth([(2.0, 3.0)])
    alarms = [(0.01, OK, ""), (2.01, WARN, ""), (4.5, OK, ""), (8.0, WARN, "x"), (8.5, OK, "")]
    checks = run_score(
        "[{no_alarm_without_contact: true}, {never: ERROR}, {never: WARN}]", alarms, tr
    )
    assert [c.passed for c in checks] == [False, True, False]
    assert checks[0].measured["false_alarms"] == 1 and "8.000" in checks[0].why
    # STALE is not "WARN or worse" for never
    (c,) = run_score("[{never: WARN}]", [(0.01, OK, ""), (5.0, STALE, "")], truth([]))
    assert c.passed


def test_never_ok_in_contact_allows_the_grace_and_stale_but_not_ok():
    tr = truth([(2.0, 5.0)])
    good = [(0.01, OK, ""), (2.02, WARN, ""), (3.0, STALE, "why"), (4.0, ERROR, ""), (7.0, OK, "")]
    (c,) = run_score("[{never_ok_in_contact: true, grace_revs: 5}]", good, tr)
    assert c.passed
    late = [(0.01, OK, ""), (2.2, WARN, "")]  # 31.8 revolutions late
    (c,) = run_score("[{never_ok_in_contact: true, grace_revs: 5}]", late, tr)
    assert not c.passed and "while the faces touch" in c.why
    (c,) = run_score("[{never_ok_in_contact: true, grace_s: 0.3}]", late, tr)
    assert c.passed
    hidden = [(0.01, OK, ""), (2.02, WARN, ""), (3.0, OK, "fault hid it")]
    (c,) = run_score("[{never_ok_in_contact: true, grace_revs: 5}]", hidden, tr)
    assert not c.passed and "3.000" in c.why


def test_stale_within_and_recovery_from_the_faults_window():
    tr = truth([], faults=[("stall", 2.0, 2.01)])
    alarms = [(0.01, OK, ""), (1.99, STALE, "no data"), (2.012, OK, "")]  # stamped a frame early
    (c,) = run_score(
        "[{stale: true, after: fault_start, within_s: 1.0, recover_within_s: 1.0}]", alarms, tr
    )
    assert c.passed, c.why
    (c,) = run_score(
        "[{stale: true, after: fault_start, within_s: 1.0, recover_within_s: 1.0}]",
        [(0.01, OK, ""), (1.99, STALE, "")],
        tr,
    )
    assert not c.passed and "not back to OK" in c.why
    (c,) = run_score("[{stale: true, after: fault_start, within_s: 1.0}]", [(0.01, OK, "")], tr)
    assert not c.passed


def test_chattering_final_and_reset_answers():
    tr = truth([])
    alarms = [(0.01, OK, "")] + [(1.0 + 0.5 * k, WARN if k % 2 == 0 else OK, "") for k in range(12)]
    checks = run_score("[{max_changes_per_min: 30}, {final: OK}]", alarms, tr)
    assert not checks[0].passed and checks[0].measured["per_min"] == pytest.approx(72.0)
    assert checks[1].passed
    checks = run_score(
        "[{reset: refused, at_call: 1}, {reset: accepted, at_call: 2}]", alarms, tr, [False, True]
    )
    assert all(c.passed for c in checks)
    checks = run_score("[{reset: accepted, at_call: 2}]", alarms, tr, [False])
    assert not checks[0].passed and "None" in checks[0].why


def test_without_truth_every_expectation_fails_and_says_why():
    (c,) = run_score("[{final: OK}]", [(0.01, OK, "")], [])
    assert not c.passed and "no ground truth" in c.why
