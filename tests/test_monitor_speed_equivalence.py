"""The monitor core, made cheaper per frame, gives the results of the straightforward computation.

tests/monitor_reference.py is the analyser as it was (scipy's CubicSpline per frame, np.unwrap,
ndimage's median filter, the loops over probes and periods, every spectrum formed in full): both
are fed the same streams -- the simulator's (no contact, heavy contact), with the probes as the
film's source, with meters, and with the hostile cases of docs/reliability.md (non-finite values,
lost blocks, stuck channels, a double keyphasor trigger, a probe out of range or off the others,
standstill and reverse rotation, a clock that goes back) -- and every frame's indicators, levels,
messages, status values, spectra and Poincare points must be the same (to 1e-12, and in fact they
are equal to the last bit), as must the events and the level changes. The offline report's summary
is compared the same way on a bag (test_the_report_summary_of_a_bag_is_the_reference_one).
"""

from __future__ import annotations

import math

import monitor_reference as ref
import numpy as np
import pytest

from seal_monitor_pkg.core import analyser as fast
from seal_monitor_pkg.core.checks import FramesAhead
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


def _recording(cls):
    class Recording(cls):
        def __init__(self, *a, **k):
            self.record: list[dict] = []
            super().__init__(*a, **k)

        def _frame(self, fr):
            events = super()._frame(fr)
            sp = self.spectrum
            self.record.append(
                {
                    "t": self.t,
                    "values": dict(self.values),
                    "levels": {
                        n: (c.level, c.live_level, c.onset_t) for n, c in self.channels.items()
                    },
                    "overall": (self.overall_level, self.overall_message, self.quality),
                    "status": self.status().values,
                    "probe_status": dict(self.probe_status),
                    "events": [
                        (e.t, e.indicator, e.level, e.onset_t, e.value, e.reason) for e in events
                    ],
                    "spectrum": None
                    if sp is None
                    else (sp.t, sp.orders, sp.gamma_xi, sp.gamma_eta, sp.full_orders, sp.full),
                    "poincare": self.poincare_points(),
                    "orbit": self.orbit_size(),
                    "speed": self.shaft_speed,
                    "counts": (self.revolutions, self.data_gaps, self.samples_missing),
                }
            )
            return events

    return Recording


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


def run_both(settings, feeds, use_contact=True):
    """Feed both analysers the same (kind, channels, rows[, wall]) sequence; compare as they go.

    A third analyser is fed the same, with the frames' checks formed ahead as the offline reader
    process forms them (checks.FramesAhead, on the blocks in the analyser's column order): its
    frames must be the same too.
    """
    new = _recording(fast.SealAnalyser)(settings, use_contact_channel=use_contact)
    old = _recording(ref.SealAnalyser)(settings, use_contact_channel=use_contact)
    ahead = _recording(fast.SealAnalyser)(settings, use_contact_channel=use_contact)
    former = FramesAhead(settings, use_contact)
    for i, item in enumerate(feeds):
        kind, channels, rows, *wall = item
        ev_new = new.feed(kind, channels, rows.copy(), *wall)
        ev_old = old.feed(kind, channels, rows.copy(), *wall)
        usable = fast.block_problem(kind, tuple(channels), rows) is None
        if kind in ("tilt", "film", "contact") and usable:
            rows = np.array(rows, dtype=float, copy=True, order="F")  # as the reader sends them
        if usable:
            for key, formed in former.add(kind, tuple(channels), rows):
                ahead.offer_ahead(key, formed)
        ev_ahead = ahead.feed(kind, channels, rows, *wall)
        _same(
            [(e.t, e.indicator, e.level, e.reason) for e in ev_ahead],
            [(e.t, e.indicator, e.level, e.reason) for e in ev_new],
            f"feed {i} events, checks formed ahead",
        )
        _same(
            [(e.t, e.indicator, e.level, e.reason) for e in ev_new],
            [(e.t, e.indicator, e.level, e.reason) for e in ev_old],
            f"feed {i} events",
        )
        if i % 50 == 0:
            _same(_statuses(new), _statuses(old), f"feed {i} changes")
    new.flush()
    old.flush()
    assert len(new.record) == len(old.record) > 0
    for i, (a, b) in enumerate(zip(new.record, old.record, strict=True)):
        _same(a, b, f"frame {i}")
    assert len(ahead.record) == len(new.record)
    for i, (a, b) in enumerate(zip(ahead.record, new.record, strict=True)):
        _same(a, b, f"frame {i}, checks formed ahead")
    # most frames took the checks formed ahead (the others: another state or other blocks)
    assert ahead.frames_ahead >= 0.4 * ahead.frames, (ahead.frames_ahead, ahead.frames)
    assert ahead.probes_ahead >= 0.4 * ahead.frames, (ahead.probes_ahead, ahead.frames)
    _same(ahead.overall_events, new.overall_events, "overall events, checks formed ahead")
    _same(new.overall_events, old.overall_events, "overall events")
    _same([vars(e) for e in new.events], [vars(e) for e in old.events], "events")
    _same(_statuses(new), _statuses(old), "changes")
    return new


def _statuses(an):
    return [(st.level, st.message, st.t, st.values) for st in an.take_changes()]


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
    an = run_both(_settings(p), feeds)
    assert math.isfinite(an.values["torque_rise"]) and math.isfinite(an.values["temperature_rate"])


def _hostile(frames):
    """The frames with a fault every 5 frames, of the kinds the monitor must survive."""
    out = [{k: (c, r.copy()) for k, (c, r) in fr.items()} for fr in frames]
    for i, fr in enumerate(out):
        if not 10 <= i < 130:
            continue
        tilt, film = fr["tilt"][1], fr["film"][1]
        case, j = (i // 5) % 16, i % 5
        if case == 0 and j == 0:
            tilt[50, 2] = math.nan  # a non-finite tilt
        elif case == 1 and j == 1:
            del fr["tilt"]  # a lost tilt block: the frame is dropped, tracking restarts
        elif case == 2:
            film[:, 1] = 4.0e-6  # h_min stuck for 5 frames
        elif case == 3 and j == 3:
            tilt[100:, 1] = np.mod(tilt[100:, 1] + 1.0, 2 * math.pi)  # a double trigger
        elif case == 4:
            film[:, 3] = 0.0  # probe_1 out of its range
        elif case == 5:
            film[:, 4] += 2e-7  # probe_2 off what the others and u_z imply
        elif case == 6:
            tilt[:, 1] = tilt[0, 1]  # standstill (the keyphasor is lost), then the linear pieces
        elif case == 7 and j < 3:
            tilt[:, 1] = np.mod(-tilt[:, 1], 2 * math.pi)  # reverse rotation
        elif case == 8 and j == 2:
            del fr["contact"]  # a lost contact block
        elif case == 9 and j == 4:
            film[:, 2:] = math.nan  # no probe readings
        elif case == 10:
            film[:, 3] = 5.0e-6  # a stuck probe
        elif case == 11 and j == 1:
            tilt[20, 3] = 0.2  # gamma_eta outside the transducer's range
        elif case == 12 and j == 2:
            film[:, 2] = film[0, 2]  # a stuck probe for one frame, another not OK
            film[:, 4] = math.nan
        elif case == 13 and j == 0:
            del fr["film"]  # a lost film block
        elif case == 14 and j == 1:
            fr["contact"][1][7, 1] = math.inf  # a non-finite contact force
        elif case == 15 and j == 2:
            film[3, 1] = math.nan  # a non-finite h_min (its source or not)
    return out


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
            run_both(s, feeds)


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


def test_the_report_summary_of_a_bag_is_the_reference_one(tmp_path, monkeypatch, heavy_contact):
    from seal_monitor_pkg.core import offline
    from seal_monitor_pkg.core.bag import BagRun, BlockBagWriter

    p, frames = heavy_contact
    bag = tmp_path / "bag"
    with BlockBagWriter(bag) as w:
        w.write_seal_report(0.0, p.surface_sigma, p.clearance)
        for fr in frames:
            w.write_blocks(fr["tilt"][1], fr["film"][1], fr["contact"][1])

    def summary(analyser_cls):
        monkeypatch.setattr(offline, "SealAnalyser", analyser_cls)
        seal = offline.scan_seal_reports(bag)
        settings = offline.settings_for(seal)
        run = BagRun()
        result = offline.analyze_stream(bag, settings, run)
        run.diagnostics = run.diagnostics or seal.diagnostics
        out = offline.run_summary(run, settings, result)
        sp = result["analyser"].spectrum
        return out, (sp.gamma_xi, sp.gamma_eta, sp.full), result["waterfall"]

    class Reference(ref.SealAnalyser):
        def feed(self, topic, channels, rows, wall_time_s=None):
            # the verdict the offline digest reads of the analyser (its own test otherwise)
            self.last_block_problem = ref.block_problem(topic, tuple(channels), rows)
            return super().feed(topic, channels, rows, wall_time_s)

    new, old = summary(fast.SealAnalyser), summary(Reference)
    assert new[0]["alarm_events"] and new[0]["indicator_events"]
    _same(new, old, "summary")
