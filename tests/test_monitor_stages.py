"""The monitor's stages one by one: each with its own state, each on its own input.

FrameAssembler (joining, lost and late blocks, the waits, clock faults, two sources), the
data-quality and probe checks over explicit states, ShaftAngle and OrderTracker, MeterPairing,
AlarmLogic; and the size limits the stages keep (docs/architecture.md, "The monitor pipeline").
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from monitor_cases import C0, CONTACT, FILM, METERS, SIGMA, TILT, seal_blocks

from seal_monitor_pkg.core.alarm_logic import AlarmLogic, Status
from seal_monitor_pkg.core.alarms import ALERT, DANGER, OK, STALE
from seal_monitor_pkg.core.assembler import ClockFault, Dropped, FrameAssembler, MeterBlock, Ready
from seal_monitor_pkg.core.checks import (
    ProbeCheck,
    ProbeState,
    QualityState,
    check_quality,
    frame_quality,
    probe_film,
)
from seal_monitor_pkg.core.frame import Block, Frame
from seal_monitor_pkg.core.meters import MeterPairing, ShearIntegral
from seal_monitor_pkg.core.settings import MonitorSettings
from seal_monitor_pkg.core.spectra import order_spectra
from seal_monitor_pkg.core.tracking import OrderTracker, SegmentSpectra, ShaftAngle

pytestmark = pytest.mark.unit

LAYOUT = {"tilt": TILT, "film": FILM, "contact": CONTACT, "meters": METERS}


def settings(**kw) -> MonitorSettings:
    return MonitorSettings(surface_sigma=SIGMA, clearance=C0, **kw)


@pytest.fixture(scope="module")
def blocks():
    return seal_blocks(1.2, thin_from_s=0.8)


def feed(asm: FrameAssembler, blk: dict, kinds=("tilt", "film", "contact"), wall=None) -> list:
    out = []
    for kind in kinds:
        out += list(asm.feed(kind, LAYOUT[kind], blk[kind], wall))
    return out


def frame_of(blk: dict) -> Frame:
    """The frame of a block set, its blocks in column order (as the assembler keeps them)."""
    got = {k: Block(LAYOUT[k], np.asfortranarray(blk[k])) for k in ("tilt", "film", "contact")}
    return Frame(got["tilt"], got["film"], got["contact"])


# ---------------------------------------------------------------------- FrameAssembler
def test_frames_are_joined_whatever_the_order_of_their_streams(blocks):
    a, b = FrameAssembler(settings()), FrameAssembler(settings())
    got_a = [ev for blk in blocks[:30] for ev in feed(a, blk)]
    got_b = []
    for blk in blocks[:30]:
        got_b += feed(b, blk, ("contact",))
    for blk in blocks[:30]:
        got_b += feed(b, blk, ("film", "tilt"))
    assert [type(e) for e in got_a] == [Ready] * 30 == [type(e) for e in got_b]
    for x, y in zip(got_a, got_b, strict=True):
        assert x.frame.key == y.frame.key and x.frame.contact is not None
        np.testing.assert_array_equal(x.frame.gamma_xi, y.frame.gamma_xi)
        assert x.frame.gamma_xi.base is not None  # a column of the block, in column order
    assert got_a[0].previous_end is None and got_a[1].previous_end == float(
        blocks[0]["tilt"][-1, 0]
    )
    assert a.frames == 30 and a.frames_incomplete == a.late_blocks == 0


def test_a_frame_without_its_tilt_block_is_dropped_and_a_block_after_it_is_late(blocks):
    asm = FrameAssembler(settings())
    feed(asm, blocks[0])
    assert feed(asm, blocks[1], ("film",)) == []  # tilt 1 not yet come: it waits
    out = feed(asm, blocks[2], ("tilt",))  # tilt 2 (each stream in order): tilt 1 is lost
    assert [type(e) for e in out] == [Dropped] and out[0].key == float(blocks[1]["tilt"][0, 0])
    assert asm.frames_incomplete == 1
    assert feed(asm, blocks[1], ("contact",)) == []  # its contact block: late, not a new frame
    assert asm.late_blocks == 1 and asm.frames_incomplete == 1 and asm.clock_faults == 0
    assert [type(e) for e in feed(asm, blocks[2], ("film", "contact"))] == [Ready]


def test_a_frame_waits_for_its_contact_block_at_most_the_queue_depth(blocks, monkeypatch):
    monkeypatch.setattr(FrameAssembler, "MAX_PENDING_FRAMES", 5)
    asm = FrameAssembler(settings())
    out = [ev for blk in blocks[:12] for ev in feed(asm, blk, ("tilt", "film"))]
    assert len(out) == 12 - 5 and all(isinstance(e, Ready) for e in out)
    assert all(e.frame.contact is None for e in out)
    assert [e.frame.key for e in asm.flush()] == [float(b["tilt"][0, 0]) for b in blocks[7:12]]


def test_a_silent_contact_stream_holds_the_frames_only_briefly(blocks):
    asm = FrameAssembler(settings())
    out = []
    for i, blk in enumerate(blocks[:80]):
        out += feed(asm, blk, ("tilt", "film"), wall=0.01 * i)
        if i == FrameAssembler.CONTACT_WAITING_FRAMES:  # 0.5 s of the caller's clock
            assert out == []
    # then, with more than CONTACT_WAITING_FRAMES waiting, they go on, and those after at once
    assert len(out) == 80 and all(e.frame.contact is None for e in out)
    assert asm.last_frame_wall_s == pytest.approx(0.79)


def test_a_clock_going_back_is_a_fault_held_for_the_hold_time(blocks):
    asm = FrameAssembler(settings(clock_fault_hold_s=0.05))
    for blk in blocks[:20]:
        feed(asm, blk)
    out = feed(asm, blocks[3])
    assert isinstance(out[0], ClockFault) and "went back" in out[0].message
    assert asm.clock_faults == 1 and asm.last_end is not None
    held = [out[-1].clock_fault]
    for blk in blocks[4:12]:
        held += [e.clock_fault for e in feed(asm, blk)]
    assert held[0] is not None and held[-1] is None  # cleared after 0.05 s of contiguous frames
    assert 4 <= sum(h is not None for h in held) <= 7


def test_two_sources_on_the_topics_are_named(blocks):
    asm = FrameAssembler(settings())
    other = seal_blocks(0.2, t0=500.0)
    messages = []
    for blk, blk2 in zip(blocks[:20], other, strict=True):
        messages += [
            e.message for e in feed(asm, blk) + feed(asm, blk2) if isinstance(e, ClockFault)
        ]
    assert any("two sources" in m for m in messages) and asm.clock_faults > 10


def test_unusable_blocks_are_counted_and_meter_blocks_pass_in_their_place(blocks):
    asm = FrameAssembler(settings())
    assert list(asm.feed("film", ("t", "gap"), blocks[0]["film"][:, :2])) == []
    assert asm.unusable == {"film": 1} and "missing channel" in asm.last_block_problem
    (met,) = asm.feed("meters", METERS, blocks[0]["meters"])
    assert isinstance(met, MeterBlock) and asm.last_block_problem is None
    asm.reject("tilt", "tilt: malformed")
    assert asm.unusable_since_frame == 2 and asm.last_unusable == "tilt: malformed"
    feed(asm, blocks[0])
    assert asm.unusable_since_frame == 0


# ---------------------------------------------------------------------- the checks
def test_the_quality_check_is_a_pure_function_of_frame_and_state(blocks):
    s = settings()
    state = QualityState()
    f0, f2 = frame_of(blocks[0]), frame_of(blocks[2])
    v0 = check_quality(s, f0, None, state)
    assert v0.problem is None and not v0.gap and state == QualityState()  # not changed
    v2 = check_quality(s, f2, float(f0.t[-1]), v0.state)  # frame 1 missing: a gap
    assert v2.gap and v2.state.data_gaps == 1 and v2.state.samples_missing == 205
    assert check_quality(s, f2, float(f0.t[-1]), v0.state) == v2  # the same again


def test_a_stuck_channel_and_a_transducer_out_of_range(blocks):
    s = settings(stuck_time_s=0.03)
    state, verdicts = QualityState(), []
    prev = None
    for blk in blocks[:6]:
        blk = {k: v.copy() for k, v in blk.items()}
        blk["film"][:, 1] = 4e-6  # h_min constant
        fr = frame_of(blk)
        v = check_quality(s, fr, prev, state)
        state, prev = v.state, float(fr.t[-1])
        verdicts.append(v.problem)
    assert verdicts[:3] == [None] * 3 and "stuck channel h_min" in verdicts[-1]
    bad = {k: v.copy() for k, v in blocks[0].items()}
    bad["contact"][3, 1] = 1e12
    assert "transducer not OK: f_z" in frame_quality(s, frame_of(bad))[0]
    bad["tilt"][5, 2] = math.nan
    assert "non-finite values in tilt channel(s) gamma_xi" in frame_quality(s, frame_of(bad))[0]


def test_the_probe_check_is_pure_and_leaves_out_a_probe_off_the_others(blocks):
    s = settings(film_source="probes")
    fr = frame_of(blocks[0])
    start = ProbeState()
    got = probe_film(s, s.coning, start, fr)
    assert got.problem is None and set(got.status.values()) == {"ok"} and start == ProbeState()
    assert got.state.runout == pytest.approx(2e-5, rel=1e-6)  # the run-out the signals carry
    np.testing.assert_allclose(got.h, fr.h_min, rtol=0.2)
    off = {k: v.copy() for k, v in blocks[1].items()}
    off["film"][:, 3] += 1e-6  # probe_1 off what u_z, the tilts and the others imply
    stage = ProbeCheck(s)
    stage.check(frame_of(blocks[0]), s.coning)
    again = stage.check(frame_of(off), s.coning)
    assert again.problem is None and "um from what u_z" in again.status["probe_1"]
    assert stage.status is again.status and stage.state is again.state


# ---------------------------------------------------------------------- order tracking
def test_the_shaft_angle_runs_on_across_frames_and_counts_revolutions(blocks):
    shaft = ShaftAngle(64)
    tracks = []
    for blk in blocks[:50]:
        fr = frame_of(blk)
        tracks.append(shaft.track(fr.t, fr.shaft_angle, fr.gamma_xi, fr.gamma_eta))
    assert [t.fresh for t in tracks] == [True] + [False] * 49
    assert all(t.knots.size == 205 + 4 for t in tracks[1:])  # the previous frame's last 4 first
    assert all(t.first == p.last + 1 for p, t in itertools.pairwise(tracks))
    assert shaft.shaft_speed == pytest.approx(1000.0, rel=1e-9)
    assert shaft.revolutions == math.floor(1000.0 * 0.5 / (2 * math.pi))
    assert shaft.keyphasor_lost(float(blocks[49]["tilt"][-1, 0]), 0.03) is None
    shaft.restart()
    fr = frame_of(blocks[50])
    assert shaft.track(fr.t, fr.shaft_angle, fr.gamma_xi, fr.gamma_eta).fresh
    still = frame_of({**blocks[51], "tilt": blocks[51]["tilt"].copy()})
    still.tilt.rows[:, 1] = still.tilt.rows[0, 1]  # standstill
    for k in range(5):
        t = still.t + 0.01 * k
        shaft.track(t, still.shaft_angle, still.gamma_xi, still.gamma_eta)
    assert "keyphasor lost" in shaft.keyphasor_lost(float(t[-1]), 0.03)


def test_the_order_tracker_finds_the_order_1_line_and_restarts(blocks):
    s = settings()
    shaft, tracker = ShaftAngle(s.samples_per_revolution), OrderTracker(s)
    for blk in blocks[:100]:
        fr = frame_of(blk)
        tracker.add(shaft.track(fr.t, fr.shaft_angle, fr.gamma_xi, fr.gamma_eta))
    got = tracker.indicators(1.0)
    sp = tracker.spectrum
    i = int(np.argmax(sp.gamma_xi))
    assert sp.orders[i] == 1.0 and sp.gamma_xi[i] == pytest.approx(5e-5, rel=0.01)
    assert got["harmonic_count"] == 0 and got["nonsync_fraction"] < 1e-6
    assert got["poincare_scatter"] < 1e-6  # a periodic orbit
    tracker.restart()
    assert tracker.orbit_size() is None and len(tracker.poincare_points()) == 0
    assert tracker.spectrum is sp and tracker.indicators(1.1) == {}


def test_spectra_as_segments_complete_are_welch_over_those_segments(blocks):
    """SegmentSpectra: each spectrum is Welch (order_spectra) over the last completed segments
    of the fixed grid, to rounding; the Poincare part and the orbit are the order tracker's."""
    s = settings()
    nper = s.samples_per_revolution * s.spectrum_revolutions
    step = nper - nper // 2
    shaft, frame_wise = ShaftAngle(s.samples_per_revolution), OrderTracker(s)
    seg_shaft, segments = ShaftAngle(s.samples_per_revolution), SegmentSpectra(s)
    samples = np.empty((2, 0))  # every order-domain sample since the start
    formed = 0
    for k, blk in enumerate(blocks[:100]):
        fr = frame_of(blk)
        track = shaft.track(fr.t, fr.shaft_angle, fr.gamma_xi, fr.gamma_eta)
        frame_wise.add(track)
        segments.add(seg_shaft.track(fr.t, fr.shaft_angle, fr.gamma_xi, fr.gamma_eta))
        n = track.last - track.first + 1
        samples = np.concatenate((samples, frame_wise._od[:, frame_wise._od.shape[1] - n :]), 1)
        a, b = frame_wise.indicators(0.01 * k), segments.indicators(0.01 * k)
        assert a.get("poincare_scatter") == b.get("poincare_scatter")
        done = (samples.shape[1] - nper) // step + 1 if samples.shape[1] >= nper else 0
        if not done:
            assert "nonsync_fraction" not in b
            continue
        first = max(done - s.spectrum_averages, 0)
        rows = samples[:, first * step : (done - 1) * step + nper]
        want = order_spectra(rows[0], rows[1], s.samples_per_revolution, s.spectrum_revolutions)
        got = segments.spectrum
        for x, y in ((want.gamma_xi, got.gamma_xi), (want.gamma_eta, got.gamma_eta)):
            np.testing.assert_allclose(y, x, rtol=1e-12, atol=1e-12 * float(x.max()))
        np.testing.assert_allclose(got.full, want.full, rtol=1e-12, atol=1e-12 * want.full.max())
        formed = done
    assert formed > s.spectrum_averages  # the window has slid over the grid
    segments.restart()
    assert segments.indicators(2.0) == {}


# ---------------------------------------------------------------------- meters
def test_meter_rows_are_read_against_their_own_frame_before_or_after_it(blocks):
    s = settings()

    def rise(meters_first: bool) -> tuple[float, float]:
        m = MeterPairing(s)
        end = None
        for i, blk in enumerate(blocks):
            t = blk["tilt"][:, 0]
            rows = blk["meters"].copy()
            rows[:, 2] *= 1.0 + (0.5 if i > 105 else 0.0)  # after the baseline's first second
            if meters_first:
                m.add_block(METERS, rows, end)
            m.take_frame(float(t[0]), float(t[-1]), ShearIntegral(s, 0.0, 5e-6, s.coning))
            end = float(t[-1])
            if not meters_first:
                m.add_block(METERS, rows, end)
        return m.values_at(end)

    before, after = rise(True), rise(False)
    assert before == after and before[0] == pytest.approx(0.5, rel=0.05)
    assert math.isnan(MeterPairing(s).values_at(1.0)[0])  # no meter stream: unset


def test_a_meter_clock_that_goes_back_restarts_its_baseline(blocks):
    s = settings()
    m = MeterPairing(s)
    end = None
    for blk in blocks[:30]:
        t = blk["tilt"][:, 0]
        m.take_frame(float(t[0]), float(t[-1]), ShearIntegral(s, 0.0, 5e-6, s.coning))
        end = float(t[-1])
        m.add_block(METERS, blk["meters"], end)
    assert m.blocks == 30 and m.coning == pytest.approx(1e-4)
    m.add_block(METERS, blocks[5]["meters"], end)  # rows of an analysed frame, the clock back
    assert m.blocks == 31 and m.t == float(blocks[5]["meters"][-1, 0])


# ---------------------------------------------------------------------- alarm logic
def test_the_overall_level_is_the_worst_channels_and_stale_without_a_film(blocks):
    s = settings()
    logic = AlarmLogic(s, lambda: Status(logic.overall_level, logic.overall_message, 0.0))
    logic.update(0.1, {"film_margin": 10.0, "contact_force": 0.0})
    logic.update_overall(0.1, 10.0, {})
    assert logic.overall_level == OK and logic.overall_message.startswith("no contact")
    logic.update(0.2, {"film_margin": 3.5, "contact_force": 60.0})
    logic.update_overall(0.2, 3.5, {})
    assert logic.overall_level == DANGER and "contact_force" in logic.overall_message
    logic.update(0.3, {"film_margin": 3.5, "contact_force": 0.0})
    logic.update_overall(0.3, 3.5, {}, film_problem="no probe readings")
    assert logic.overall_level == DANGER  # the off-delay holds the contact force
    logic.update(1.5, {"contact_force": 0.0})
    logic.update_overall(1.5, math.nan, {}, film_problem="no probe readings")
    assert logic.overall_level == STALE and logic.overall_message == "no probe readings"
    seen = [st.level for st in logic.take_changes()]
    assert seen == [OK, DANGER, STALE] and not logic.changes_pending
    assert [e.level for e in logic.events if e.indicator == "film_margin"] == [ALERT]


def test_the_level_changes_kept_are_bounded():
    logic = AlarmLogic(settings(), lambda: Status(0, "", 0.0))
    for k in range(3 * AlarmLogic.MAX_KEPT_CHANGES):
        logic.set_overall(float(k), (OK, STALE)[k % 2], "x")
    assert len(logic.take_changes()) == AlarmLogic.MAX_KEPT_CHANGES
    assert len(logic.overall_events) == 3 * AlarmLogic.MAX_KEPT_CHANGES
