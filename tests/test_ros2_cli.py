"""The rig under the real ROS 2 command line: ros2 run / launch / topic / param / service / node.

A colcon build of this tree (once per session) gives the install ``ros2 run`` needs; every test
runs the real ``ros2`` and ``launch_test`` executables as subprocesses on a private ROS domain
(tests/ros2_harness.py). Covered:

* every ``ros2 ...`` command the README and docs/ show, run as written (``DOCUMENTED``);
* clean stops with the real ``ros2 launch`` under every signal a user or a script sends:
  Ctrl-C, ``timeout -s INT``, repeated SIGINTs during the shutdown, SIGTERM (launch's
  escalation, systemd, ``docker stop``): every node exits 0 within 5 s without a traceback, and
  the recorder's bag lists every split and lost at most the last 0.5 s;
* the launch file's arguments (``--show-args``, the XML variant in step), two rigs in namespaces
  on one domain, a scenario played with sim time and recorded;
* the launch_testing example of docs/alarm_testing.md, run with ``launch_test``;
* a fresh install (colcon, pip) ships the compiled kernels: its first start compiles nothing.

Without the ROS 2 command line the tests that need it skip, saying so; with CI=true they fail.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml
from ros2_harness import (
    IN_CI,
    Install,
    Job,
    Shell,
    colcon_install,
    launch_exit_codes,
    logged_exit_codes,
    node_processes,
    reaped,
    require_tools,
    tool,
    tools_env,
    wait_exits,
)

from seal_sim_pkg.app.launch_setup import ARGUMENTS

from conftest import REPO

#: what a node may take to stop after the first signal (s)
STOP_WITHIN_S = 5.0
#: what a clean stop of the recorder may lose at the end of the run (s of data time)
MAX_LOST_S = 0.5
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]

# ---------------------------------------------------------------------- the documented commands
RUN_SIM = "ros2 run seal_rig simulator --ros-args --params-file config/set2_heavy_contact.yaml"
RUN_MON = (
    "ros2 run seal_rig monitor --ros-args --params-file config/monitor.yaml "
    "--params-file config/set2_heavy_contact.yaml"
)
RUN_REC = "ros2 run seal_rig recorder --ros-args -p bag_path:=runs/x/bag"
RUN_DUMPED = "ros2 run seal_rig simulator --ros-args --params-file simulator_params.yaml"
NODE_LIST = "ros2 node list"
NODE_INFO = "ros2 node info /monitor"
TOPIC_LIST = "ros2 topic list"
TOPIC_HZ = "ros2 topic hz /seal/tilt"
ECHO_ALARM = "ros2 topic echo /seal/contact_alarm --once"
PARAM_GET = "ros2 param get /simulator shaft_speed"
PARAM_SET = "ros2 param set /simulator shaft_speed 1500"
PARAM_STOP = "ros2 param set /simulator shaft_speed 0.0"
PARAM_SET_MONITOR = "ros2 param set /monitor film_margin.alert 3.5"
PARAM_DUMP = "ros2 param dump /simulator > simulator_params.yaml"
PAUSE = 'ros2 service call /seal/pause std_srvs/srv/SetBool "{data: true}"'
RESUME = 'ros2 service call /seal/pause std_srvs/srv/SetBool "{data: false}"'
INJECT = "ros2 service call /seal/inject_fault std_srvs/srv/Trigger"
RESET = "ros2 service call /seal/reset std_srvs/srv/Trigger"
ALARM_RESET = "ros2 service call /seal/alarm_reset std_srvs/srv/Trigger"
SHOW_ARGS = "ros2 launch seal_rig seal_rig.launch.py --show-args"
SHOW_ARGS_XML = "ros2 launch seal_rig seal_rig.launch.xml --show-args"
LAUNCH = "ros2 launch seal_rig seal_rig.launch.py config:=set2_heavy_contact"
LAUNCH_RECORD = (
    "ros2 launch seal_rig seal_rig.launch.py config:=set2_heavy_contact record:=true "
    "bag:=runs/heavy_bag"
)
LAUNCH_TIMEOUT = (
    "timeout -s INT 30 ros2 launch seal_rig seal_rig.launch.py config:=set2_heavy_contact "
    "record:=true bag:=runs/ci_bag"
)
LAUNCH_RIG1 = "ros2 launch seal_rig seal_rig.launch.py namespace:=rig1 config:=set1_light_contact"
LAUNCH_RIG2 = "ros2 launch seal_rig seal_rig.launch.py namespace:=rig2 scenario:=heavy_contact"
ECHO_RIG2 = "ros2 topic echo /rig2/seal/contact_alarm --once"
LAUNCH_SCENARIO_XML = (
    "ros2 launch seal_rig seal_rig.launch.xml scenario:=pressure_step_contact "
    "use_sim_time:=true record:=true bag:=runs/pressure_step_bag"
)
LAUNCH_TEST = "launch_test tests/launch/test_trip_bridge_launch.py"

#: every ros2 command README.md and docs/ show (as written there), each run by a test here
DOCUMENTED = {
    RUN_SIM,
    RUN_MON,
    RUN_REC,
    RUN_DUMPED,
    NODE_LIST,
    NODE_INFO,
    TOPIC_LIST,
    TOPIC_HZ,
    ECHO_ALARM,
    PARAM_GET,
    PARAM_SET,
    PARAM_STOP,
    PARAM_SET_MONITOR,
    PARAM_DUMP,
    PAUSE,
    RESUME,
    INJECT,
    RESET,
    ALARM_RESET,
    SHOW_ARGS,
    SHOW_ARGS_XML,
    LAUNCH,
    LAUNCH_RECORD,
    LAUNCH_TIMEOUT,
    LAUNCH_RIG1,
    LAUNCH_RIG2,
    ECHO_RIG2,
    LAUNCH_SCENARIO_XML,
    LAUNCH_TEST,
}
#: verbs named in prose, not commands
VERBS_NAMED = {"ros2 param set", "ros2 param get", "ros2 topic echo", "ros2 service call"}
#: ros2 verbs the docs name but that this machine cannot run, and why
NOT_HERE = {
    "ros2 bag": "rosbag2 is C++ (no wheel); bags are written and read with rosbags "
    "(tests/test_recording.py), and rosbag2 reads the same MCAP files",
    # other projects' tools, named in docs/viewing.md as ways to look at the trends; neither is
    # on PyPI. The topics they read are checked by tests/test_trend_topics.py
    "foxglove_bridge": "Foxglove's bridge is a C++ ROS package (no wheel)",
    "rqt_plot": "rqt is not in the ROS wheels on PyPI",
}


def documented_commands() -> dict[str, str]:
    """``ros2 ...`` / ``launch_test ...`` commands in README.md and docs/: command -> file."""
    found: dict[str, str] = {}
    for path in DOCS:
        text = path.read_text()
        candidates = re.findall(r"`([^`\n]+)`", text)
        for lang, block in re.findall(r"```(\w*)\n(.*?)```", text, re.S):
            if lang in ("", "sh", "bash", "console"):
                candidates += block.splitlines()
        for c in candidates:
            c = re.sub(r"\s+#.*$", "", c).strip()
            words = c.split()
            if "ros2" not in words[:5] and not c.startswith("launch_test "):
                continue
            i = words.index("ros2") if "ros2" in words else -1  # launch_test FILE: 2 words
            if len(words) - i < 3 or "..." in c or c in VERBS_NAMED:
                continue  # a verb named in prose (`ros2 run`), an elided command
            if any(verb in c for verb in NOT_HERE):
                continue
            found.setdefault(c, path.name)
    return found


@pytest.mark.unit
def test_every_documented_ros2_command_is_run_here():
    docs = documented_commands()
    missing = {c: where for c, where in docs.items() if c not in DOCUMENTED}
    assert not missing, f"documented but run by no test: {missing}"
    assert RUN_SIM in docs and LAUNCH_TIMEOUT in docs and LAUNCH_TEST in docs


@pytest.mark.unit
def test_the_launch_testing_example_is_the_documented_one():
    doc = (REPO / "docs" / "alarm_testing.md").read_text()
    block = re.search(
        r"<!-- launch_test: (\S+) -->\s*```python\n(.*?)```", doc, re.S
    )  # the launch_testing example, as docs/alarm_testing.md shows it
    assert block and block.group(1) == "tests/launch/test_trip_bridge_launch.py"
    assert block.group(2) == (REPO / block.group(1)).read_text()
    examples = dict(re.findall(r"<!-- example: (\S+) -->\s*```python\n(.*?)```", doc, re.S))
    assert examples["trip_bridge.py"] == (REPO / "tests/launch/trip_bridge.py").read_text()


@pytest.mark.unit
def test_the_xml_launch_declares_the_python_launch_arguments():
    root = ET.parse(REPO / "launch" / "seal_rig.launch.xml").getroot()
    declared = {
        a.get("name"): (a.get("default"), a.get("description")) for a in root.findall("arg")
    }
    (include,) = root.findall("include")
    passed = {a.get("name"): a.get("value") for a in include.findall("arg")}
    assert declared == ARGUMENTS
    assert passed == {name: f"$(var {name})" for name in ARGUMENTS}
    assert include.get("file").endswith("/launch/seal_rig.launch.py")


# ---------------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def install(tmp_path_factory) -> Install:
    """This tree built by colcon into a temporary workspace, once per session."""
    if tool("colcon") is None:
        reason = "colcon is not installed (requirements-dev.txt: colcon-common-extensions)"
        if IN_CI:
            pytest.fail(reason)
        pytest.skip(reason)
    return colcon_install(tmp_path_factory.mktemp("colcon"))


@pytest.fixture
def sh(install, ros_env, tmp_path):
    """A shell on the test's private domain, in a folder where config/ is the package's."""
    require_tools("ros2", "launch_test")
    shell = Shell(install, ros_env, tmp_path)
    yield shell
    shell.close()


# ---------------------------------------------------------------------- checks
def assert_clean_log(text: str, what: str) -> None:
    for bad in ("Traceback", "KeyboardInterrupt", "process has died", "failed to terminate"):
        assert bad not in text, f"{what}: {bad!r} in the output:\n{text[-5000:]}"


def truth_end(msg) -> float:
    return float({kv.key: kv.value for kv in msg.values}["t_end_s"])


def bag_truth_end(bag: Path) -> float:
    """Data time of the last ground-truth block in a bag."""
    from rosbags.typesys import Stores, get_typestore

    from seal_sim_pkg.interface.bags import open_bag

    ts = get_typestore(Stores.ROS2_JAZZY)
    last = -math.inf
    with open_bag(bag) as b:
        assert not b.damaged, b.damage_report()
        topic = next(t for t in b.topics if t.endswith("/seal/truth"))
        for _, msgtype, _, raw in b.messages([topic]):
            last = max(last, truth_end(ts.deserialize_cdr(raw, msgtype)))
    return last


def assert_bag_closed(bag: Path, published_until: float | None) -> None:
    """The bag's metadata lists every split on disk; at most MAX_LOST_S lost at the end."""
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = meta["relative_file_paths"]
    assert listed and sorted(listed) == sorted(p.name for p in bag.glob("*.mcap")), listed
    assert [f["path"] for f in meta["files"]] == listed
    leftovers = [p.name for p in bag.iterdir() if p.name.startswith(".")]
    assert not leftovers, leftovers  # no split or metadata half written
    recorded = bag_truth_end(bag)
    if published_until is not None:
        assert recorded >= published_until - MAX_LOST_S, (recorded, published_until)


class TruthWatch:
    """The ground truth as this process hears it: how far the simulator published."""

    def __init__(self, topic: str = "seal/truth") -> None:
        from diagnostic_msgs.msg import DiagnosticStatus

        from seal_sim_pkg.ros.qos import truth_qos
        from seal_sim_pkg.testing import Listener

        self.listener = Listener("cli_test_truth")
        self.box = self.listener.subscribe(DiagnosticStatus, topic, truth_qos(), truth_end)

    def last(self) -> float | None:
        with self.listener.lock:
            return max((t for _, t in self.box), default=None)

    def close(self) -> None:
        self.listener.close()


# ---------------------------------------------------------------------- ros2 run and friends
def node_info(text: str) -> dict[str, set[str]]:
    """``ros2 node info`` output: section -> {"name: type", ...}."""
    out: dict[str, set[str]] = {}
    section = None
    for line in text.splitlines():
        if line.startswith("    ") and section is not None:
            out[section].add(line.strip())
        elif line.startswith("  ") and line.strip().endswith(":"):
            section = line.strip()[:-1]
            out[section] = set()
    return out


def documented_node_info() -> dict[str, set[str]]:
    text = (REPO / "docs" / "ros2.md").read_text()
    block = re.search(r"<!-- ros2 node info /monitor -->\s*```\n(.*?)```", text, re.S)
    assert block, "docs/ros2.md holds no ros2 node info /monitor block"
    return node_info(block.group(1))


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.timing  # ros2 topic hz: 100 blocks/s at the pace the simulator keeps
def test_ros2_run_and_the_documented_inspection_commands(sh):
    rec = sh.start(RUN_REC, "recorder")
    mon = sh.start(RUN_MON, "monitor")
    sim = sh.start(RUN_SIM, "simulator")
    sim.wait_for("streaming", 120)
    mon.wait_for("monitoring", 60)
    rec.wait_for("recording /seal/tilt", 60)

    nodes = {"/simulator", "/monitor", "/recorder"}
    res = sh.run(NODE_LIST, until=lambda r: nodes <= set(r.stdout.split()))
    assert nodes <= set(res.stdout.split()), res

    res = sh.run(NODE_INFO, until=lambda r: "/seal/alarm_reset" in r.stdout)
    assert node_info(res.stdout) == documented_node_info(), res.stdout

    listed = {
        *("/seal/tilt", "/seal/film_thickness", "/seal/contact_force", "/seal/meters"),
        *("/seal/contact_alarm", "/seal/spectrum", "/seal/truth", "/diagnostics"),
    }
    # the CLI's daemon discovers the three nodes' topics one after another: asked again until
    # it has them all (or the harness's timeout)
    res = sh.run(TOPIC_LIST, until=lambda r: listed <= set(r.stdout.split()))
    assert listed <= set(res.stdout.split()), res.stdout

    res = sh.run(ECHO_ALARM, timeout=60, until=lambda r: "data_time_s" in r.stdout)
    assert "name: 'seal_rig monitor: contact'" in res.stdout, res
    assert 'level: "\\x02"' in res.stdout  # ERROR: heavy contact

    sim_log_before = len(sim.log())
    hz = sh.start(TOPIC_HZ, "topic_hz")
    hz.wait_for("average rate", 60)
    time.sleep(4.0)
    hz.ctrl_c()
    hz.wait(15)  # (ros2cli's own exit code after a Ctrl-C: 2 for topic hz)
    assert "Traceback" not in hz.log(), hz.log()
    rate = [float(x) for x in re.findall(r"average rate: ([0-9.]+)", hz.log())][-1]
    # 100 blocks/s paced to wall time; a simulator that says it cannot keep up (a loaded
    # machine) streams its blocks at the pace it says it achieves
    behind = re.findall(r"achieved x([0-9.]+) of the requested x1", sim.log()[sim_log_before:])
    pace = min(1.0, float(behind[-1])) if behind else 1.0
    assert 0.8 * 100 * pace <= rate <= 1.2 * 100.0, (rate, behind, hz.log())

    assert "Double value is: 2000.0" in sh.run(PARAM_GET).stdout
    res = sh.run(PARAM_STOP, until=lambda r: "Set parameter successful" in r.stdout)
    assert "Set parameter successful" in res.stdout, res
    res = sh.run(PARAM_SET, until=lambda r: "Set parameter successful" in r.stdout)
    assert "Set parameter successful" in res.stdout, res
    assert "Double value is: 1500.0" in sh.run(PARAM_GET).stdout
    res = sh.run(PARAM_SET_MONITOR, until=lambda r: "Set parameter successful" in r.stdout)
    assert "Set parameter successful" in res.stdout, res

    res = sh.run(PAUSE)
    assert "success=True" in res.stdout and "paused at node time" in res.stdout, res
    res = sh.run(RESUME)
    assert "success=True" in res.stdout and "running at node time" in res.stdout, res
    res = sh.run(ALARM_RESET)
    assert "std_srvs.srv.Trigger_Response(success=" in res.stdout, res
    res = sh.run(INJECT)
    assert "success=True" in res.stdout and "model input poisoned" in res.stdout, res
    sim.wait_for("stream stopped", 30)
    res = sh.run(RESET)
    assert "success=True" in res.stdout and "restarted from the initial state" in res.stdout, res

    dump = sh.cwd / "simulator_params.yaml"
    sh.run(PARAM_DUMP, until=lambda r: r.returncode == 0 and "shaft_speed" in dump.read_text())
    dumped = yaml.safe_load((sh.cwd / "simulator_params.yaml").read_text())
    assert dumped["/simulator"]["ros__parameters"]["shaft_speed"] == 1500.0

    # a terminal's Ctrl-C of each `ros2 run`: the node exits 0, no traceback, the bag is closed
    for job in (sim, mon, rec):
        job.ctrl_c()
        assert job.wait(STOP_WITHIN_S + 10) == 0, job.log()
        assert_clean_log(job.log(), job.cmd)
        assert re.search(r"stopped \(SIGINT\) in [0-9.]+ s, exit code 0", job.log()), job.log()
    # (stopped one after the other, by hand: what the simulator published after the recorder's
    # stop is not the recorder's to keep; the launch tests check the loss at a common stop)
    assert_bag_closed(sh.cwd / "runs" / "x" / "bag", None)

    # the dumped parameters are accepted back by --params-file
    again = sh.start(RUN_DUMPED, "simulator_again")
    again.wait_for("streaming", 120)
    assert "Double value is: 1500.0" in sh.run(PARAM_GET).stdout
    assert "ignoring parameter" not in again.log(), again.log()
    again.ctrl_c()
    assert again.wait(STOP_WITHIN_S + 10) == 0, again.log()
    assert_clean_log(again.log(), RUN_DUMPED)


# ---------------------------------------------------------------------- ros2 launch
@pytest.mark.ros
@pytest.mark.parametrize("cmd", [SHOW_ARGS, SHOW_ARGS_XML])
def test_show_args_documents_every_argument(sh, cmd):
    res = sh.run(cmd)
    assert res.returncode == 0, res
    text = " ".join(res.stdout.split())
    for name, (default, description) in ARGUMENTS.items():
        assert f"'{name}':" in text, (name, res.stdout)
        assert " ".join(description.split()) in text, (name, res.stdout)
        if default:
            assert f"(default: '{default}')" in text, (name, res.stdout)


#: signal plans: (seconds after the first signal, target, signal); targets: "launch" (the
#: ros2 launch process), "group" (its process group: a terminal's Ctrl-C), "nodes" (each node)
PLANS = {
    "ctrl-c": [(0.0, "group", signal.SIGINT)],  # (without the recorder: LAUNCH)
    "ctrl-c three times": [
        (0.0, "group", signal.SIGINT),
        (0.3, "group", signal.SIGINT),
        (1.2, "group", signal.SIGINT),
    ],
    # what `timeout -s INT` does (launch, then its group), then SIGINTs at moments of the
    # nodes' shutdown: the drain, the last split, destroy_node, the context
    "timeout -s INT, then SIGINTs during the shutdown": [
        (0.0, "launch", signal.SIGINT),
        (0.0, "group", signal.SIGINT),
        (0.05, "nodes", signal.SIGINT),
        (0.15, "nodes", signal.SIGINT),
        (0.4, "nodes", signal.SIGINT),
        (0.8, "nodes", signal.SIGINT),
        (1.5, "nodes", signal.SIGINT),
    ],
    # SIGINTs to launch itself, one every 2 ms for 1 s: Python's KeyboardInterrupt, raised by
    # each, could strike inside launch's asyncio loop and leave launch waiting for good after
    # its nodes had ended (a lost wakeup: 16 of 20 launches of three `sleep` hung so)
    "a SIGINT to launch every 2 ms for 1 s": [
        (i * 0.002, "launch", signal.SIGINT) for i in range(500)
    ],
    # launch escalating to SIGTERM while the nodes stop
    "SIGINT, then SIGTERM": [(0.0, "group", signal.SIGINT), (0.2, "nodes", signal.SIGTERM)],
    # systemd's stop: SIGTERM to every process (launch itself cancels and leaves them)
    "SIGTERM to every process": [(0.0, "group", signal.SIGTERM)],
    # docker stop without an init: SIGTERM to launch alone, which dies without stopping them
    "SIGTERM to launch alone": [(0.0, "launch", signal.SIGTERM)],
}


def _send(job: Job, nodes: dict[str, int], target: str, sig: int) -> None:
    if target == "group":
        job.signal_group(sig)
    elif target == "launch":
        job.proc.send_signal(sig)
    else:
        for pid in nodes.values():
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, sig)


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.timing  # every node stopped within STOP_WITHIN_S
@pytest.mark.parametrize("plan", list(PLANS))
def test_ros2_launch_stops_cleanly(sh, plan):
    steps = PLANS[plan]
    cmd = LAUNCH if plan == "ctrl-c" else LAUNCH_RECORD
    expected = {"simulator", "monitor"} | ({"recorder"} if cmd == LAUNCH_RECORD else set())
    watch = TruthWatch()
    try:
        with reaped():  # nodes whose launcher dies become ours: their exit codes stay readable
            job = sh.start(cmd, "launch")
            job.wait_for("matched on every stream: starting", 180)
            nodes = node_processes(job.proc.pid)
            assert set(nodes) == expected, (nodes, job.log())
            time.sleep(2.0)  # a few splits recorded
            t0 = time.monotonic()
            for at, target, sig in steps:
                time.sleep(max(0.0, t0 + at - time.monotonic()))
                _send(job, nodes, target, sig)
            exits = wait_exits(nodes, STOP_WITHIN_S + 10)
            launch_code = job.wait(30)
        published_until = watch.last()
    finally:
        watch.close()
    log = job.log()
    codes = {n: c for n, (c, _) in exits.items()}
    if any(c is None for c in codes.values()):  # launch reaped them: it says how they ended,
        reported = launch_exit_codes(log, nodes)
        logged = logged_exit_codes(sh.cwd / "ros_log", nodes)  # or, when it died, their logs
        codes = {
            n: c if c is not None else reported[n] if reported[n] is not None else logged[n]
            for n, c in codes.items()
        }
    assert codes == dict.fromkeys(expected, 0), (codes, log[-5000:])
    took = {n: round(t - t0, 2) for n, (_, t) in exits.items()}
    assert max(took.values()) <= STOP_WITHIN_S, (took, log[-3000:])
    assert_clean_log(log, f"{cmd} ({plan})")
    if not any(sig == signal.SIGTERM and target in ("group", "launch") for _, target, sig in steps):
        # launch outlived its nodes (on SIGTERM it leaves them, and their output with it)
        bursts = sum(
            sig == signal.SIGINT and target in ("group", "launch") for _, target, sig in steps
        )
        if launch_code == 0:  # launch saw every process finish cleanly
            assert log.count("process has finished cleanly") == len(expected), log[-3000:]
            for name in nodes:
                assert re.search(
                    rf"\[{name}\]: stopped \(SIG[A-Z]+\) in [0-9.]+ s, exit code 0", log
                )
        else:
            # several SIGINTs to launch itself: it ends by its own rules (launch's behaviour,
            # not the nodes', whose exits are asserted above from their own codes): -2, a
            # SIGINT found it past its run loop, its handlers gone; 2, ros2cli's code for a
            # KeyboardInterrupt that escaped launch's loop, its nodes' output lost with it
            assert bursts > 1 and launch_code in (signal.SIGINT, -signal.SIGINT), (
                launch_code,
                log[-3000:],
            )
            logged = logged_exit_codes(sh.cwd / "ros_log", nodes)  # the nodes' own log files
            assert logged == dict.fromkeys(expected, 0), logged
    if cmd == LAUNCH_RECORD:
        assert_bag_closed(sh.cwd / "runs" / "heavy_bag", published_until)


@pytest.mark.ros
@pytest.mark.slow
def test_timeout_s_int_of_ros2_launch(sh):
    """The CI script's way of recording a fixed-length run, as written (its signals, emulated
    at chosen moments, are the plans of test_ros2_launch_stops_cleanly)."""
    watch = TruthWatch()
    try:
        res = sh.run(LAUNCH_TIMEOUT, timeout=120, patience=0)
        published_until = watch.last()
    finally:
        watch.close()
    log = res.stdout + res.stderr
    assert res.returncode == 124, log[-3000:]  # timeout's own code: it stopped the run
    assert_clean_log(log, LAUNCH_TIMEOUT)
    assert log.count("process has finished cleanly") == 3, log[-3000:]
    if "matched on every stream: starting" in log:
        assert_bag_closed(sh.cwd / "runs" / "ci_bag", published_until)
    else:  # a loaded machine: 30 s were not enough to start; stopped in start-up, cleanly
        assert "during start-up: stopped" in log, log[-3000:]


@pytest.mark.ros
@pytest.mark.slow
def test_two_namespaced_rigs_on_one_domain(sh):
    rig1 = sh.start(LAUNCH_RIG1, "rig1")
    rig2 = sh.start(LAUNCH_RIG2, "rig2")
    for rig in (rig1, rig2):
        rig.wait_for("matched on every stream: starting", 180)
    res = sh.run(NODE_LIST, until=lambda r: len(r.stdout.split()) >= 4)
    assert set(res.stdout.split()) == {
        "/rig1/simulator",
        "/rig1/monitor",
        "/rig2/simulator",
        "/rig2/monitor",
    }, res
    wanted = {
        f"{ns}/{t}"
        for ns in ("/rig1", "/rig2")
        for t in ("seal/tilt", "seal/contact_alarm", "seal/truth", "diagnostics")
    }
    res = sh.run(TOPIC_LIST, until=lambda r: wanted <= set(r.stdout.split()))
    topics = set(res.stdout.split())
    assert wanted <= topics, (wanted - topics, topics)
    assert "/seal/tilt" not in topics and "/diagnostics" not in topics, topics
    res = sh.run(ECHO_RIG2, until=lambda r: "data_time_s" in r.stdout)
    assert 'level: "\\x02"' in res.stdout and "9e-07" in res.stdout, res.stdout  # set 2
    assert "key: seal_mismatch\n  value: ''" in res.stdout, res.stdout
    res = sh.run(
        "ros2 topic echo /rig1/seal/contact_alarm --once", until=lambda r: "data_time_s" in r.stdout
    )
    # set 1's sigma, and no mismatch: each monitor hears its own rig, its own simulator's report
    assert "7e-07" in res.stdout and "key: seal_mismatch\n  value: ''" in res.stdout, res.stdout
    res = sh.run(
        "ros2 topic echo /rig1/diagnostics --once", until=lambda r: "surface_sigma_m" in r.stdout
    )
    assert "7e-07" in res.stdout and "9e-07" not in res.stdout, res.stdout
    for rig in (rig1, rig2):
        assert "differ from the seal's" not in rig.log(), rig.log()[-3000:]
    for rig in (rig1, rig2):
        rig.ctrl_c()
    for rig in (rig1, rig2):
        assert rig.wait(STOP_WITHIN_S + 10) == 0, rig.log()[-3000:]
        assert_clean_log(rig.log(), rig.cmd)
        assert rig.log().count("process has finished cleanly") == 2


@pytest.mark.ros
@pytest.mark.slow
def test_a_scenario_launched_from_xml_with_sim_time_and_recorded(sh):
    from rosbags.typesys import Stores, get_typestore

    from seal_sim_pkg.interface.bags import open_bag

    job = sh.start(LAUNCH_SCENARIO_XML, "launch")
    job.wait_for("end_time 5 s reached", 240)
    bag_dir = sh.cwd / "runs" / "pressure_step_bag"
    deadline = time.monotonic() + 120
    while True:  # the recorder has the scenario's whole data time (it lags on a loaded machine)
        with contextlib.suppress(Exception):  # (a split being written meanwhile)
            if bag_truth_end(bag_dir) >= 5.0 - 0.02:
                break
        assert time.monotonic() < deadline, "the bag never held the scenario's data time"
        time.sleep(1.0)
    job.ctrl_c()
    assert job.wait(STOP_WITHIN_S + 10) == 0, job.log()[-3000:]
    log = job.log()
    assert_clean_log(log, LAUNCH_SCENARIO_XML)
    assert "scenario pressure_step_contact: set1_no_contact, 5 s of rig time at x4" in log, log
    ts = get_typestore(Stores.ROS2_JAZZY)
    steps, stamps = [], []
    with open_bag(bag_dir) as bag:
        for _, msgtype, stamp, raw in bag.messages(["/seal/truth"]):
            v = {kv.key: kv.value for kv in ts.deserialize_cdr(raw, msgtype).values}
            steps.append((float(v["t_start_s"]), v["scenario_step"], v["contact"]))
            stamps.append(stamp)
    names = [s for _, s, _ in steps]
    assert names[0] == "start" and len(set(names)) == 2, sorted(set(names))  # the timeline's step
    t_step = next(t for t, s, _ in steps if s != "start")
    assert any(c == "true" for t, _, c in steps if t > t_step)  # the pressure step's contact
    assert steps[-1][0] >= 5.0 - 0.02  # the scenario's whole data time
    # use_sim_time: the recorder stamps on the simulator's clock (data time), not wall time
    assert max(stamps) < 60e9, max(stamps)


@pytest.mark.ros
@pytest.mark.slow
def test_the_launch_testing_example_runs_with_launch_test(sh):
    (sh.cwd / "tests").symlink_to(REPO / "tests")
    res = sh.run(LAUNCH_TEST, timeout=600, patience=0)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-5000:]
    assert "test_trips_within_revolutions_of_the_contact" in out and "OK" in out
    assert "test_every_process_exited_cleanly" in out, out[-3000:]
    assert_clean_log(out, LAUNCH_TEST)


# ---------------------------------------------------------------------- first start
PROBE = (
    "import sys\n"
    "from seal_sim_pkg.core import kernels, precompile\n"
    "precompile.precompile()\n"
    "print(kernels.__file__)\n"
    "print(sum(len(getattr(kernels, n).stats.cache_misses) for n in precompile.precompile()))\n"
)


def _first_start_compiles(env: dict[str, str], cwd: Path) -> tuple[str, int]:
    env = {k: v for k, v in env.items() if k != "NUMBA_CACHE_DIR"}
    res = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, cwd=cwd, capture_output=True, text=True, timeout=600
    )
    assert res.returncode == 0, res.stderr
    path, misses = res.stdout.split()
    return path, int(misses)


@pytest.mark.unit
@pytest.mark.slow
def test_a_colcon_install_ships_its_compiled_kernels(install, tmp_path):
    cache = install.site_packages / "seal_sim_pkg" / "core" / "__pycache__"
    assert sorted(p.name for p in cache.glob("kernels.advance-*.nbi")), list(cache.iterdir())
    path, misses = _first_start_compiles(install.env, tmp_path)
    assert path.startswith(str(install.site_packages)), path  # the installed files
    assert misses == 0  # nothing compiled at the first start


@pytest.mark.unit
@pytest.mark.slow
def test_a_pip_install_ships_its_compiled_kernels(tmp_path):
    target = tmp_path / "site"
    src = tmp_path / "src"  # the tree without a build/ of an earlier pip install in it
    shutil.copytree(
        REPO, src, ignore=shutil.ignore_patterns(".venv", "build", "runs", "*.egg-info", ".git")
    )
    res = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", target, "."],
        cwd=src,
        env=tools_env(),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stderr[-4000:]
    env = dict(tools_env(), PYTHONPATH=str(target))
    path, misses = _first_start_compiles(env, tmp_path)
    assert path.startswith(str(target)), path
    assert misses == 0
