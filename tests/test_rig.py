"""The ROS-free rig (core/rig.py): samples -> blocks in the contract's column order, instrument
noise, instrument faults on every stream, ground truth, the outbox, the block clock, the schedule
and the pace. The simulator node publishes what it yields; these tests hold what it yields."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seal_sim_pkg import Simulation
from seal_sim_pkg.core.instruments import FaultSet, parse_faults
from seal_sim_pkg.core.rig import (
    BlockClock,
    InstrumentNoise,
    Outbox,
    Rig,
    Schedule,
    StreamPace,
    frame_series,
    ground_truth,
)
from seal_sim_pkg.core.scenario import ScheduleStep
from seal_sim_pkg.interface.contract import (
    CONTACT_CHANNELS,
    METER_CHANNELS,
    STREAM_KINDS,
    TILT_CHANNELS,
    film_channels,
)
from seal_sim_pkg.interface.paramspec import ParameterError

from conftest import preset

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def run():
    """0.2 s of set 1 (light contact) in one piece, and its simulation."""
    sim = Simulation(preset("set1_light_contact"))
    return sim, sim.advance(0.2)


def _quantities(s, sel=slice(None)):
    """What each contract channel must carry, by its name (the contract decides the order)."""
    q = {
        "t": s.t,
        "shaft_angle": np.mod(s.shaft_angle, 2 * math.pi),
        "gamma_xi": s.gamma_xi,
        "gamma_eta": s.gamma_eta,
        "u_z": s.u_z,
        "h_min": s.h_min,
        "f_z": s.contact_f_z,
        "m_xi": s.contact_m_xi,
        "m_eta": s.contact_m_eta,
        "shaft_speed": s.shaft_speed,
        "leakage": s.leakage,
        "friction_torque": s.friction_torque,
        "friction_power": s.friction_power,
        "face_temperature": s.face_temperature,
        "coning": s.coning,
        **{f"probe_{i}": s.probes[:, i] for i in range(s.probes.shape[1])},
    }
    return {k: v[sel] for k, v in q.items()}


def test_every_column_carries_the_quantity_its_contract_channel_names(run):
    """Column order, not only names: column j of each stream is the contract's channel j."""
    sim, s = run
    b = frame_series(s, sim.sample_rate, sim.meter_stride)
    q = _quantities(s)
    meter_sel = np.rint(s.t * sim.sample_rate).astype(np.int64) % sim.meter_stride == 0
    qm = _quantities(s, meter_sel)
    expected_channels = {
        "tilt": TILT_CHANNELS,
        "film": film_channels(3),
        "contact": CONTACT_CHANNELS,
        "meters": METER_CHANNELS,
    }
    for kind in STREAM_KINDS:
        channels = b.channels(kind)
        assert channels == expected_channels[kind]
        rows = b.rows(kind)
        assert rows.shape[1] == len(channels) and rows.dtype == np.float64
        for j, name in enumerate(channels):
            np.testing.assert_array_equal(rows[:, j], (qm if kind == "meters" else q)[name])
    # every column distinct (a swapped pair of equal columns would pass the loop above)
    for kind in ("tilt", "film", "contact", "meters"):
        rows = b.rows(kind)
        for i in range(rows.shape[1]):
            for j in range(i + 1, rows.shape[1]):
                if kind == "contact" and not rows[:, i].any() and not rows[:, j].any():
                    continue
                assert not np.array_equal(rows[:, i], rows[:, j]), (kind, i, j)
    # the meters' own samples: every meter_stride-th sample of the run
    assert b.meters.shape[0] == meter_sel.sum() > 0
    np.testing.assert_allclose(np.diff(b.meters[:, 0]), sim.meter_stride / sim.sample_rate)
    assert [k for k, _, _ in b.feeds()] == list(STREAM_KINDS)
    assert [k for k, _, _ in b.feeds(("film", "tilt"))] == ["tilt", "film"]


def test_a_time_offset_moves_every_stream_the_same(run):
    sim, s = run
    a = frame_series(s, sim.sample_rate, sim.meter_stride)
    b = frame_series(s, sim.sample_rate, sim.meter_stride, time_offset=3.5)
    for kind in STREAM_KINDS:
        np.testing.assert_allclose(b.rows(kind)[:, 0], a.rows(kind)[:, 0] + 3.5, rtol=1e-15)
        np.testing.assert_array_equal(b.rows(kind)[:, 1:], a.rows(kind)[:, 1:])


def test_the_rig_blocks_are_one_long_run_on_the_block_grid(run):
    """Blocks of 10 ms cover [k B, (k + 1) B) of the sample grid, gapless, and together they are
    the samples of one long run; the ground truth of each comes from its clean samples."""
    sim, whole = run
    rig = Rig(Simulation(sim.params), 0.01)
    blocks = list(rig.blocks(0.2))
    assert len(blocks) == 20
    tilt = np.concatenate([b.blocks.tilt for b in blocks])
    film = np.concatenate([b.blocks.film for b in blocks])
    ref = frame_series(whole, sim.sample_rate, sim.meter_stride)
    np.testing.assert_array_equal(tilt, ref.tilt[: tilt.shape[0]])
    np.testing.assert_array_equal(film, ref.film[: film.shape[0]])
    meters = np.concatenate([b.blocks.meters for b in blocks])
    np.testing.assert_array_equal(meters, ref.meters[: meters.shape[0]])
    fs = sim.sample_rate
    for k, b in enumerate(blocks):
        idx = np.rint(b.blocks.tilt[:, 0] * fs)
        assert idx[0] == math.ceil(k * 0.01 * fs - 1e-9)
        assert idx[-1] < (k + 1) * 0.01 * fs
    assert rig.node_time == pytest.approx(0.2)
    last = blocks[-1]
    assert last.truth["t_start_s"] == f"{last.blocks.t0:.9f}"
    assert last.truth["contact"] == "true"  # set 1 is in light contact
    assert last.truth["faults"] == "" and last.truth["scenario_step"] == "start"


def test_the_ground_truth_says_what_the_model_says(run):
    sim, s = run
    p = sim.params
    truth = ground_truth(s, 0.0, 0.2, p.surface_sigma, p.clearance, ["stuck:probe_0"], "ramp")
    f = s.contact_f_z
    assert truth["contact"] == "true"
    assert float(truth["contact_time_fraction"]) == pytest.approx(np.mean(f > 1e-3), abs=1e-4)
    assert float(truth["contact_force_max_N"]) == pytest.approx(f.max(), rel=1e-5)
    assert float(truth["h_min_over_C0_min"]) == pytest.approx(s.h_min.min() / p.clearance, 1e-5)
    assert truth["faults"] == "stuck:probe_0" and truth["scenario_step"] == "ramp"


def test_restarts_keep_the_node_time_gapless():
    clock = BlockClock(20480.0, 0.01)
    assert clock.block_end_index() == 205  # samples 0..204: [0, 10 ms)
    clock.run_block = 3
    assert clock.node_time == pytest.approx(0.03)
    clock.restart(next_sample=615)
    assert clock.time_offset == 615 / 20480.0 and clock.run_block == 0
    rig = Rig(Simulation(preset("set1_no_contact")), 0.01)
    first = list(rig.blocks(0.03))
    t_restart = rig.restart()
    second = list(rig.blocks(t_restart + 0.02))
    t = np.concatenate([b.blocks.tilt[:, 0] for b in first + second])
    np.testing.assert_allclose(np.diff(t), 1.0 / 20480.0, rtol=1e-9)
    # the restarted run starts again from the initial state
    np.testing.assert_array_equal(second[0].blocks.tilt[:, 1:], first[0].blocks.tilt[:, 1:])


def test_noise_acts_on_the_gaps_and_tilts_only_drawn_in_a_fixed_order(run):
    sim, s = run
    clean = frame_series(s, sim.sample_rate, sim.meter_stride)
    noisy = frame_series(s, sim.sample_rate, sim.meter_stride)
    noise = InstrumentNoise(probe_noise_std=5e-8, tilt_noise_std=1e-6, probe_resolution=1e-8)
    noise.apply(noisy, np.random.default_rng(7))
    n = len(clean)
    # the draws: h_min, u_z, the probes, then gamma_xi, gamma_eta (the simulator's seed decides
    # them, so its streams repeat run to run)
    rng = np.random.default_rng(7)
    h = clean.film[:, 1] + rng.normal(0.0, 5e-8, n)
    uz = clean.tilt[:, 4] + rng.normal(0.0, 5e-8, n)
    probes = clean.film[:, 2:] + rng.normal(0.0, 5e-8, (n, 3))
    gxi = clean.tilt[:, 2] + rng.normal(0.0, 1e-6, n)
    geta = clean.tilt[:, 3] + rng.normal(0.0, 1e-6, n)
    q = 1e-8
    np.testing.assert_array_equal(noisy.film[:, 1], np.round(h / q) * q)
    np.testing.assert_array_equal(noisy.film[:, 2:], np.round(probes / q) * q)
    np.testing.assert_array_equal(noisy.tilt[:, 4], np.round(uz / q) * q)
    np.testing.assert_array_equal(noisy.tilt[:, 2], gxi)
    np.testing.assert_array_equal(noisy.tilt[:, 3], geta)
    for kind, cols in (("tilt", [0, 1]), ("film", [0]), ("contact", [0, 1, 2, 3])):
        np.testing.assert_array_equal(noisy.rows(kind)[:, cols], clean.rows(kind)[:, cols])
    np.testing.assert_array_equal(noisy.meters, clean.meters)
    # the core's samples are never touched
    np.testing.assert_array_equal(clean.film[:, 1], s.h_min)


@pytest.mark.parametrize(
    "channel", ["shaft_speed", "leakage", "friction_torque", "friction_power", "face_temperature"]
)
def test_the_meter_channels_take_every_channel_fault(run, channel):
    sim, s = run
    specs = [
        {"type": "dropout", "channel": channel, "at": 0.02, "duration": 0.02},
        {"type": "stuck", "channel": channel, "at": 0.06, "duration": 0.03},
        {"type": "bias", "channel": channel, "at": 0.10, "duration": 0.02, "offset": 3.0},
        {"type": "drift", "channel": channel, "at": 0.13, "duration": 0.04, "rate": 50.0},
        {"type": "noise", "channel": channel, "at": 0.18, "std": 2.0},
    ]
    rig = Rig(Simulation(sim.params), 0.01, faults=FaultSet(parse_faults(specs), seed=1))
    blocks = list(rig.blocks(0.2))
    met = np.concatenate([b.blocks.meters for b in blocks])
    clean = frame_series(s, sim.sample_rate, sim.meter_stride).meters[: met.shape[0]]
    j = METER_CHANNELS.index(channel)
    t = met[:, 0]
    np.testing.assert_array_equal(met[:, 0], clean[:, 0])
    others = [k for k in range(1, len(METER_CHANNELS)) if k != j]
    np.testing.assert_array_equal(met[:, others], clean[:, others])

    def during(a, b):
        return (t >= a) & (t < b)

    assert np.isnan(met[during(0.02, 0.04), j]).all()
    stuck = met[during(0.06, 0.09), j]
    before = clean[t < 0.06, j][-1]
    assert (stuck == before).all()  # the last reading before the fault, across blocks
    np.testing.assert_allclose(met[during(0.10, 0.12), j], clean[during(0.10, 0.12), j] + 3.0)
    np.testing.assert_allclose(
        met[during(0.13, 0.17), j],
        clean[during(0.13, 0.17), j] + 50.0 * (t[during(0.13, 0.17)] - 0.13),
    )
    assert np.abs(met[t >= 0.18, j] - clean[t >= 0.18, j]).max() > 0.5
    np.testing.assert_array_equal(met[during(0.04, 0.06), j], clean[during(0.04, 0.06), j])
    # the ground truth names the faults of each block; the block streams are untouched
    names = {f for b in blocks for f in b.truth["faults"].split(",") if f}
    assert names == {f"{k}:{channel}" for k in ("dropout", "stuck", "bias", "drift", "noise")}
    tilt = np.concatenate([b.blocks.tilt for b in blocks])
    np.testing.assert_array_equal(tilt, frame_series(s, sim.sample_rate).tilt[: tilt.shape[0]])


def test_meter_faults_are_validated_like_the_others():
    (f,) = parse_faults([{"type": "stuck", "channel": "coning", "at": 1.0}])
    assert f.stream == "meters" and f.name == "stuck:coning"
    (f,) = parse_faults([{"type": "lost_blocks", "streams": ["meters"], "at": 1.0}])
    assert f.streams == ("meters",)
    # the meter stream only when named: the defaults stay the three block streams
    (f,) = parse_faults([{"type": "late_blocks", "at": 1.0}])
    assert f.streams == ("tilt", "film", "contact")
    for spec, words in (
        ({"type": "drift", "channel": "torque", "rate": 1.0}, ["unknown channel 'torque'"]),
        ({"type": "drift", "channel": "face_temperature"}, ["'rate'", "required"]),
        ({"type": "bias", "channel": "leakage", "offset": 2e6}, ["'offset'", "2000000"]),
        ({"type": "lost_blocks", "streams": ["meter"]}, ["streams", "meters"]),
    ):
        with pytest.raises(ParameterError) as info:
            parse_faults([spec])
        for w in words:
            assert w in str(info.value), (w, str(info.value))


def test_the_outbox_loses_holds_and_keeps_the_order():
    faults = FaultSet(
        parse_faults(
            [
                {"type": "lost_blocks", "at": 1.0, "duration": 1.0, "streams": ["meters"]},
                {"type": "late_blocks", "at": 3.0, "duration": 1.0, "max_delay_s": 0.5},
            ]
        ),
        seed=2,
    )
    box: Outbox[str] = Outbox()
    assert box.send(faults, "tilt", 0.5, "a", now=0.0) == "a"
    assert box.send(faults, "meters", 1.5, "m", now=0.0) is None and box.lost == 1
    assert box.send(faults, "tilt", 1.5, "b", now=0.0) == "b"  # only the meter stream
    assert box.send(faults, "tilt", 3.1, "c", now=10.0) is None  # held back
    assert box.send(faults, "film", 5.0, "d", now=10.0) is None  # behind it: order kept
    assert len(box) == 2 and box.due(10.0) == []
    assert box.due(10.6) == ["c", "d"] and len(box) == 0
    assert box.send(FaultSet([]), "tilt", 6.0, "e", now=11.0) == "e"


def test_the_schedule_gives_its_steps_in_data_time_order():
    sched = Schedule(
        [
            ScheduleStep(2.0, "up", {"shaft_speed": 1500.0}),
            ScheduleStep(1.0, "call", {}, hold=True),
        ]
    )
    assert sched.take(0.5) is None and sched.step_name == "start"
    step = sched.take(2.5)
    assert step is not None and step.name == "call" and sched.step_name == "start"  # a hold
    step = sched.take(2.5)
    assert step is not None and step.name == "up" and sched.step_name == "up"
    assert sched.take(9.0) is None and len(sched) == 0


def test_the_pace_with_a_rate_drop_a_stall_and_the_end_hold():
    pace = StreamPace(4.0)
    pace.rebase(now=100.0, data_time=2.0)
    assert pace.pace == 4.0 and pace.due_time(101.0) == pytest.approx(6.0)
    pace.fault_factor = 0.25
    assert pace.pace == 1.0
    flat_out = StreamPace(0.0)
    flat_out.fault_factor = 0.5
    assert flat_out.pace == 0.5  # a rate drop of a flat-out stream: half wall-clock pace
    pace.stall_until = 105.0
    assert pace.stalled(104.0, data_time=3.0)
    assert not pace.stalled(105.5, data_time=3.0)
    assert pace.due_time(105.5) == pytest.approx(3.0)  # rebased where the stall ended
    pace.ended = True
    assert pace.pace == 0.25  # holding at wall-clock pace, times the fault's factor
