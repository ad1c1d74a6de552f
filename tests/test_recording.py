"""Recorder, seal-rig run / analyze / play and the launch file."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import types
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool

from seal_monitor_pkg.core.offline import live_alarm_events, read_bag
from seal_sim_pkg.interface.blocks import unpack_block
from seal_sim_pkg.interface.contract import METER_CHANNELS
from seal_sim_pkg.ros.qos import block_qos
from seal_sim_pkg.testing import BIN, Listener, NodeProcess

from conftest import FS, REPO, assert_every_sample_once, bag_count, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CONFIG = REPO / "config"
ALARM_SUB_QOS = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def _data_time(msg: DiagnosticStatus) -> float:
    return float({kv.key: kv.value for kv in msg.values}.get("data_time_s", "nan"))


def _sim_diag(msg: DiagnosticArray):
    for st in msg.status:
        if st.hardware_id == "seal_rig_simulator":
            return {kv.key: kv.value for kv in st.values} | {"message": st.message}
    return None


def test_recorded_bag_holds_every_block_with_types_qos_and_mcap(ros_env, tmp_path):
    bag = tmp_path / "bag"
    with Listener() as L:
        diags = L.subscribe(DiagnosticArray, "/diagnostics", 100, _sim_diag)
        rec = NodeProcess("recorder", ["-p", f"bag_path:={bag}"], ros_env, tmp_path / "rec.log")
        sim = NodeProcess(
            "simulator",
            [
                "--params-file",
                str(CONFIG / "set1_light_contact.yaml"),
                "-p",
                "real_time_factor:=0.0",
                "-p",
                "wait_for_subscribers:=1",
            ],
            ros_env,
            tmp_path / "sim.log",
        )
        with rec, sim:
            L.wait_for(
                lambda: any(d and float(d["sim_time_s"]) > 3.0 for _, d in diags),
                timeout=120,
                what="3 s of rig time",
            )
            assert L.call(SetBool, "seal/pause", SetBool.Request(data=True)).success
            L.wait_for(
                lambda: any(d and d["paused"] == "true" for _, d in diags),
                timeout=10,
                what="paused diagnostics",
            )
            with L.lock:
                published = int(
                    [d for _, d in diags if d and d["paused"] == "true"][-1]["blocks_published"]
                )
            # the recorder takes what is in flight and writes it in its next split
            L.wait_for(
                lambda: bag_count(bag, "/seal/tilt") == published,
                timeout=30,
                what="every published block in the bag's splits",
            )
            assert rec.stop() == 0  # SIGINT: clean exit, last split written
    run = read_bag(bag)
    assert run.storage == "mcap" and run.version == 9
    for topic, kind in (
        ("/seal/tilt", "tilt"),
        ("/seal/film_thickness", "film"),
        ("/seal/contact_force", "contact"),
        ("/seal/meters", "meters"),
    ):
        info = run.topics[topic]
        assert info["msgtype"] == "std_msgs/msg/Float64MultiArray"
        assert "MultiArrayLayout layout" in info["msgdef"] and "float64[] data" in info["msgdef"]
        assert info["rihs01"].startswith("RIHS01_")
        q = info["qos"][0]
        # the publishers' QoS as discovery reports it (history and depth are not carried: ros2 bag
        # records the same)
        assert q.reliability.name == "RELIABLE" and q.durability.name == "VOLATILE"
        assert info["count"] == published, (topic, info["count"], published)
        if kind == "meters":  # the meters' own samples: every meter_stride-th sample, none lost
            channels, rows = run.series(kind)
            assert channels == METER_CHANNELS
            k = np.rint(rows[:, 0] * FS)
            assert k[0] == 0 and np.all(np.diff(k) == round(FS / 2048.0))
            assert np.all(rows[:, channels.index("friction_torque")] > 0.0)
            # the face warms from the fluid's 293.15 K, never above the steady rise q P / G_th
            rise = rows[:, channels.index("face_temperature")] - 293.15
            power = rows[:, channels.index("friction_power")]
            assert rise[0] == 0.0 and np.all(rise >= 0.0) and rise.max() <= 0.5 * power.max() / 15.0
            continue
        assert_every_sample_once(run.series(kind)[1][:, 0])
    assert run.topics["/diagnostics"]["msgtype"] == "diagnostic_msgs/msg/DiagnosticArray"
    assert (
        run.topics["/clock"]["msgtype"] == "rosgraph_msgs/msg/Clock"
        and run.topics["/clock"]["count"] > 100
    )
    meta = (bag / "metadata.yaml").read_text()
    assert "storage_identifier: mcap" in meta and "version: 9" in meta


@pytest.mark.timing  # the bag within 1.25 s of the kill
def test_a_sigkilled_recorder_leaves_a_bag_that_opens_with_data_up_to_a_second_before_the_kill(
    ros_env, tmp_path
):
    bag = tmp_path / "bag"
    with Listener() as L:
        tilt = L.subscribe(
            Float64MultiArray, "seal/tilt", block_qos(), lambda m: unpack_block(m)[1][-1, 0]
        )
        with (
            NodeProcess(
                "recorder", ["-p", f"bag_path:={bag}"], ros_env, tmp_path / "rec.log"
            ) as rec,
            NodeProcess(
                "simulator",
                [
                    "--params-file",
                    str(CONFIG / "set1_light_contact.yaml"),
                    "-p",
                    "wait_for_subscribers:=1",
                ],
                ros_env,
                tmp_path / "sim.log",
            ),
        ):
            L.wait_for(
                lambda: len(tilt) > 0 and tilt[-1][1] > 4.0, timeout=90, what="4 s of rig time"
            )
            rec.proc.send_signal(signal.SIGKILL)
            with L.lock:
                t_kill = tilt[-1][1]
            rec.proc.wait(10)
    assert rec.proc.returncode == -signal.SIGKILL
    run = read_bag(bag)  # opens as is: complete split files and their metadata.yaml
    t = run.series("tilt")[1][:, 0]
    assert_every_sample_once(t)
    # at most one split (1 s) plus the split being written when the kill came: writing and fsyncing
    # 1 s of rig data took up to ~0.1 s in CI (a kill 60 ms after a rotation lost 1.06 s)
    assert t[-1] >= t_kill - 1.0 - 0.25, (t[-1], t_kill)
    assert not list(bag.glob("*.mcap.partial"))


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rig") / "run"
    proc = subprocess.run(
        [str(BIN / "seal-rig"), "run", "set2_heavy_contact", "--duration", "3", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out, proc.stdout


def test_seal_rig_run_writes_bag_report_and_summary(recorded_run):
    out, stdout = recorded_run
    for name in (
        "h_min.png",
        "spectrum.png",
        "waterfall.png",
        "orbit.png",
        "contact_force.png",
        "meters.png",
        "alarms.png",
        "report.html",
    ):
        assert (out / name).is_file() and (out / name).stat().st_size > 1000, name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exit_codes"] == {"recorder": 0, "monitor": 0, "simulator": 0}
    assert summary["h_min_over_sigma_min"] < 3.0 and summary["contact_force_max_N"] > 50.0
    levels = [e["level"] for e in summary["alarm_events"]]
    assert "ERROR" in levels and [e["level"] for e in summary["live_alarm_events"]] == levels
    assert "report:" in stdout and "ERROR" in (out / "report.html").read_text()
    # the live monitor was stopped once it had analysed the last block recorded
    assert summary["monitor_data_time_s"] == pytest.approx(summary["data_time_span_s"][1], abs=1e-5)


def test_ctrl_c_stops_seal_rig_run_cleanly_and_keeps_the_record(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            str(BIN / "seal-rig"),
            "run",
            "set1_light_contact",
            "--duration",
            "600",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # Ctrl-C once the bag holds 1.5 s of rig time (150 blocks) in completed splits
        wait_until(lambda: bag_count(out / "bag", "/seal/tilt") >= 150, 180, "1.5 s in the bag")
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stdout + stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop_reason"] == "interrupted (Ctrl-C)" and 1.0 < summary["rig_time_s"] < 600
    assert summary["exit_codes"] == {"recorder": 0, "monitor": 0, "simulator": 0}
    assert (out / "report.html").is_file()
    run = read_bag(out / "bag")
    assert run.series("tilt")[1][-1, 0] >= summary["rig_time_s"] - 0.05  # nothing lost at the stop


def _same_events(a: list[dict], b: list[dict], tol_s: float = 0.0101) -> None:
    assert [e["level"] for e in a] == [e["level"] for e in b], (a, b)
    for x, y in zip(a, b, strict=True):
        assert abs(x["data_time_s"] - y["data_time_s"]) <= tol_s, (x, y)


def test_analyze_of_the_bag_reports_the_live_monitors_events(recorded_run, tmp_path):
    out, _ = recorded_run
    proc = subprocess.run(
        [str(BIN / "seal-rig"), "analyze", str(out / "bag"), "--out", str(tmp_path / "an")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    offline = json.loads((tmp_path / "an" / "summary.json").read_text())["alarm_events"]
    live = live_alarm_events(read_bag(out / "bag"))
    assert len(live) >= 2
    _same_events(offline, live)
    assert (tmp_path / "an" / "report.html").is_file()
    # values as ROS users type them: 9e-7 is a number (YAML 1.1 would read a string)
    proc = subprocess.run(
        [
            str(BIN / "seal-rig"),
            "analyze",
            str(out / "bag"),
            "--out",
            str(tmp_path / "an2"),
            "--set",
            "surface_sigma=9e-7",
            "--set",
            "film_margin.alert=4",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    again = json.loads((tmp_path / "an2" / "summary.json").read_text())
    assert again["monitor_settings"]["surface_sigma"] == 9e-7


def test_play_into_a_live_monitor_reproduces_the_events(recorded_run, ros_env, tmp_path):
    out, _ = recorded_run
    live = live_alarm_events(read_bag(out / "bag"))
    with Listener() as L:
        alarms = L.subscribe(DiagnosticStatus, "seal/contact_alarm", ALARM_SUB_QOS)
        mon_args = ["--params-file", str(CONFIG / "monitor.yaml"), "-p", "surface_sigma:=9e-07"]
        with NodeProcess("monitor", mon_args, ros_env, tmp_path / "mon.log"):
            # the monitor's alarm publisher is matched with us before any data flows
            L.wait_for(lambda: len(alarms) > 0, timeout=60, what="the monitor's first status")
            proc = subprocess.run(
                [str(BIN / "seal-rig"), "play", str(out / "bag"), "--rate", "2"],
                env=ros_env,
                capture_output=True,
                text=True,
                timeout=300,
            )
            assert proc.returncode == 0, proc.stdout + proc.stderr
            # the monitor has analysed the replay to its last frame
            t_last = float(read_bag(out / "bag").series("tilt")[1][-1, 0])
            L.wait_for(
                lambda: _data_time(alarms[-1][1]) >= t_last - 0.011,
                timeout=30,
                what="the monitor's status at the end of the replay",
            )
        with L.lock:
            msgs = [m for _, m in alarms]

    class _Run:
        alarms: ClassVar[list[dict]] = [
            {
                "level": int(m.level if isinstance(m.level, int) else m.level[0]),
                "message": m.message,
                "values": {kv.key: kv.value for kv in m.values},
            }
            for m in msgs
        ]

    replayed = live_alarm_events(_Run)
    _same_events(replayed, live)


def test_launch_file_names_installed_executables_and_config_files():
    """launch / launch_ros are not on these machines.

    Load the file against stand-ins that record the calls.
    """
    recorded = []

    def module(name, **attrs):
        m = types.ModuleType(name)
        m.__dict__.update(attrs)
        return m

    class Action:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs
            recorded.append(self)

    from seal_sim_pkg.app.launch_setup import ARGUMENTS

    class LaunchConfiguration:
        values: ClassVar[dict[str, str]] = {
            **{name: default for name, (default, _) in ARGUMENTS.items()},
            "config": "set1_light_contact",
            "record": "true",
            "bag": "b",
        }

        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return self.values[self.name]

    fakes = {
        "launch": module("launch", LaunchDescription=lambda actions: actions),
        "launch.actions": module(
            "launch.actions", DeclareLaunchArgument=Action, OpaqueFunction=Action, LogInfo=Action
        ),
        "launch.substitutions": module(
            "launch.substitutions", LaunchConfiguration=LaunchConfiguration
        ),
        "launch_ros": module("launch_ros"),
        "launch_ros.actions": module("launch_ros.actions", Node=Action),
        "ament_index_python": module("ament_index_python"),
        "ament_index_python.packages": module(
            "ament_index_python.packages", get_package_share_directory=lambda pkg: str(REPO)
        ),
    }
    saved = {k: sys.modules.get(k) for k in fakes}
    sys.modules.update(fakes)
    try:
        ns: dict = {}
        src = (REPO / "launch" / "seal_rig.launch.py").read_text()
        exec(compile(src, "seal_rig.launch.py", "exec"), ns)
        actions = ns["generate_launch_description"]()
        opaque = next(a for a in actions if "function" in a.kwargs)
        nodes = opaque.kwargs["function"](None)
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v
    import re

    setup = (REPO / "setup.py").read_text()
    scripts = set(re.findall(r'"(\w+) = [\w.]+:\w+"', setup))
    assert (
        {n.kwargs["executable"] for n in nodes} == {"simulator", "monitor", "recorder"} <= scripts
    )
    for n in nodes:
        assert n.kwargs["package"] == "seal_rig"
        for p in n.kwargs.get("parameters", []):
            if isinstance(p, str):
                assert Path(p).is_file(), p
    assert "launch/*.launch." in setup


def test_a_damaged_bag_is_salvaged_split_by_split(recorded_run, tmp_path):
    """One split truncated, one emptied: analyze and play read the intact ones and name the
    damaged ones with the recording time they covered."""
    out, _ = recorded_run
    bag = tmp_path / "bag"
    shutil.copytree(out / "bag", bag)
    splits = sorted(bag.glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1]))

    def tilt_blocks(split: Path) -> int:
        from rosbags.rosbag2 import Reader

        with Reader(split) as r:
            return sum(c.msgcount for c in r.connections if c.topic == "/seal/tilt")

    # the last splits with blocks in them (those after the simulator's stop hold none)
    splits = [f for f in splits if tilt_blocks(f)]
    assert len(splits) >= 3, splits
    truncated, emptied = splits[-2], splits[-1]
    truncated.write_bytes(truncated.read_bytes()[: truncated.stat().st_size // 2])
    emptied.write_bytes(b"")
    r = subprocess.run(
        [str(BIN / "seal-rig"), "analyze", str(bag), "--out", str(tmp_path / "an")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    for f in (truncated, emptied):
        assert f.name in r.stderr and "s of recording from" in r.stderr, r.stderr
    summary = json.loads((tmp_path / "an" / "summary.json").read_text())
    assert len(summary["bag"]["damaged"]) == 2 and summary["samples"] > 0
    whole = read_bag(out / "bag")
    salvaged = read_bag(bag)
    assert 0 < len(salvaged.order) < len(whole.order)
    # play: the bogus topic is refused by name, listing what the bag holds; nothing is published
    r = subprocess.run(
        [str(BIN / "seal-rig"), "play", str(bag), "--topics", "/bogus"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "/bogus" in r.stderr and "/seal/tilt" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def test_seal_rig_run_refuses_a_domain_in_use(tmp_path):
    from seal_sim_pkg.testing import claim_domain

    with claim_domain() as held:
        r = subprocess.run(
            [
                str(BIN / "seal-rig"),
                "run",
                "set1_light_contact",
                "--duration",
                "1",
                "--domain",
                str(held.domain_id),
                "--out",
                str(tmp_path / "run"),
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert r.returncode == 2 and f"ROS domain {held.domain_id} is in use" in r.stderr, r.stderr
