"""seal/trend/*: the simulator publishes, across processes, one stamped message of each trend topic
per 0.1 s of data, and each holds what the block streams of that interval hold."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from std_msgs.msg import Float64MultiArray

from seal_sim_pkg.interface.contract import (
    METER_CHANNELS,
    TILT_CHANNELS,
    TOPIC_CONTACT,
    TOPIC_FILM,
    TOPIC_METERS,
    TOPIC_TILT,
    TOPIC_TREND_CONTACT,
    TOPIC_TREND_FILM,
    TOPIC_TREND_METERS,
    TOPIC_TREND_SPEED,
    TOPIC_TREND_TILT_MAX,
    TOPIC_TREND_TILT_MIN,
    TREND_PERIOD_S,
)
from seal_sim_pkg.interface.files import preset_path
from seal_sim_pkg.ros.qos import block_qos, meter_qos
from seal_sim_pkg.testing import Listener, NodeProcess, block_rows, stacked

from conftest import preset

pytestmark = pytest.mark.ros

TRENDS = {
    TOPIC_TREND_TILT_MIN: Vector3Stamped,
    TOPIC_TREND_TILT_MAX: Vector3Stamped,
    TOPIC_TREND_FILM: Vector3Stamped,
    TOPIC_TREND_CONTACT: WrenchStamped,
    TOPIC_TREND_METERS: Vector3Stamped,
    TOPIC_TREND_SPEED: TwistStamped,
}


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_the_simulator_publishes_the_trends_of_its_blocks(ros_env, tmp_path):
    sigma = preset("set2_heavy_contact").surface_sigma
    with Listener() as L:
        blocks = {
            k: L.subscribe(Float64MultiArray, t, q, block_rows)
            for k, t, q in (
                ("tilt", TOPIC_TILT, block_qos()),
                ("film", TOPIC_FILM, block_qos()),
                ("contact", TOPIC_CONTACT, block_qos()),
                ("meters", TOPIC_METERS, meter_qos()),
            )
        }
        trends = {t: L.subscribe(kind, t, 10) for t, kind in TRENDS.items()}
        args = [
            "--params-file",
            str(preset_path("set2_heavy_contact")),
            "-p",
            "wait_for_subscribers:=1",
            "-p",
            "end_time:=1.2",
        ]
        with NodeProcess("simulator", args, ros_env, tmp_path / "sim.log") as sim:
            L.wait_for(
                lambda: all(len(b) >= 11 for b in trends.values()),
                timeout=180,
                what="11 trend messages of each topic",
            )
            assert sim.alive(), sim.log()
        with L.lock:
            rows = {k: stacked(b) for k, b in blocks.items()}
            got = {t: [m for _, m in b] for t, b in trends.items()}

    stamps = [_stamp(m) for m in got[TOPIC_TREND_FILM]]
    assert np.allclose(np.diff(stamps), TREND_PERIOD_S, atol=2 / 20480)  # one per 0.1 s of data
    for topic, msgs in got.items():
        assert [_stamp(m) for m in msgs][:11] == stamps[:11], topic
        assert all(m.header.frame_id == "seal_stator" for m in msgs)
    tilt, film, contact, meters = rows["tilt"], rows["film"], rows["contact"], rows["meters"]
    gi = [TILT_CHANNELS.index(c) for c in ("gamma_xi", "gamma_eta", "u_z")]
    checked = 0
    for k, t_end in enumerate(stamps[:10]):
        # the interval [k P, (k + 1) P) of data time: the blocks that start in it
        lo, hi = k * TREND_PERIOD_S, t_end
        sel = (tilt[:, 0] >= lo - 1e-9) & (tilt[:, 0] <= hi + 1e-12)
        if not sel.any():
            continue
        vmin = got[TOPIC_TREND_TILT_MIN][k].vector
        vmax = got[TOPIC_TREND_TILT_MAX][k].vector
        assert (vmin.x, vmin.y, vmin.z) == tuple(tilt[sel][:, gi].min(axis=0))
        assert (vmax.x, vmax.y, vmax.z) == tuple(tilt[sel][:, gi].max(axis=0))
        fsel = (film[:, 0] >= lo - 1e-9) & (film[:, 0] <= hi + 1e-12)
        f = got[TOPIC_TREND_FILM][k].vector
        assert (f.x, f.y) == (film[fsel, 1].min(), film[fsel, 1].max())
        assert f.z == pytest.approx(film[fsel, 1].min() / sigma, rel=1e-12)
        csel = (contact[:, 0] >= lo - 1e-9) & (contact[:, 0] <= hi + 1e-12)
        i = np.argmax(contact[csel, 1])
        w = got[TOPIC_TREND_CONTACT][k].wrench
        assert (w.force.z, w.torque.x, w.torque.y) == tuple(contact[csel][i, 1:4])
        msel = (meters[:, 0] >= lo - 1e-9) & (meters[:, 0] <= hi + 1e-12)
        m = got[TOPIC_TREND_METERS][k].vector
        mi = METER_CHANNELS.index
        expect = meters[msel][:, [mi("leakage"), mi("friction_torque"), mi("face_temperature")]]
        assert (m.x, m.y, m.z) == pytest.approx(tuple(expect.mean(axis=0)), rel=1e-12)
        speed = got[TOPIC_TREND_SPEED][k].twist.angular.z
        assert speed == pytest.approx(meters[msel][:, mi("shaft_speed")].mean(), rel=1e-12)
        checked += 1
    assert checked >= 9
    assert max(got[TOPIC_TREND_CONTACT][k].wrench.force.z for k in range(10)) > 1.0  # contact
