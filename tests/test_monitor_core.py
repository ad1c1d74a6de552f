"""The monitor core on synthetic signals with known answers (no ROS)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seal_monitor_pkg.core.alarms import ALERT, DANGER, OK, STALE, AlarmChannel, Setpoints
from seal_monitor_pkg.core.analyser import SealAnalyser, order_spectra, poincare_scatter
from seal_monitor_pkg.core.settings import (
    INDICATORS,
    MonitorSettings,
    SettingsError,
    load_monitor_file,
)
from seal_sim_pkg.core.rig import block_rows
from seal_sim_pkg.interface.contract import SHARED_SEAL_PARAMETERS

pytestmark = pytest.mark.unit

FS = 20480.0
TILT = ("t", "shaft_angle", "gamma_xi", "gamma_eta", "u_z")
FILM = ("t", "h_min", "probe_0")
CONTACT = ("t", "f_z", "m_xi", "m_eta")
SIGMA, C0 = 7e-7, 5e-6


def feed_signal(
    an: SealAnalyser, t: np.ndarray, angle: np.ndarray, gxi, geta, h_min=None, f_z=None, block=205
):
    """Feed synthetic channels in blocks, the way the simulator streams them."""
    h_min = 10 * SIGMA * (1 + 0.01 * np.sin(angle)) if h_min is None else h_min  # live, never stuck
    f_z = np.zeros_like(t) if f_z is None else f_z
    events = []
    for i in range(0, t.size, block):
        sl = slice(i, i + block)
        events += an.feed(
            "contact", CONTACT, block_rows(CONTACT, t=t[sl], f_z=f_z[sl], m_xi=0.0, m_eta=0.0)
        )
        events += an.feed(
            "tilt",
            TILT,
            block_rows(
                TILT,
                t=t[sl],
                shaft_angle=np.mod(angle[sl], 2 * math.pi),
                gamma_xi=gxi[sl],
                gamma_eta=geta[sl],
                u_z=0.0,
            ),
        )
        events += an.feed(
            "film", FILM, block_rows(FILM, t=t[sl], h_min=h_min[sl], probe_0=h_min[sl])
        )
    return events


def settings(**kw):
    return MonitorSettings(surface_sigma=SIGMA, clearance=C0, **kw)


def line_at(sp, order):
    i = int(np.argmin(np.abs(sp.orders - order)))
    return sp.orders[i], max(sp.gamma_xi[i], 0.0)


def test_pure_synchronous_tilt_gives_one_order_1_line_of_the_right_amplitude():
    n = 1000.0
    t = np.arange(int(2.0 * FS)) / FS
    ang = n * t + 0.3
    an = SealAnalyser(settings(), use_contact_channel=True)
    feed_signal(an, t, ang, 2e-3 * np.cos(ang) + 5e-3, 2e-3 * np.sin(ang))
    sp = an.spectrum
    order, amp = line_at(sp, 1.0)
    assert order == pytest.approx(1.0) and amp == pytest.approx(2e-3, rel=1e-3)
    others = sp.gamma_xi[np.abs(sp.orders - 1.0) > 0.3]
    assert others.max() < 1e-4 * 2e-3  # nothing else: -80 dB (linear resampling leaks ~6e-5)
    # full spectrum: a forward circular whirl sits at +1 only
    i_fwd = int(np.argmin(np.abs(sp.full_orders - 1.0)))
    i_rev = int(np.argmin(np.abs(sp.full_orders + 1.0)))
    assert sp.full[i_fwd] == pytest.approx(2e-3, rel=1e-3) and sp.full[i_rev] < 1e-4 * 2e-3
    assert an.values["nonsync_fraction"] < 1e-6 and an.values["harmonic_count"] == 0
    assert an.values["poincare_scatter"] < 1e-4  # interpolation error only
    assert an.overall_level == OK and an.events == []


def test_half_order_whirl_is_found_at_order_0_5_and_is_reverse_when_it_turns_backwards():
    n = 1500.0
    t = np.arange(int(2.0 * FS)) / FS
    ang = n * t
    an = SealAnalyser(settings())
    a = 1e-3
    feed_signal(
        an, t, ang, a * np.cos(0.5 * ang), -a * np.sin(0.5 * ang)
    )  # backward half-order whirl
    sp = an.spectrum
    amp = np.hypot(sp.gamma_xi, sp.gamma_eta) / math.sqrt(2)
    peak = sp.orders[int(np.argmax(amp))]
    assert peak == pytest.approx(0.5)
    i_rev = int(np.argmin(np.abs(sp.full_orders + 0.5)))
    assert sp.full[i_rev] == pytest.approx(a, rel=1e-3)
    assert sp.full[int(np.argmin(np.abs(sp.full_orders - 0.5)))] < 1e-4 * a
    assert an.values["nonsync_fraction"] > 0.99  # all energy away from integer orders
    # period-2 motion returns every second revolution: no Poincare scatter
    assert an.values["poincare_scatter"] < 1e-4


def test_order_tracking_holds_the_line_through_a_speed_ramp():
    t = np.arange(int(3.0 * FS)) / FS
    n0, ramp = 600.0, 400.0  # 600 -> 1800 rad/s
    ang = n0 * t + 0.5 * ramp * t**2
    an = SealAnalyser(settings())
    feed_signal(an, t, ang, 1e-3 * np.cos(3 * ang), 1e-3 * np.sin(3 * ang))
    order, amp = line_at(an.spectrum, 3.0)
    assert order == pytest.approx(3.0) and amp == pytest.approx(1e-3, rel=2e-3)
    assert an.shaft_speed == pytest.approx(n0 + ramp * t[-1], rel=1e-3)
    # the right number of once-per-revolution points
    assert an.revolutions == math.floor(ang[-1] / (2 * math.pi)) + 1  # angle 0 included


def test_quasi_periodic_signal_scatters_the_poincare_points():
    t = np.arange(int(2.0 * FS)) / FS
    ang = 1000.0 * t
    w = math.sqrt(2) - 1  # irrational order 0.414...
    an = SealAnalyser(settings())
    feed_signal(
        an,
        t,
        ang,
        1e-3 * np.cos(ang) + 5e-4 * np.cos(w * ang),
        1e-3 * np.sin(ang) + 5e-4 * np.sin(w * ang),
    )
    # points on a circle of radius 5e-4 stepping by 2 pi w; the orbit spans 2 (1e-3 + 5e-4) rad
    expected = min(2 * 5e-4 * abs(math.sin(math.pi * w * k)) for k in range(1, 9)) / 3e-3
    assert an.values["poincare_scatter"] == pytest.approx(expected, rel=0.03)
    assert an.channels["poincare_scatter"].level >= ALERT
    # a closed form: points on a circle of radius r stepping by angle 2 pi w:
    # |p_k+1 - p_k| = 2 r sin(pi w)
    r = 1.0
    pts = (
        np.column_stack(
            [np.cos(2 * math.pi * w * np.arange(40)), np.sin(2 * math.pi * w * np.arange(40))]
        )
        * r
    )
    best = min(2 * r * abs(math.sin(math.pi * w * k)) for k in range(1, 9))
    assert poincare_scatter(pts, orbit_size=1.0) == pytest.approx(best, rel=1e-9)


def test_order_spectra_amplitude_scaling_closed_form():
    s = 64
    x = np.arange(s * 32)
    sig = 0.7 * np.cos(2 * math.pi * 2 * x / s) + 0.2 * np.sin(2 * math.pi * 5 * x / s)
    sp = order_spectra(sig, np.zeros_like(sig), s, 8)
    assert line_at(sp, 2)[1] == pytest.approx(0.7, rel=1e-9)
    assert line_at(sp, 5)[1] == pytest.approx(0.2, rel=1e-9)


# ---------------------------------------------------------------------- the alarm state machine
def run_channel(sp: Setpoints, samples):
    ch = AlarmChannel("x", sp)
    out = []
    for t, v in samples:
        ev = ch.update(t, v)
        if ev is not None:
            out.append((t, ev.level, ev.onset_t))
    return ch, out


def test_on_delay_is_honoured_exactly():
    sp = Setpoints(alert=1.0, danger=2.0, on_delay_s=0.05)
    samples = [(k * 0.01, 1.5 if k >= 10 else 0.0) for k in range(30)]  # alert from t = 0.10
    _, ev = run_channel(sp, samples)
    assert ev == [(pytest.approx(0.15), ALERT, pytest.approx(0.10))]
    # a violation shorter than the on-delay raises nothing
    _, ev = run_channel(sp, [(k * 0.01, 1.5 if 10 <= k < 14 else 0.0) for k in range(30)])
    assert ev == []


def test_off_delay_and_deadband_are_honoured_exactly():
    sp = Setpoints(alert=1.0, danger=2.0, deadband=0.2, off_delay_s=0.05)
    vals = [2.5] * 5 + [1.9] * 5 + [0.9] * 10 + [0.7] * 10
    _, ev = run_channel(sp, [(k * 0.01, v) for k, v in enumerate(vals)])
    # danger at once; 1.9 is inside danger - deadband? no: 1.9 > 1.8, so danger holds;
    # 0.9 is clear of danger (<1.8) but not of alert (>0.8): danger -> alert 0.05 s after 0.10;
    # 0.7 clears alert from t = 0.20: OK at 0.25
    assert [(round(t, 6), lvl) for t, lvl, _ in ev] == [(0.0, DANGER), (0.15, ALERT), (0.25, OK)]


def test_low_side_setpoints_and_latching_with_reset():
    sp = Setpoints(alert=4.0, danger=3.0, high_is_bad=False, deadband=0.25, latching=True)
    ch, ev = run_channel(sp, [(0.0, 5.0), (0.01, 3.9), (0.02, 2.9), (0.03, 5.0), (0.04, 5.0)])
    assert [lvl for _, lvl, _ in ev] == [ALERT, DANGER]
    assert ch.level == DANGER and ch.live_level == OK  # latched after the condition went
    assert ch.reset(0.05).level == OK
    # an active condition is not reset away
    ch.update(0.06, 2.0)
    assert ch.reset(0.07) is None and ch.level == DANGER


def test_setpoints_must_be_ordered():
    with pytest.raises(ValueError, match="danger setpoint"):
        Setpoints(alert=2.0, danger=1.0)
    with pytest.raises(ValueError, match="danger setpoint"):
        Setpoints(alert=3.0, danger=4.0, high_is_bad=False)


# ---------------------------------------------------------------------- data quality
def _steady(an, seconds=1.0, t0=0.0, **over):
    t = t0 + np.arange(int(seconds * FS)) / FS
    ang = 1000.0 * t
    kw = {"gxi": 1e-3 * np.cos(ang), "geta": 1e-3 * np.sin(ang)}
    kw.update(over)
    return feed_signal(an, t, ang, kw["gxi"], kw["geta"], h_min=kw.get("h_min"), f_z=kw.get("f_z"))


def test_bad_data_is_stale_and_never_a_contact_alarm():
    # non-finite film thickness
    an = SealAnalyser(settings())
    t = np.arange(int(0.5 * FS)) / FS
    h = np.full_like(t, 0.1 * SIGMA)  # would be a danger film margin ...
    h[::7] = np.nan  # ... but the channel is broken
    _steady(an, 0.5, h_min=h)
    assert an.overall_level == STALE and "non-finite" in an.overall_message
    assert all(ch.level == OK for ch in an.channels.values()) and an.events == []
    # stuck channel
    an = SealAnalyser(settings())
    _steady(an, 1.0, gxi=np.full(int(FS), 1e-3))
    assert an.overall_level == STALE and "stuck channel gamma_xi" in an.overall_message
    # keyphasor lost: the shaft angle stops advancing
    an = SealAnalyser(settings())
    t = np.arange(int(1.0 * FS)) / FS
    ang = np.minimum(1000.0 * t, 50.0)
    feed_signal(
        an,
        t,
        ang,
        1e-3 * np.cos(1000 * t),
        1e-3 * np.sin(1000 * t),
        h_min=10 * SIGMA * (1 + 0.01 * np.sin(1000 * t)),
    )
    assert an.overall_level == STALE and "keyphasor lost" in an.overall_message
    assert all(ch.level == OK for ch in an.channels.values())
    # no data (node clock)
    an = SealAnalyser(settings())
    _steady(an, 0.3)
    assert an.overall_level == OK
    assert an.check_stale(10.0, 9.5) is None
    st = an.check_stale(10.0, 8.0)
    assert st.level == STALE and "no data for 2.00 s" in st.message
    # data back: the status recovers
    _steady(an, 0.3, t0=0.3 + 1 / FS)
    assert an.overall_level == OK


def test_a_lost_tilt_or_film_block_is_dropped_and_the_analysis_goes_on():
    """A subscriber that falls a whole queue behind loses single blocks; the frame missing its tilt
    (or film) block must not hold up every frame after it (it did: the monitor froze)."""
    an = SealAnalyser(settings())
    t = np.arange(int(2.0 * FS)) / FS
    ang = 1000.0 * t
    gxi, geta = 1e-3 * np.cos(ang), 1e-3 * np.sin(ang)
    h = np.where(t < 1.0, 10 * SIGMA, 3.5 * SIGMA) * (1 + 0.01 * np.sin(ang))
    block, lost = 205, {20, 33}  # tilt of block 20 and film of block 33 never arrive
    for b, i in enumerate(range(0, t.size, block)):
        sl = slice(i, i + block)
        an.feed("contact", CONTACT, block_rows(CONTACT, t=t[sl], f_z=0.0, m_xi=0.0, m_eta=0.0))
        if b != 20:
            an.feed(
                "tilt",
                TILT,
                block_rows(
                    TILT,
                    t=t[sl],
                    shaft_angle=np.mod(ang[sl], 2 * math.pi),
                    gamma_xi=gxi[sl],
                    gamma_eta=geta[sl],
                    u_z=0.0,
                ),
            )
        if b != 33:
            an.feed("film", FILM, block_rows(FILM, t=t[sl], h_min=h[sl], probe_0=h[sl]))
    n_blocks = -(-t.size // block)
    assert an.frames_incomplete == len(lost)
    assert (
        an.frames >= n_blocks - len(lost) - SealAnalyser.MAX_PENDING_FRAMES
    )  # the rest was analysed
    assert an.t > 1.4 and an.overall_level == ALERT  # it saw the film thin at t = 1 s
    assert an.status().values["frames_incomplete"] == "2"
    # each dropped frame leaves a break in the sample clock of the analysed data
    assert an.data_gaps == 2 and an.samples_missing == 2 * block


def _blocks(seconds, thin_from_s, block=205, force_from_s=math.inf):
    """Blocks (tilt, film, contact) of a whirling seal whose film thins at ``thin_from_s``
    and whose faces press with 60 N from ``force_from_s``."""
    t = np.arange(int(seconds * FS)) / FS
    ang = 1000.0 * t
    h = np.where(t < thin_from_s, 10 * SIGMA, 3.5 * SIGMA) * (1 + 0.01 * np.sin(ang))
    f_z = np.where(t < force_from_s, 0.0, 60.0)
    out = []
    for i in range(0, t.size, block):
        sl = slice(i, i + block)
        out.append(
            (
                block_rows(
                    TILT,
                    t=t[sl],
                    shaft_angle=np.mod(ang[sl], 2 * math.pi),
                    gamma_xi=1e-3 * np.cos(ang[sl]),
                    gamma_eta=1e-3 * np.sin(ang[sl]),
                    u_z=0.0,
                ),
                block_rows(FILM, t=t[sl], h_min=h[sl], probe_0=h[sl]),
                block_rows(CONTACT, t=t[sl], f_z=f_z[sl], m_xi=0.0, m_eta=0.0),
            )
        )
    return out


def test_a_stream_that_runs_hundreds_of_blocks_ahead_loses_no_frame():
    """On a loaded machine one topic's burst can arrive whole before another's (the executor
    takes one subscription's queue first): 300 tilt blocks, then the film and contact blocks.
    No frame may be dropped for that (it was after 50: the order tracking restarted and the
    alarms came late), and the level change carries the data time of its frame."""
    an = SealAnalyser(settings())
    blocks = _blocks(3.0, thin_from_s=1.0)
    for tilt, _, _ in blocks:
        an.feed("tilt", TILT, tilt)
    assert an.frames == 0
    an.take_changes()
    for _, film, contact in blocks:
        an.feed("contact", CONTACT, contact)
        an.feed("film", FILM, film)
    assert an.frames_incomplete == 0 and an.frames == len(blocks)
    assert an.overall_level == ALERT
    (change,) = [c for c in an.take_changes() if c.level == ALERT]
    assert 1.0 <= float(change.values["data_time_s"]) < 1.1  # not the end of the batch (3 s)
    assert an.take_changes() == []


def test_a_contact_stream_that_comes_last_in_a_burst_is_still_seen():
    """Tilt, then film, then contact, each as a burst of 300 blocks: every frame waits for its
    contact block (a frame analysed without it would miss the 60 N from 1 s: it did, after 50
    frames of waiting, and the level stayed OK)."""
    an = SealAnalyser(settings())
    blocks = _blocks(3.0, thin_from_s=math.inf, force_from_s=1.0)
    for k in range(3):
        for b in blocks:
            an.feed(("tilt", "film", "contact")[k], (TILT, FILM, CONTACT)[k], b[k], wall_time_s=0.0)
    assert an.frames == len(blocks) and an.late_blocks == 0
    assert an.overall_level == DANGER
    (trip,) = [c for c in an.take_changes() if c.level == DANGER]
    assert 1.0 <= float(trip.values["data_time_s"]) < 1.1


def test_a_silent_contact_stream_holds_the_frames_only_briefly():
    """No contact block at all (a rig without the channel): after half a second of the caller's
    clock and 50 frames the frames go on without it, and the frames after them at once."""
    an = SealAnalyser(settings())
    for b, (tilt, film, _) in enumerate(_blocks(1.0, thin_from_s=math.inf)):
        an.feed("tilt", TILT, tilt, wall_time_s=0.01 * b)
        an.feed("film", FILM, film, wall_time_s=0.01 * b)
    assert an.frames == len(_blocks(1.0, thin_from_s=math.inf)) and an.frames_incomplete == 0


def test_a_lost_block_is_known_lost_once_a_later_block_of_its_stream_arrives():
    """Each stream arrives in order: frame k without its film block, with film k + 1 in, is lost
    at once (not after 50 frames of waiting); a lost contact block: the frame goes on without."""
    an = SealAnalyser(settings())
    blocks = _blocks(1.0, thin_from_s=5.0)
    for b, (tilt, film, contact) in enumerate(blocks):
        an.feed("tilt", TILT, tilt)
        if b != 10:
            an.feed("contact", CONTACT, contact)
        if b != 20:
            an.feed("film", FILM, film)
        if b in (11, 21):
            assert an.frames == b + 1 - (b == 21), b  # frame 10 analysed, frame 20 dropped
    assert an.frames_incomplete == 1 and an.frames == len(blocks) - 1


def test_film_margin_and_contact_force_raise_their_levels():
    an = SealAnalyser(settings())
    t = np.arange(int(0.5 * FS)) / FS
    h = np.where(t < 0.2, 6 * SIGMA, 3.5 * SIGMA)
    f = np.where(t < 0.3, 0.0, 80.0)
    ev = _steady(an, 0.5, h_min=h, f_z=f)
    got = [(e.indicator, e.level) for e in ev]
    assert ("film_margin", ALERT) in got and ("contact_force", DANGER) in got
    fm = next(e for e in ev if e.indicator == "film_margin")
    assert 0.2 <= fm.onset_t <= 0.2 + 0.011  # the frame that first saw it
    assert an.overall_level == DANGER and "contact_force" in an.overall_message


def test_settings_validation_names_the_parameter():
    with pytest.raises(SettingsError, match="'surface_sigma' = -1"):
        MonitorSettings(surface_sigma=-1.0)
    with pytest.raises(SettingsError, match="film_margin"):
        MonitorSettings().replace(
            **{"film_margin.alert": 2.0}
        )  # alert below danger on a low-is-bad indicator
    with pytest.raises(SettingsError, match="unknown indicator"):
        MonitorSettings().replace(**{"vibration.alert": 2.0})


def test_monitor_yaml_holds_every_setting_and_matches_the_defaults():
    from seal_sim_pkg.core.params import config_dir

    flat = load_monitor_file(config_dir() / "monitor.yaml")
    defaults = MonitorSettings().flat()
    for name, value in defaults.items():
        if name in SHARED_SEAL_PARAMETERS:  # the seal's, from its preset's '/**' section
            assert name not in flat, name
            continue
        assert name in flat, name
        assert flat[name] == value, (name, flat[name], value)
    for ind in INDICATORS:
        assert f"{ind}.alert" in flat


def test_a_frame_dropped_for_a_stream_far_behind_is_counted_once_when_its_block_comes():
    """The film stream more than MAX_PENDING_FRAMES frames ahead of the tilt: the oldest
    frames are dropped; their tilt blocks arriving after are late blocks, not new frames to be
    dropped (and counted) a second time."""
    an = SealAnalyser(settings())
    blocks = _blocks(11.0, thin_from_s=math.inf)
    assert len(blocks) > SealAnalyser.MAX_PENDING_FRAMES + 50
    for _, film, contact in blocks:
        an.feed("contact", CONTACT, contact)
        an.feed("film", FILM, film)
    dropped = len(blocks) - SealAnalyser.MAX_PENDING_FRAMES
    assert an.frames_incomplete == dropped and an.frames == 0
    for tilt, _, _ in blocks:
        an.feed("tilt", TILT, tilt)
    assert an.frames_incomplete == dropped
    assert an.late_blocks == dropped
    assert an.frames == SealAnalyser.MAX_PENDING_FRAMES
