"""The monitor core under hostile input: it never raises on data, never alarms on data that is not a
contact, and goes STALE whenever what it is fed cannot be used (docs/reliability.md)."""

from __future__ import annotations

import numpy as np
import pytest

from seal_monitor_pkg import MonitorSettings, SealAnalyser
from seal_sim_pkg import Simulation
from seal_sim_pkg.core.rig import block_rows, frame_series
from seal_sim_pkg.interface.contract import (
    ERROR,
    OK,
    STALE,
    WARN,
    film_channels,
)

from conftest import preset

pytestmark = pytest.mark.unit

FILM = film_channels(3)
FRAME_S = 0.01  # the node's 10 ms blocks


@pytest.fixture(scope="module")
def clean_frames():
    """3 s of a noncontacting seal (set 1 with sigma = 0.1 um) as the simulator streams it."""
    p = preset("set1_no_contact", tau_end=1500.0)
    sim = Simulation(p)
    frames = []
    t = 0.0
    while t < 3.0 - 1e-9:
        t += FRAME_S
        b = frame_series(sim.advance(t), sim.sample_rate)
        frames.append({kind: (ch, rows) for kind, ch, rows in b.feeds(("tilt", "film", "contact"))})
    return p, frames


def _settings(p):
    return MonitorSettings(surface_sigma=p.surface_sigma, clearance=p.clearance)


def _feed_frame(an, frame, wall, offset=0.0):
    for kind in ("tilt", "film", "contact"):
        ch, rows = frame[kind]
        rows = rows.copy()
        rows[:, 0] += offset
        an.feed(kind, ch, rows, wall_time_s=wall)


def test_clean_data_is_ok(clean_frames):
    p, frames = clean_frames
    an = SealAnalyser(_settings(p))
    for i, fr in enumerate(frames):
        _feed_frame(an, fr, i * FRAME_S)
    assert an.overall_level == OK, an.overall_message
    assert sum(an.unusable.values()) == 0 and an.clock_faults == 0


def test_a_block_with_a_wrong_layout_is_counted_and_never_raises(clean_frames):
    """A film block whose channels are ``t,gap`` and a block without a leading ``t``."""
    p, frames = clean_frames
    an = SealAnalyser(_settings(p))
    for i, fr in enumerate(frames[:60]):
        _feed_frame(an, fr, i * FRAME_S)
    t = frames[60]["film"][1][:, 0]
    film = block_rows(("t", "gap"), t=t, gap=t)
    tilt = block_rows(("gamma_xi", "t"), gamma_xi=t, t=t)
    assert an.feed("film", ("t", "gap"), film, wall_time_s=0.6) == []
    assert an.feed("tilt", ("gamma_xi", "t"), tilt, wall_time_s=0.6) == []
    assert an.unusable == {"film": 1, "tilt": 1}
    assert an.overall_level == OK  # bad blocks are ignored; the data clock runs on
    assert "the first channel is ('gamma_xi',), not 't'" in an.status().values["last_unusable"]


def test_malformed_messages_do_not_refresh_the_data_clock(clean_frames):
    """3 s of nothing but unusable messages after valid data: STALE after the stale timeout."""
    p, frames = clean_frames
    an = SealAnalyser(_settings(p))
    for i, fr in enumerate(frames[:50]):
        _feed_frame(an, fr, i * FRAME_S)
    assert an.overall_level == OK
    wall = 0.5
    junk = np.zeros((5, 5))
    stale_at = None
    while wall < 3.5:
        wall += FRAME_S
        an.feed("tilt", ("row", "a", "b", "c", "d"), junk, wall_time_s=wall)
        an.check_stale(wall)
        if an.overall_level == STALE and stale_at is None:
            stale_at = wall
    assert stale_at is not None and stale_at - 0.49 <= an.settings.stale_timeout_s + 0.05
    assert "no usable data" in an.overall_message and "unusable message" in an.overall_message


def test_nan_sample_times_turn_stale(clean_frames):
    p, frames = clean_frames
    an = SealAnalyser(_settings(p))
    for i, fr in enumerate(frames[:50]):
        _feed_frame(an, fr, i * FRAME_S)
    wall = 0.5
    for fr in frames[50:150]:  # every 7th sample time NaN, for 1 s
        wall += FRAME_S
        for kind in ("tilt", "film", "contact"):
            ch, rows = fr[kind]
            rows = rows.copy()
            rows[::7, 0] = np.nan
            an.feed(kind, ch, rows, wall_time_s=wall)
        an.check_stale(wall)
    assert an.overall_level == STALE
    assert "non-finite sample times" in an.overall_message
    # and back to OK once the data is clean again (indicators need a few revolutions)
    for fr in frames[150:]:
        wall += FRAME_S
        _feed_frame(an, fr, wall)
        an.check_stale(wall)
    assert an.overall_level == OK, an.overall_message


def test_two_sources_on_the_topics_are_a_data_quality_fault(clean_frames):
    """A second source offset by 1000 s: the data clock flips back and forth: STALE, not OK."""
    p, frames = clean_frames
    an = SealAnalyser(_settings(p))
    levels = []
    for i, fr in enumerate(frames):
        _feed_frame(an, fr, i * FRAME_S)
        if i >= 20:
            _feed_frame(an, fr, i * FRAME_S, offset=1000.0)
        levels.append(an.overall_level)
    assert an.clock_faults > 50
    assert set(levels[30:]) == {STALE}
    assert "two sources" in an.overall_message


def test_the_same_source_twice_is_a_fault_too(clean_frames):
    p, frames = clean_frames
    an = SealAnalyser(_settings(p))
    for i, fr in enumerate(frames[:100]):
        _feed_frame(an, fr, i * FRAME_S)
        _feed_frame(an, fr, i * FRAME_S)  # every block twice
    assert an.overall_level == STALE and an.clock_faults > 50


def test_a_restarted_source_is_stale_for_the_hold_then_ok(clean_frames):
    """Data time starts again at 0 (a restarted simulator): STALE, then OK after the hold."""
    p, frames = clean_frames
    an = SealAnalyser(_settings(p))
    for i, fr in enumerate(frames[:100]):
        _feed_frame(an, fr, i * FRAME_S)
    assert an.overall_level == OK
    levels = []
    for i, fr in enumerate(frames):
        _feed_frame(an, fr, 1.0 + i * FRAME_S)
        levels.append((float(fr["tilt"][1][-1, 0]), an.overall_level))
    assert an.clock_faults == 1
    assert levels[0][1] == STALE
    went_back = [m for _, lvl, _, m in an.overall_events if lvl == STALE and "went back" in m]
    assert went_back and "restarted source" in went_back[0]
    stale_until = max(t for t, lvl in levels if lvl == STALE)
    assert an.settings.clock_fault_hold_s - 0.02 <= stale_until <= 1.0
    assert levels[-1][1] == OK


def test_implausible_values_are_a_transducer_fault_not_a_contact(clean_frames):
    p, frames = clean_frames
    an = SealAnalyser(_settings(p))
    for i, fr in enumerate(frames[:80]):
        _feed_frame(an, fr, i * FRAME_S)
    for column, value in (("h_min", -1.0), ("h_min", 1e300), ("f_z", -50.0), ("f_z", 1e12)):
        fr = frames[80]
        kind = "film" if column == "h_min" else "contact"
        ch, rows = fr[kind]
        bad = rows.copy()
        bad[3, ch.index(column)] = value
        an2 = SealAnalyser(_settings(p))
        for i, good in enumerate(frames[:80]):
            _feed_frame(an2, good, i * FRAME_S)
        _feed_frame(an2, {**fr, kind: (ch, bad)}, 0.8)
        assert an2.overall_level == STALE, (column, value, an2.overall_message)
        assert "transducer not OK" in an2.overall_message
        assert not [e for e in an2.events if e.level > OK]


# ---------------------------------------------------------------------- the fuzz test
def _mutate(rng, kind, ch, rows):
    """One hostile variant of a valid block: layout, labels, sizes, values, times."""
    op = rng.integers(14)
    rows = rows.copy()
    if op == 0:
        return kind, ch, rows[:0]  # empty
    if op == 1:
        return kind, ch[1:], rows[:, 1:]  # no leading t
    if op == 2:
        return kind, ch, rows[:, :-1]  # fewer columns than names
    if op == 3:
        return (
            kind,
            tuple(rng.choice(["t", "x", "gap", "", "h_min", "f_z"], len(ch))),
            rows,
        )  # labels
    if op == 4:
        return kind, ch, rows.reshape(-1)  # 1-D
    if op == 5:
        rows[rng.integers(rows.shape[0]), rng.integers(rows.shape[1])] = rng.choice(
            [np.nan, np.inf, -np.inf]
        )
        return kind, ch, rows
    if op == 6:
        rows[:, 1:] *= rng.choice([1e300, -1e300, 1e30])
        return kind, ch, rows
    if op == 7:
        rows[:, 0] = -rows[:, 0] - 1.0  # negative, decreasing times
        return kind, ch, rows
    if op == 8:
        rows[:, 0] = rows[0, 0]  # repeated time
        return kind, ch, rows
    if op == 9:
        rows[:, 0] = rows[::-1, 0]  # reversed
        return kind, ch, rows
    if op == 10:
        return str(rng.choice(["tilt", "film", "contact", "bogus"])), ch, rows  # wrong topic
    if op == 11:
        return kind, ch, rows.astype(np.int64)  # integer data
    if op == 12:
        big = np.full((int(rng.integers(1, 3000)), len(ch)), np.nan)
        return kind, ch, big
    return (
        kind,
        ch,
        np.asarray(rng.normal(size=(int(rng.integers(1, 50)), int(rng.integers(1, 8))))),
    )


def test_fuzz_ten_thousand_hostile_messages(clean_frames):
    """Random layouts, labels, sizes and values (NaN, inf, huge, negative and repeated times)
    between stretches of a real noncontacting stream: no exception escapes, no WARN or ERROR
    ever, STALE whenever only unusable input arrived for longer than the stale timeout, OK again
    once clean data has flowed for a while."""
    p, frames = clean_frames
    rng = np.random.default_rng(20261215)
    an = SealAnalyser(_settings(p))
    timeout = an.settings.stale_timeout_s
    wall = 0.0
    messages = 0
    last_usable_wall = None
    bursts_checked = 0
    offset = 0.0
    while messages < 10_000:
        # a stretch of clean frames (time base moves on, so the clock never goes back)
        n_clean = int(rng.integers(1, 120))
        start = int(rng.integers(0, len(frames) - n_clean))
        for fr in frames[start : start + n_clean]:
            wall += FRAME_S
            _feed_frame(an, fr, wall, offset=offset)
            messages += 3
            last_usable_wall = wall
            an.check_stale(wall)
        offset += frames[start + n_clean - 1]["tilt"][1][-1, 0] + 1.0
        # a burst of hostile messages, some long enough to go STALE
        n_bad = int(rng.integers(1, 800))
        for _ in range(n_bad):
            fr = frames[int(rng.integers(len(frames)))]
            kind = str(rng.choice(["tilt", "film", "contact"]))
            ch, rows = fr[kind]
            k, c, r = _mutate(rng, kind, ch, rows)
            r = r.copy()
            if r.ndim == 2 and r.shape[0] and r.shape[1] and np.issubdtype(r.dtype, np.floating):
                r[:, 0] += offset
            wall += FRAME_S / 3
            an.feed(k, tuple(c), r, wall_time_s=wall)
            messages += 1
            an.check_stale(wall)
            assert an.overall_level not in (WARN, ERROR), an.overall_message
        if last_usable_wall is not None and wall - last_usable_wall > timeout + 0.05:
            assert an.overall_level == STALE, an.overall_message
            bursts_checked += 1
        offset += 1000.0
    assert bursts_checked > 5
    assert not [e for e in an.events if e.level > OK], an.events[:3]
    # clean data for long enough brings it back
    for fr in frames:
        wall += FRAME_S
        _feed_frame(an, fr, wall, offset=offset)
        an.check_stale(wall)
    assert an.overall_level == OK, an.overall_message
