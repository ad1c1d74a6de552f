"""The nodes under hostile input and abuse, across processes (docs/reliability.md): the monitor
never dies on data nor hides STALE, parameters are refused by name, integers are taken for
doubles, a service storm is answered, the recorder reports what it lost."""

from __future__ import annotations

import shutil
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from std_srvs.srv import SetBool

from seal_sim_pkg import Simulation
from seal_sim_pkg.core.rig import frame_series
from seal_sim_pkg.interface.contract import SIMULATOR_HARDWARE_ID
from seal_sim_pkg.ros.blocks import pack_block
from seal_sim_pkg.ros.qos import alarm_subscriber_qos, block_qos, service_qos
from seal_sim_pkg.testing import BIN, Listener, NodeProcess

from conftest import REPO, preset, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CONFIG = REPO / "config"
OK, WARN, ERROR, STALE = 0, 1, 2, 3


def _alarm_view(msg: DiagnosticStatus):
    level = msg.level if isinstance(msg.level, int) else msg.level[0]
    return level, msg.message, {kv.key: kv.value for kv in msg.values}


class _Source:
    """A stand-in simulator in the test process: publishes a noncontacting seal's blocks."""

    def __init__(self, L: Listener) -> None:
        self.pubs = {
            kind: L.node.create_publisher(Float64MultiArray, topic, block_qos())
            for kind, topic in (
                ("tilt", "seal/tilt"),
                ("film", "seal/film_thickness"),
                ("contact", "seal/contact_force"),
            )
        }
        self.sim = Simulation(preset("set1_no_contact"))
        self.t = 0.0

    def frames(self, seconds: float, mutate=None):
        """Publish ``seconds`` of 10 ms frames paced at about real time."""
        end = self.t + seconds
        while self.t < end - 1e-9:
            self.t += 0.01
            b = frame_series(self.sim.advance(self.t), self.sim.sample_rate)
            for kind, ch, rows in b.feeds(("tilt", "film", "contact")):
                if mutate is not None:
                    ch, rows = mutate(kind, ch, rows.copy())
                self.pubs[kind].publish(pack_block(ch, rows))
            time.sleep(0.01)

    def publish_raw(self, kind: str, msg: Float64MultiArray) -> None:
        self.pubs[kind].publish(msg)


def _malformed() -> Float64MultiArray:
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label="row", size=5, stride=25),
        MultiArrayDimension(label="a", size=5, stride=5),
    ]
    msg.data = [0.0] * 25
    return msg


def _monitor(ros_env, tmp_path, sigma=1.0e-7):
    args = ["--params-file", str(CONFIG / "monitor.yaml"), "-p", f"surface_sigma:={sigma}"]
    return NodeProcess("monitor", args, ros_env, tmp_path / "monitor.log")


@pytest.mark.timing  # STALE within 2.5 s; the source paced here
def test_the_monitor_survives_bad_blocks_and_turns_stale_on_unusable_data(ros_env, tmp_path):
    with Listener() as L:
        alarms = L.subscribe(
            DiagnosticStatus, "seal/contact_alarm", alarm_subscriber_qos(), _alarm_view
        )
        src = _Source(L)
        with _monitor(ros_env, tmp_path) as mon:
            L.wait_for(lambda: len(alarms) > 0, timeout=60, what="the monitor's first status")
            src.frames(1.0)
            L.wait_for(lambda: alarms[-1][1][0] == OK, timeout=20, what="OK on clean data")

            # 1: a film block with channels t,gap beside valid tilt and contact blocks
            def gap_film(kind, ch, rows):
                return (("t", "gap"), rows[:, :2]) if kind == "film" else (ch, rows)

            src.frames(0.1, gap_film)
            src.frames(0.3)
            assert mon.alive(), mon.log()[-2000:]
            # 2: 3 s of nothing but malformed messages: STALE after the stale timeout
            t0 = time.monotonic()
            stale_after = None
            while time.monotonic() - t0 < 3.0:
                for kind in ("tilt", "film", "contact"):
                    src.publish_raw(kind, _malformed())
                time.sleep(0.01)
                with L.lock:
                    if stale_after is None and alarms[-1][1][0] == STALE:
                        stale_after = time.monotonic() - t0
            assert stale_after is not None and stale_after < 2.5, stale_after
            with L.lock:
                last = alarms[-1][1]
            assert "no usable data" in last[1] and int(last[2]["unusable_messages"]) > 100
            # back to OK on clean data
            src.frames(1.0)
            L.wait_for(lambda: alarms[-1][1][0] == OK, timeout=20, what="OK again")

            # 3: every 7th sample time NaN for 1 s
            def nan_times(kind, ch, rows):
                rows[::7, 0] = np.nan
                return ch, rows

            src.frames(1.0, nan_times)
            L.wait_for(lambda: alarms[-1][1][0] == STALE, timeout=10, what="STALE on NaN times")
            assert "non-finite sample times" in alarms[-1][1][1]
            assert mon.alive(), mon.log()[-2000:]
    assert "Traceback" not in mon.log()


def test_a_second_source_on_the_topics_turns_the_monitor_stale(ros_env, tmp_path):
    """A second simulator on the domain: the data clock flips between two runs: STALE, named."""
    sim_args = ["--params-file", str(CONFIG / "set1_no_contact.yaml")]
    with Listener() as L:
        alarms = L.subscribe(
            DiagnosticStatus, "seal/contact_alarm", alarm_subscriber_qos(), _alarm_view
        )
        with (
            _monitor(ros_env, tmp_path),
            NodeProcess("simulator", sim_args, ros_env, tmp_path / "sim1.log"),
        ):
            L.wait_for(lambda: alarms and alarms[-1][1][0] == OK, timeout=90, what="OK, one source")
            with NodeProcess("simulator", sim_args, ros_env, tmp_path / "sim2.log"):
                L.wait_for(
                    lambda: alarms[-1][1][0] == STALE and "two sources" in alarms[-1][1][1],
                    timeout=90,
                    what="STALE naming two sources",
                )
                n = len(alarms)
                # and it stays STALE while both stream (the 1 Hz status keeps coming)
                L.wait_for(lambda: len(alarms) >= n + 3, timeout=20, what="three more statuses")
                with L.lock:
                    assert {a[0] for _, a in alarms[n:]} == {STALE}, [a[1] for _, a in alarms[n:]]
                    assert int(alarms[-1][1][2]["clock_faults"]) > 10


def _set(L: Listener, node: str, name: str, value, ptype):
    field = {
        ParameterType.PARAMETER_INTEGER: "integer_value",
        ParameterType.PARAMETER_DOUBLE: "double_value",
    }[ptype]
    pv = ParameterValue(type=ptype, **{field: value})
    req = SetParameters.Request(parameters=[ParameterMsg(name=name, value=pv)])
    return L.call(SetParameters, f"/{node}/set_parameters", req).results[0]


def test_parameters_integers_for_doubles_unknown_names_and_a_service_storm(ros_env, tmp_path):
    # start-up: a params file that types a double parameter as an integer
    params = yaml.safe_load((CONFIG / "set1_light_contact.yaml").read_text())
    params["simulator"]["ros__parameters"]["shaft_speed"] = 1000
    params["simulator"]["ros__parameters"]["shaft_sped"] = 1000.0  # a typo: warned, not silent
    cfg = tmp_path / "int.yaml"
    cfg.write_text(yaml.safe_dump(params))
    with Listener() as L:
        diags = L.subscribe(DiagnosticArray, "/diagnostics", 50)
        with (
            NodeProcess(
                "simulator", ["--params-file", str(cfg)], ros_env, tmp_path / "sim.log"
            ) as sim,
            _monitor(ros_env, tmp_path),
        ):
            # the simulator's own diagnostics (the monitor publishes on /diagnostics too)
            L.wait_for(
                lambda: any(
                    st.hardware_id == SIMULATOR_HARDWARE_ID for _, d in diags for st in d.status
                ),
                timeout=90,
                what="the simulator streaming",
            )
            assert "shaft_sped" in sim.log() and "does not have" in sim.log()
            # run time: `ros2 param set /simulator shaft_speed 1100` sends an integer
            res = _set(L, "simulator", "shaft_speed", 1100, ParameterType.PARAMETER_INTEGER)
            assert res.successful, res.reason
            for node in ("simulator", "monitor"):
                res = _set(L, node, "shaft_sped", 1.0, ParameterType.PARAMETER_DOUBLE)
                assert not res.successful and "'shaft_sped'" in res.reason, res.reason
            res = _set(L, "monitor", "film_margin.alert", 5, ParameterType.PARAMETER_INTEGER)
            assert res.successful, res.reason
            # 90 requests sent without waiting are all answered
            # (a burst needs a deep queue on the client's side too: service_qos())
            client = L.node.create_client(SetBool, "seal/pause", qos_profile=service_qos())
            assert client.wait_for_service(timeout_sec=30)
            futures = [client.call_async(SetBool.Request(data=False)) for _ in range(90)]
            L.wait_for(lambda: all(f.done() for f in futures), timeout=60, what="90 answers")
            assert all(f.result().success for f in futures)
            assert sim.alive()


def test_the_recorder_refuses_an_unwritable_path_and_reports_a_deleted_bag(ros_env, tmp_path):
    r = subprocess.run(
        [str(BIN / "recorder"), "--ros-args", "-p", "bag_path:=/proc/seal_rig_bag"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "bag_path" in r.stderr and "/proc/seal_rig_bag" in r.stderr
    assert "Traceback" not in r.stderr
    bag = tmp_path / "bag"
    sim_args = [
        "--params-file",
        str(CONFIG / "set1_light_contact.yaml"),
        "-p",
        "wait_for_subscribers:=1",
    ]
    with (
        NodeProcess("recorder", ["-p", f"bag_path:={bag}"], ros_env, tmp_path / "rec.log") as rec,
        NodeProcess("simulator", sim_args, ros_env, tmp_path / "sim.log"),
    ):
        deadline = time.monotonic() + 120
        while len(list(bag.glob("*.mcap"))) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert len(list(bag.glob("*.mcap"))) >= 2
        # the bag folder deleted while recording, as `rm -rf` does it: once more should the
        # recorder have written its next split into it between the listing and the rmdir
        for _ in range(100):
            try:
                shutil.rmtree(bag)
                break
            except OSError:  # ENOTEMPTY: a split written meanwhile
                time.sleep(0.01)
        else:
            raise AssertionError("the bag folder could not be deleted in 100 tries")
        wait_until(lambda: "deleted while recording" in rec.log(), 60, "the recorder's report")
        wait_until(lambda: len(list(bag.glob("*.mcap"))) >= 1, 60, "a split after the deletion")
        code = rec.stop(signal.SIGINT)
    log = rec.log()
    assert code == 1, log[-2000:]
    assert "deleted while recording" in log
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert all((bag / f).is_file() for f in meta["relative_file_paths"]), meta[
        "relative_file_paths"
    ]
