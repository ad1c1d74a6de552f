"""The live view's reduction (no ROS, no viewer): envelopes keep every peak at its own time, the
orbit marks the keyphasor instants, the spectrum finds the whirl, states change only on change;
the trends sum up each 0.1 s of data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seal_sim_pkg.core.rig import block_rows
from seal_sim_pkg.core.trend import TrendReducer
from seal_sim_pkg.interface.contract import (
    CONTACT_CHANNELS,
    METER_CHANNELS,
    TILT_CHANNELS,
    film_channels,
)
from seal_sim_pkg.interface.view import (
    ALARM_OVERALL_ENTITY,
    FOUR_SIGMA_ENTITY,
    THREE_SIGMA_ENTITY,
    TRUTH_CONTACT_ENTITY,
    ViewReducer,
    alarm_entity,
    envelope,
)

pytestmark = pytest.mark.unit

FS = 20480.0
SPEED = 2000.0  # rad/s


def _blocks(duration_s: float, block: int = 205, spike_at: int | None = None):
    """(tilt rows, film rows) blocks of a forward whirl of 1e-4 rad plus a 3X reverse one."""
    n = int(duration_s * FS)
    t = np.arange(n) / FS
    th = SPEED * t
    gx = 1e-4 * np.cos(th) + 2e-5 * np.cos(-3 * th)
    ge = 1e-4 * np.sin(th) + 2e-5 * np.sin(-3 * th)
    uz = 1e-7 * np.sin(7.0 * t)
    h = 1e-6 + 2e-7 * np.sin(th)
    if spike_at is not None:
        h[spike_at] = 1e-8
    tilt = block_rows(
        TILT_CHANNELS, t=t, shaft_angle=np.mod(th, 2 * math.pi), gamma_xi=gx, gamma_eta=ge, u_z=uz
    )
    film = block_rows(film_channels(1), t=t, h_min=h, probe_0=h + 1e-6)
    for i in range(0, n, block):
        yield tilt[i : i + block], film[i : i + block]


def _feed(r: ViewReducer, duration_s: float, **kw):
    batches = []
    for k, (tilt, film) in enumerate(_blocks(duration_s, **kw)):
        r.add_block("tilt", TILT_CHANNELS, tilt)
        r.add_block("film", ("t", "h_min", "probe_0"), film)
        if k % 10 == 9:
            batches.append(r.take())
    batches.append(r.take(final=True))
    return batches


def _series(batches, entity):
    parts = [b.series[entity] for b in batches if entity in b.series]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def test_an_envelope_keeps_each_bins_least_and_greatest_sample_at_its_own_time():
    rng = np.random.default_rng(1)
    t = np.arange(1000) / FS
    y = rng.normal(size=1000)
    y[437] = 50.0  # a one-sample peak
    et, ey, used = envelope(t, y, 20)
    assert used == 1000
    assert np.all(np.diff(et) >= 0)  # time order
    bins = y.reshape(-1, 20)
    assert np.array_equal(np.sort(ey.reshape(-1, 2), axis=1)[:, 0], bins.min(axis=1))
    assert np.array_equal(np.sort(ey.reshape(-1, 2), axis=1)[:, 1], bins.max(axis=1))
    assert ey.max() == 50.0 and et[np.argmax(ey)] == t[437]
    # every point is a sample, at its own time
    idx = np.rint(et * FS).astype(int)
    assert np.array_equal(y[idx], ey)


def test_time_series_are_decimated_without_dropping_a_peak_across_blocks():
    r = ViewReducer(bins_per_second=1024.0)
    r.add_seal({"surface_sigma_m": "7e-7"})
    spike = 12345  # inside a block, not at its edge
    batches = _feed(r, 2.0, spike_at=spike)
    t, h = _series(batches, "film/h_min")
    n = int(2.0 * FS)
    assert 3500 < t.size < 4200  # about 2 points per bin of 20 samples: 2048 points a second
    assert np.all(np.diff(t) > 0)
    assert h.min() == 1e-8 and t[np.argmin(h)] == spike / FS
    # the envelope holds the data's extremes, also of the last samples (taken at the end)
    full = 1e-6 + 2e-7 * np.sin(SPEED * np.arange(n) / FS)
    assert h.max() == full.max()
    assert t[-1] == (n - 1) / FS
    for entity in ("tilt/gamma_xi", "tilt/gamma_eta", "tilt/u_z", "film/probe_0"):
        assert entity in {e for b in batches for e in b.series}
    # the sigma lines span the film's data time
    t3, y3 = _series(batches, THREE_SIGMA_ENTITY)
    _, y4 = _series(batches, FOUR_SIGMA_ENTITY)
    assert np.allclose(y3, 3 * 7e-7) and np.allclose(y4, 4 * 7e-7)
    assert t3.min() == 0.0 and t3.max() == pytest.approx(t[-1])


def test_the_orbit_marks_the_tilt_where_the_shaft_angle_passes_two_pi():
    r = ViewReducer(orbit_revolutions=8)
    batches = _feed(r, 0.5)
    orbits = [o for b in batches for o in b.orbits]
    assert len(orbits) >= 4  # one every 0.1 s of data
    last = orbits[-1]
    assert last.revolution_points.shape == (8, 2)
    # at shaft angle 2 pi k the whirls are at angle 0: (1e-4 + 2e-5, 0), to within linear
    # interpolation between samples d = n / fs apart: d^2 / 8 (1e-4 + 3^2 2e-5) = 3.3e-7 rad
    bound = (SPEED / FS) ** 2 / 8 * (1e-4 + 9 * 2e-5)
    assert np.allclose(last.revolution_points[:, 0], 1.2e-4, rtol=0, atol=bound)
    assert np.allclose(last.revolution_points[:, 1], 0.0, atol=bound)
    # the path covers the last 8 revolutions: 8 * 64.3 samples
    assert abs(last.path.shape[0] - 8 * 2 * math.pi / SPEED * FS) < 70


def test_orbits_and_spectra_come_every_period_of_data_whatever_the_takes():
    r = ViewReducer(period_s=0.1)
    for tilt, _ in _blocks(0.6):
        r.add_block("tilt", TILT_CHANNELS, tilt)
    b = r.take(final=True)  # one take of 0.6 s
    times = [o.t for o in b.orbits]
    assert len(times) == 6 and np.allclose(np.diff(times[:5]), 0.1, atol=1e-9)  # and the end
    spectra = [s.t for s in b.spectra]
    assert len(spectra) >= 4  # once 8 revolutions are in hand (20 ms), one every 0.1 s
    assert np.allclose(np.diff(spectra), 0.1, atol=1e-9)
    assert all(o.revolution_points.shape == (8, 2) for o in b.orbits[1:])


def test_the_order_spectrum_shows_forward_and_reverse_whirl_at_their_orders():
    r = ViewReducer(spectrum_revolutions=8, max_order=10)
    batches = _feed(r, 0.5)
    spectra = [s for b in batches for s in b.spectra]
    assert len(spectra) >= 3
    sp = spectra[-1]
    assert sp.orders.min() == -10 and sp.orders.max() == 10
    at = {float(o): float(a) for o, a in zip(sp.orders, sp.amplitude, strict=True)}
    assert at[1.0] == pytest.approx(1e-4, rel=0.01)  # forward whirl
    assert at[-3.0] == pytest.approx(2e-5, rel=0.02)  # reverse whirl at 3X (linear resampling)
    assert at[3.0] < 1e-7 and at[-1.0] < 1e-7


def test_levels_and_truth_are_sent_as_state_changes_only():
    r = ViewReducer()
    values = {"data_time_s": "0.5", "film_margin_level": "OK", "contact_force_level": "OK"}
    r.add_alarm(0, "no contact", values)
    r.add_alarm(0, "no contact", {**values, "data_time_s": "0.7"})  # no change: nothing sent
    r.add_alarm(
        1, "contact suspected", {**values, "data_time_s": "0.9", "film_margin_level": "WARN"}
    )
    r.add_truth({"t_start_s": "0.0", "contact": "false"})
    r.add_truth({"t_start_s": "0.01", "contact": "false"})
    r.add_truth({"t_start_s": "0.02", "contact": "true"})
    b = r.take()
    assert b.states[ALARM_OVERALL_ENTITY] == [(0.5, "OK"), (0.9, "WARN")]
    assert b.states[alarm_entity("film_margin")] == [(0.5, "OK"), (0.9, "WARN")]
    assert b.states[alarm_entity("contact_force")] == [(0.5, "OK")]
    assert b.states[TRUTH_CONTACT_ENTITY] == [(0.0, "no contact"), (0.02, "contact")]
    assert [lvl for _, lvl, _ in b.log] == ["OK", "WARN"]
    assert r.take().empty()


def test_a_gap_in_a_stream_is_counted_as_missed_view_frames():
    r = ViewReducer()
    blocks = list(_blocks(0.2))
    for k, (tilt, _) in enumerate(blocks):
        if k not in (5, 6, 7):
            r.add_block("tilt", TILT_CHANNELS, tilt)
    assert r.blocks_missed == 3
    assert r.blocks["tilt"] == len(blocks) - 3


def test_bad_reducer_settings_are_refused_by_name():
    with pytest.raises(ValueError, match="orbit_revolutions"):
        ViewReducer(orbit_revolutions=0)
    with pytest.raises(ValueError, match="bins_per_second"):
        ViewReducer(bins_per_second=math.nan)


def _rig_blocks(n_blocks: int, block_s: float = 0.01):
    for k in range(n_blocks):
        t = k * block_s + np.arange(205) / FS
        tilt = block_rows(
            TILT_CHANNELS,
            t=t,
            shaft_angle=np.mod(SPEED * t, 2 * math.pi),
            gamma_xi=1e-4 * np.cos(t * 50),
            gamma_eta=-1e-4 * t,
            u_z=1e-7 * t,
        )
        film = block_rows(
            film_channels(3),
            t=t,
            h_min=1e-6 - 1e-7 * np.sin(t * 30),
            probe_0=t,
            probe_1=t,
            probe_2=t,
        )
        f = np.where(np.arange(205) == 100, 5.0 + k, 0.0)
        contact = block_rows(CONTACT_CHANNELS, t=t, f_z=f, m_xi=0.1 * f, m_eta=-0.2 * f)
        meters = block_rows(
            METER_CHANNELS,
            t=t[0:205:10],
            shaft_speed=2000.0,
            leakage=1e-7,
            friction_torque=0.5,
            friction_power=0.0,
            face_temperature=320.0,
            coning=4e-4,
        )
        yield tilt, film, contact, meters


def test_trends_sum_up_each_tenth_of_a_second():
    tr = TrendReducer(surface_sigma=5e-7)
    blocks = list(_rig_blocks(35))
    records = [r for b in blocks for r in tr.add(*b)]
    records += tr.flush()
    assert len(records) == 4  # 0-0.1, 0.1-0.2, 0.2-0.3, 0.3-0.35
    first = records[0]
    tilt = np.concatenate([b[0] for b in blocks[:10]])
    film = np.concatenate([b[1] for b in blocks[:10]])
    assert first.t == tilt[-1, 0]
    gi = [TILT_CHANNELS.index(c) for c in ("gamma_xi", "gamma_eta", "u_z")]
    assert first.tilt_min == tuple(tilt[:, gi].min(axis=0))
    assert first.tilt_max == tuple(tilt[:, gi].max(axis=0))
    assert first.film == (film[:, 1].min(), film[:, 1].max(), film[:, 1].min() / 5e-7)
    assert first.contact == pytest.approx(
        (14.0, 1.4, -2.8)
    )  # the block with the greatest force (k = 9)
    speed, leakage, torque, temperature = first.meters
    mi = METER_CHANNELS.index
    assert (speed, leakage, torque, temperature) == pytest.approx((2000.0, 1e-7, 0.5, 320.0))
    assert mi("face_temperature") == 5 and CONTACT_CHANNELS[1] == "f_z"
    assert [r.t for r in records] == pytest.approx(
        [0.1 - 1e-2 + 204 / FS + k * 0.1 for k in range(3)] + [0.34 + 204 / FS]
    )


def test_trends_without_meter_rows_leave_the_meters_unset():
    tr = TrendReducer(surface_sigma=5e-7)
    records = []
    for tilt, film, contact, _ in _rig_blocks(12):
        records += tr.add(tilt, film, contact, np.empty((0, len(METER_CHANNELS))))
    assert len(records) == 1
    assert all(math.isnan(v) for v in records[0].meters)
    with pytest.raises(ValueError, match="surface_sigma"):
        TrendReducer(surface_sigma=0.0)


def test_the_foxglove_layout_plots_fields_the_trend_messages_have():
    import json

    from rosbags.typesys import Stores, get_typestore

    from seal_sim_pkg.interface.contract import TOPIC_ALARM, TOPIC_TYPES, TREND_TOPICS, absolute

    from conftest import REPO

    store = get_typestore(Stores.ROS2_JAZZY)
    layout = json.loads((REPO / "config" / "foxglove_trends.json").read_text())
    paths = [p["value"] for cfg in layout["configById"].values() for p in cfg["paths"]]
    plotted = set()
    for path in paths:
        topic, *fields = path.split(".")
        assert topic in TOPIC_TYPES, path
        msgtype = TOPIC_TYPES[topic]
        for name in fields:  # each field exists in the message type, down to a number
            defs = dict(store.fielddefs[msgtype][1])
            assert name in defs, f"{path}: {msgtype} has no field {name!r}"
            _, sub = defs[name]
            msgtype = sub if isinstance(sub, str) else sub[0]
        assert msgtype in ("float64", "byte"), path
        plotted.add(topic)
    assert {absolute(t) for t in TREND_TOPICS} | {absolute(TOPIC_ALARM)} == plotted
    # every panel the layout places is configured, and every configured one placed
    placed = set()

    def walk(node):
        if isinstance(node, str):
            placed.add(node)
        else:
            walk(node["first"])
            walk(node["second"])

    walk(layout["layout"])
    assert placed == set(layout["configById"])


@pytest.mark.slow  # three command-line processes
def test_seal_rig_view_refuses_bad_input_by_name(tmp_path):
    import subprocess
    import sys

    def run(*args):
        r = subprocess.run(
            [sys.executable, "-m", "seal_sim_pkg.app.cli", "view", *args],
            capture_output=True,
            text=True,
            timeout=300,
        )
        return r.returncode, r.stderr.strip().splitlines()[-1]

    code, err = run("--rate", "2")
    assert code == 2 and "--rate and --until apply to --bag only" in err
    code, err = run("--bag", str(tmp_path))
    assert code == 2 and "is not a bag folder" in err
    code, err = run("--bag", str(tmp_path), "--rate", "-1")
    assert code == 2 and "--rate = -1.0 is out of range" in err
