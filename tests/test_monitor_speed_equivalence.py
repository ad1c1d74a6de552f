"""The monitor's numeric stages, made cheaper per frame, give the straightforward numbers.

tests/monitor_reference.py computes the order tracking (np.unwrap, scipy's CubicSpline per
frame), the spectra (Welch with its window and segments formed per call), the indicators (loops),
the film margin (ndimage's median filter) and the probes' film and health (probe by probe) the
way the monitor did before it was made cheaper. Here the monitor's stages run over the
simulator's streams -- no contact, heavy contact, the probes as the film's source, meters with
their coning, the hostile cases of docs/reliability.md (non-finite values, lost blocks, stuck
channels, a double keyphasor trigger, a probe out of range or off the others, standstill and
reverse rotation, a clock that goes back), live timing and other buffer sizes -- and the
reference runs on the same frames, from the same states (the monitor's frames, restarts, probe
state and coning): every frame's order-domain buffer, Poincare points, revolutions and speed,
spectra, indicators, film margin, probe health and run-out must agree to 1e-12 (they are equal
to the last bit). The frames, levels, messages and events of the analyser as a whole are held to
the recorded ones in tests/test_monitor_frames.py.
"""

from __future__ import annotations

import math
import pickle

import monitor_cases
import monitor_reference as ref
import numpy as np
import pytest

from seal_monitor_pkg.core.analyser import SealAnalyser
from seal_monitor_pkg.core.pipeline import CheckedFrame, CheckedFrames
from seal_monitor_pkg.core.settings import MonitorSettings
from seal_sim_pkg import Simulation
from seal_sim_pkg.core.rig import block_rows, frame_series
from seal_sim_pkg.interface.contract import film_channels

from conftest import preset

pytestmark = pytest.mark.unit

FILM = film_channels(3)
METERS = ("t", "shaft_speed", "friction_torque", "face_temperature", "coning")


def _frames(name: str, seconds: float, **over) -> tuple[object, list[dict]]:
    p = preset(name, **over)
    sim = Simulation(p)
    out = []
    for k in range(1, round(seconds / 0.01) + 1):
        b = frame_series(sim.advance(k * 0.01), sim.sample_rate)
        out.append({kind: (ch, rows) for kind, ch, rows in b.feeds(("tilt", "film", "contact"))})
    return p, out


@pytest.fixture(scope="module")
def no_contact():
    return _frames("set1_no_contact", 1.6, tau_end=1500.0)


@pytest.fixture(scope="module")
def heavy_contact():
    return _frames("set2_heavy_contact", 1.2, fidelity="live")


def _same(a, b, where: str) -> None:
    """Equal to 1e-12 (floats, arrays; NaN equals NaN), else exactly."""
    if isinstance(a, float | np.floating) or isinstance(b, float | np.floating):
        assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-12, abs=0.0), where
    elif isinstance(a, np.ndarray):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=0.0, err_msg=where)
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    else:
        assert a == b, where


class Reference:
    """The reference's numeric stages, run on the monitor's frames from the monitor's states."""

    def __init__(self, an: SealAnalyser) -> None:
        self.an = an
        self.s = an.settings
        self.tracking = ref.OrderTracking(self.s)
        self.frames = self.spectra = 0

    def before(self) -> tuple:
        """What the next frame's checks start from in the monitor."""
        c = self.an.checks
        beta = self.s.coning if c.meters.coning is None else c.meters.coning
        return c.probes.state, beta, c.data_gaps

    def check(self, checked, before, where: str) -> None:
        an, tr, s = self.an, self.tracking, self.s
        if not isinstance(checked, CheckedFrame):  # a frame dropped, a clock fault
            tr.restart()
            return
        fr = checked.frame
        problem = checked.problem
        tracked = problem is None or problem.startswith("keyphasor lost")
        probes_state, beta, gaps = before
        if an.checks.data_gaps > gaps:  # a gap before the frame: the tracking restarted
            tr.restart()
        if tracked:
            tr.track(fr.t, fr.shaft_angle, fr.gamma_xi, fr.gamma_eta)
            assert tr.keyphasor_lost(checked.t_end) == (problem is not None), where
            _same((an.revolutions, an.shaft_speed), (tr.revolutions, tr.shaft_speed), where)
        if problem is not None:
            tr.restart()
            return
        self.frames += 1
        # the probes' film and health from the state the monitor's check started from
        got = an.checks.probes.state
        h, film_problem, status, runout, const = ref.probe_film(
            s,
            beta,
            probes_state.runout,
            probes_state.stuck_since,
            fr.t,
            fr.tilt.channels,
            fr.tilt.rows,
            fr.film.channels,
            fr.film.rows,
        )
        _same(
            (status, runout, const),
            (an.probe_status, got.runout, dict(got.stuck_since)),
            f"{where} probes",
        )
        if s.film_source == "h_min":
            h, film_problem = fr.h_min, None
        _same(film_problem, checked.film_problem, f"{where} film problem")
        if h is not None and film_problem is None:
            _same(
                ref.film_margin(s, h),
                (an.values["film_margin"], an.values["h_min_over_C0"]),
                f"{where} film margin",
            )
        # the order domain, its spectra and indicators
        _same(tr.od.T, an.tracker._od, f"{where} order domain")
        _same(tr.poincare_points(), an.poincare_points(), f"{where} Poincare points")
        for name, value in tr.indicators().items():
            _same(value, an.values[name], f"{where} {name}")
        sp, mine = tr.spectrum, an.spectrum
        if sp is not None and mine is not None and mine.t == checked.t_end:
            self.spectra += 1
            _same(
                (sp.orders, sp.gamma_xi, sp.gamma_eta, sp.full_orders, sp.full),
                (mine.orders, mine.gamma_xi, mine.gamma_eta, mine.full_orders, mine.full),
                f"{where} spectrum",
            )


def run_both(settings, feeds, use_contact=True):
    """Feed the analyser (kind, channels, rows[, wall]) calls; the reference follows each frame."""
    an = SealAnalyser(settings, use_contact_channel=use_contact)
    reference = Reference(an)
    for i, (kind, channels, rows, *wall) in enumerate(feeds):
        stages = an.checks.feed(kind, channels, rows, *wall)
        while True:
            before = reference.before()
            checked = next(stages, None)
            if checked is None:
                break
            an.analyse(checked)
            reference.check(checked, before, f"feed {i}")
    for checked in an.checks.flush():
        before = reference.before()
        an.analyse(checked)
        reference.check(checked, before, "flush")
    assert reference.frames > 0.3 * an.frames and reference.spectra > 0.3 * reference.frames
    return an


def _feeds(frames, order=("tilt", "film", "contact")):
    return [(k, *fr[k]) for fr in frames for k in order if k in fr]


def _settings(p, **kw):
    return MonitorSettings(surface_sigma=p.surface_sigma, clearance=p.clearance, **kw)


def test_no_contact_and_heavy_contact_as_the_simulator_streams_them(no_contact, heavy_contact):
    for p, frames in (no_contact, heavy_contact):
        an = run_both(_settings(p), _feeds(frames))
        assert an.spectrum is not None and an.revolutions > 100


def test_the_film_from_the_probes(no_contact, heavy_contact):
    for p, frames in (no_contact, heavy_contact):
        run_both(_settings(p, film_source="probes"), _feeds(frames, ("contact", "film", "tilt")))


def test_the_meter_stream_with_its_coning(no_contact):
    p, frames = no_contact
    feeds = []
    rng = np.random.default_rng(3)
    for fr in frames:
        feeds += _feeds([fr])
        t = fr["tilt"][1][:, 0][::10]
        n = t.size
        torque = 0.2 + 0.01 * rng.normal(size=n) + (0.3 if t[0] > 1.0 else 0.0)
        rows = block_rows(
            METERS,
            t=t,
            shaft_speed=1000.0,
            friction_torque=torque,
            face_temperature=300.0 + 5.0 * t,
            coning=p.coning * 1.01,
        )
        feeds.append(("meters", METERS, rows))
    for source in ("h_min", "probes"):
        an = run_both(_settings(p, film_source=source), feeds)
        assert math.isfinite(an.values["torque_rise"])
        assert math.isfinite(an.values["temperature_rate"])


def _hostile(frames):
    """The frames with a fault every 5 frames (monitor_cases.inject_faults), on copies."""
    out = [{k: (c, r.copy()) for k, (c, r) in fr.items()} for fr in frames]
    rows = monitor_cases.inject_faults([{k: r for k, (_, r) in fr.items()} for fr in out])
    return [{k: (fr[k][0], got[k]) for k in got} for fr, got in zip(out, rows, strict=True)]


def test_hostile_streams(no_contact, heavy_contact):
    for p, frames in (no_contact, heavy_contact):
        hostile = _hostile(frames)
        feeds = _feeds(hostile)
        # near the end the clock goes back (a restarted source), then on again
        k = 3 * len(feeds) // 4 // 3 * 3
        feeds = feeds[:k] + _feeds(hostile[10:14]) + feeds[k:]
        for source in ("h_min", "probes"):
            s = _settings(
                p,
                film_source=source,
                stuck_time_s=0.03,
                keyphasor_timeout_s=0.03,
                clock_fault_hold_s=0.05,
            )
            an = run_both(s, feeds)
            assert an.frames_incomplete > 0 and an.clock_faults == 1


def test_live_timing_a_silent_contact_stream_and_bursts(no_contact):
    p, frames = no_contact
    feeds = []
    wall = 0.0
    for i, fr in enumerate(frames):
        wall += 0.01
        order = ("tilt", "film") if 40 <= i < 120 else ("contact", "tilt", "film")
        feeds += [(k, *fr[k], wall) for k in order]
    run_both(_settings(p), feeds)


def test_other_settings_sizes(no_contact):
    p, frames = no_contact
    s = _settings(
        p,
        samples_per_revolution=48,
        spectrum_revolutions=3,
        spectrum_averages=6,
        poincare_points=20,
    )
    run_both(s, _feeds(frames))


def _records(an: SealAnalyser) -> list:
    """After every frame: what the analyser says (the frame-by-frame record of monitor_cases)."""
    out: list = []
    an.on_frame = lambda a: out.append(
        (
            a.t,
            dict(a.values),
            {n: (c.level, c.onset_t) for n, c in a.channels.items()},
            (a.overall_level, a.overall_message, a.quality),
            a.status().values,
            a.poincare_points(),
            a.orbit_size(),
        )
    )
    return out


def test_the_checked_frames_of_another_process_give_the_same_frames(heavy_contact):
    """The reader process's way (the check stages with their counts, pickled across, then
    SealAnalyser.analyse) gives the frames of one process's feed, on a hostile stream."""
    p, frames = heavy_contact
    s = _settings(p, stuck_time_s=0.03, keyphasor_timeout_s=0.03, clock_fault_hold_s=0.05)
    feeds = _feeds(_hostile(frames))
    feeds = feeds[:200] + _feeds(frames[5:8]) + feeds[200:]  # and a clock going back
    here = SealAnalyser(s)
    got_here = _records(here)
    for kind, channels, rows in feeds:
        here.feed(kind, channels, rows)
    here.flush()
    checks = CheckedFrames(s, snapshots=True)
    batch = [c for kind, channels, rows in feeds for c in checks.feed(kind, channels, rows)]
    batch += checks.flush()
    there = SealAnalyser(s)
    got_there = _records(there)
    for checked in pickle.loads(pickle.dumps(batch)):
        there.analyse(checked)
    there.take_counts(checks.counts())
    assert there.checks.frames == 0 and there.frames == here.frames > 100
    _same(got_there, got_here, "frames")
    _same(there.status().values, here.status().values, "status")
    assert there.overall_events == here.overall_events and there.events == here.events
