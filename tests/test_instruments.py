"""Instrument faults (core): validated before anything runs, acting on what is published only,
and what the monitor core makes of them: a faulty instrument is never a contact."""

from __future__ import annotations

import numpy as np
import pytest

from seal_monitor_pkg import MonitorSettings, SealAnalyser
from seal_sim_pkg import Simulation
from seal_sim_pkg.core.instruments import FaultSet, parse_faults
from seal_sim_pkg.core.rig import frame_series
from seal_sim_pkg.interface.contract import (
    CONTACT_CHANNELS,
    ERROR,
    OK,
    STALE,
    TILT_CHANNELS,
    WARN,
    film_channels,
)
from seal_sim_pkg.interface.paramspec import ParameterError

from conftest import preset

pytestmark = pytest.mark.unit

FILM = film_channels(3)


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ({"type": "sticky", "channel": "probe_0"}, ["unknown fault type 'sticky'", "stuck"]),
        ({"type": "stuck", "channel": "probe_9"}, ["unknown channel 'probe_9'", "probe_2"]),
        ({"type": "bias", "channel": "h_min"}, ["'offset'", "required"]),
        ({"type": "noise", "channel": "h_min", "std": -1.0}, ["'std'", "-1", "must be"]),
        ({"type": "lost_blocks", "probability": 1.5}, ["'probability'", "1.5", "(0, 1]"]),
        ({"type": "stall"}, ["needs a 'duration'"]),
        ({"type": "stuck", "channel": "probe_0", "colour": 3}, ["unknown setting(s) colour"]),
        ({"type": "keyphasor_loss", "channel": "h_min"}, ["'shaft_angle'"]),
        ({"type": "lost_blocks", "streams": ["tilt", "radio"]}, ["streams", "radio"]),
        ({"type": "clip", "channel": "h_min", "low": 1.0, "high": 0.0}, ["'low' must be below"]),
    ],
)
def test_bad_faults_are_refused_by_name(spec, words):
    with pytest.raises(ParameterError) as info:
        parse_faults([spec])
    for w in words:
        assert w in str(info.value), (w, str(info.value))


@pytest.fixture(scope="module")
def frames():
    return _frames_of("set1_no_contact", 2.5)


CHANNELS = {"tilt": TILT_CHANNELS, "film": FILM, "contact": CONTACT_CHANNELS}


def _run(p, frames, faults=(), film_source="h_min"):
    fs = FaultSet(parse_faults(list(faults)), seed=3)
    an = SealAnalyser(
        MonitorSettings(
            surface_sigma=p.surface_sigma,
            clearance=p.clearance,
            coning=p.coning,
            film_source=film_source,
        )
    )
    levels = []
    for i, fr in enumerate(frames):
        for kind in ("tilt", "film", "contact"):
            rows = fs.apply(kind, CHANNELS[kind], fr[kind])
            an.feed(kind, CHANNELS[kind], rows, wall_time_s=0.01 * i)
        levels.append(an.overall_level)
    return an, levels


def test_faults_act_on_the_published_copy_only(frames):
    _, fr = frames
    fs = FaultSet(parse_faults([{"type": "bias", "channel": "probe_1", "at": 0.0, "offset": 1e-6}]))
    clean = fr[0]["film"]
    before = clean.copy()
    out = fs.apply("film", FILM, clean)
    np.testing.assert_array_equal(clean, before)
    np.testing.assert_allclose(out[:, 3] - clean[:, 3], 1e-6)
    np.testing.assert_array_equal(out[:, [0, 1, 2, 4]], clean[:, [0, 1, 2, 4]])


def test_each_channel_fault_does_what_it_says(frames):
    _, fr = frames
    rows = np.concatenate([f["film"] for f in fr[:50]])  # 0 .. 0.5 s
    t = rows[:, 0]

    def one(spec):
        return FaultSet(parse_faults([{"at": 0.2, "duration": 0.2, **spec}]), seed=1).apply(
            "film", FILM, rows
        )[:, 2]

    win = (t >= 0.2) & (t < 0.4)
    assert np.all(np.isnan(one({"type": "dropout", "channel": "probe_0"})[win]))
    stuck = one({"type": "stuck", "channel": "probe_0"})
    assert np.unique(stuck[win]).size == 1 and stuck[win][0] == rows[~win & (t < 0.2), 2][-1]
    drift = one({"type": "drift", "channel": "probe_0", "rate": 1e-5}) - rows[:, 2]
    np.testing.assert_allclose(drift[win], 1e-5 * (t[win] - 0.2), atol=1e-18)
    spikes = one({"type": "spikes", "channel": "probe_0", "amplitude": 1e-6, "rate_hz": 500})
    hits = np.abs(spikes - rows[:, 2]) > 0
    assert hits[win].sum() > 30 and not hits[~win].any()
    clip = one({"type": "clip", "channel": "probe_0", "low": 0.0, "high": 6e-6})
    assert clip[win].max() <= 6e-6 and np.array_equal(clip[~win], rows[~win, 2])
    assert np.array_equal(drift[~win], np.zeros(int((~win).sum())))


@pytest.mark.slow  # three faulted runs: 3-4 s (make test)
def test_stuck_drifting_and_dropped_probes_raise_no_contact_alarm(frames):
    p, fr = frames
    for fault in (
        {"type": "stuck", "channel": "probe_0", "at": 0.5, "duration": 1.5},
        {"type": "drift", "channel": "probe_1", "at": 0.5, "rate": 2e-6},
        {"type": "dropout", "channel": "probe_2", "at": 0.5, "duration": 1.0},
        {"type": "spikes", "channel": "h_min", "at": 0.5, "amplitude": 4e-6, "rate_hz": 50},
    ):
        for source in ("h_min", "probes"):
            an, levels = _run(p, fr, [fault], source)
            assert WARN not in levels and ERROR not in levels, (fault, source, an.overall_message)


def test_the_film_from_the_probes_equals_the_models_and_survives_one_bad_probe(frames):
    p, fr = frames
    an, levels = _run(p, fr, [], "probes")
    ref, _ = _run(p, fr, [], "h_min")
    assert levels[-1] == OK
    assert an.values["film_margin"] == pytest.approx(ref.values["film_margin"], rel=1e-9)
    # one biased probe: named not OK, left out; the film from the other two and u_z
    bias = {"type": "bias", "channel": "probe_1", "at": 1.0, "offset": 1.5e-6}
    an, levels = _run(p, fr, [bias], "probes")
    assert an.probe_status["probe_1"].startswith("not OK") and an.probe_status["probe_0"] == "ok"
    assert levels[-1] == OK and "probe_1 not OK" in an.overall_message
    assert an.values["film_margin"] == pytest.approx(ref.values["film_margin"], rel=1e-6)
    # two biased probes: it cannot tell -- STALE, never an alarm
    an, levels = _run(p, fr, [bias, {**bias, "channel": "probe_2", "offset": -2e-6}], "probes")
    assert levels[-1] == STALE and "cannot be measured" in an.overall_message
    assert WARN not in levels and ERROR not in levels


def test_keyphasor_loss_and_double_trigger_are_stale_not_contact(frames):
    p, fr = frames
    for fault, words in (
        ({"type": "keyphasor_loss", "at": 0.8, "duration": 1.0}, "keyphasor lost"),
        ({"type": "double_trigger", "at": 0.8, "duration": 1.0, "angle": 2.0}, "double trigger"),
        ({"type": "double_trigger", "at": 0.8, "duration": 1.0, "angle": 4.5}, "double trigger"),
    ):
        an, levels = _run(p, fr, [fault])
        assert STALE in levels[90:185] and WARN not in levels and ERROR not in levels, fault
        assert any(words in m for _, lvl, _, m in an.overall_events if lvl == STALE), fault
        assert levels[-1] == OK, (fault, an.overall_message)


def test_stream_faults_decide_publication():
    fs = FaultSet(
        parse_faults(
            [
                {
                    "type": "lost_blocks",
                    "at": 1.0,
                    "duration": 1.0,
                    "probability": 1.0,
                    "streams": ["film"],
                },
                {"type": "late_blocks", "at": 0.0, "duration": 0.5, "max_delay_s": 0.2},
                {"type": "rate_drop", "at": 3.0, "duration": 1.0, "factor": 0.25},
                {"type": "stall", "at": 5.0, "duration": 2.0},
            ]
        ),
        seed=0,
    )
    assert fs.dropped("film", 1.5) and not fs.dropped("tilt", 1.5) and not fs.dropped("film", 2.5)
    delays = [fs.delay_s("tilt", 0.1) for _ in range(100)]
    assert min(delays) >= 0.0 and max(delays) <= 0.2 and max(delays) > 0.1
    assert fs.delay_s("tilt", 0.6) == 0.0
    assert fs.pace_factor(3.5) == 0.25 and fs.pace_factor(4.5) == 1.0
    assert fs.stall(4.9) is None and fs.stall(5.0) is not None
    assert fs.active_names(5.0, 5.01) == ["stall:tilt+film+contact"]


def _frames_of(name: str, seconds: float):
    p = preset(name)
    sim = Simulation(p)
    out, t = [], 0.0
    while t < seconds - 1e-9:
        t += 0.01
        b = frame_series(sim.advance(t), sim.sample_rate)
        out.append({kind: rows for kind, _, rows in b.feeds(("tilt", "film", "contact"))})
    return p, out


def test_a_clipped_probe_is_left_out_without_pulling_the_other_two_with_it(frames):
    """One bad probe must not spoil the run-out fit that judges all three (it made them all
    disagree, frame after frame: STALE and OK alternating)."""
    p, fr = frames
    clip = {"type": "clip", "channel": "probe_2", "at": 1.0, "high": 4.0e-6}
    an, levels = _run(p, fr, [clip], "probes")
    after = levels[110:]
    assert STALE not in after and set(after) == {OK}
    assert an.probe_status["probe_2"].startswith("not OK") and an.probe_status["probe_0"] == "ok"


def test_a_block_arriving_after_its_frame_is_late_not_a_clock_fault(frames):
    p, fr = frames
    """A reliable stream repairing a lost sample delivers it and the ones after it late, in
    order: the contact stream falls 0.6 s behind the other two, then catches up."""
    an = SealAnalyser(MonitorSettings(surface_sigma=p.surface_sigma, clearance=p.clearance))
    held = []
    levels = []
    for i, f in enumerate(fr):
        for kind in ("tilt", "film", "contact"):
            if kind == "contact" and 100 <= i < 160:
                held.append(f[kind])
                continue
            if kind == "contact" and i == 160:  # the repair: the held ones first, in order
                for rows in held:
                    an.feed("contact", CHANNELS["contact"], rows, wall_time_s=0.01 * i)
            an.feed(kind, CHANNELS[kind], f[kind], wall_time_s=0.01 * i)
        levels.append(an.overall_level)
    assert an.clock_faults == 0 and an.late_blocks > 0
    assert set(levels[20:]) == {OK}


def test_the_order_tracking_restarts_after_a_lost_keyphasor(frames):
    """Its return must not resample a revolution across the gap into false harmonics."""
    p, fr = frames
    loss = {"type": "keyphasor_loss", "channel": "shaft_angle", "at": 0.8, "duration": 0.8}
    _, levels = _run(p, fr, [loss])
    assert STALE in levels[80:160] and WARN not in levels and ERROR not in levels
    assert levels[-1] == OK


@pytest.fixture(scope="module")
def heavy_frames():
    return _frames_of("set2_heavy_contact", 1.2)


def test_a_probe_fault_during_heavy_contact_does_not_hide_the_contact(heavy_frames):
    """With the film from the probes and two probes gone, the film margin cannot be measured:
    the contact force still alarms, and the message says what is missing."""
    p, fr = heavy_frames
    faults = [
        {"type": "dropout", "channel": "probe_0", "at": 0.5},
        {"type": "stuck", "channel": "probe_1", "at": 0.5},
    ]
    an, levels = _run(p, fr, faults, "probes")
    assert levels[-1] == ERROR and STALE not in levels[60:]
    assert "film margin not measured" in an.overall_message
    assert an.probe_status["probe_0"].startswith("not OK: no reading")
