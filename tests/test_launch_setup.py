"""What the launch file gives each node (app/launch_setup.py), and the nodes' stop signals
(ros/shutdown.py), without ROS: the launch arguments checked and turned into parameters, a
process taking SIGINT and SIGTERM as a node does."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest
import yaml

from seal_sim_pkg.app.launch_setup import ARGUMENTS, rig_launch
from seal_sim_pkg.core.scenario import load_scenario, simulator_timeline
from seal_sim_pkg.interface.contract import RECORDED_TOPICS, SHARED_SEAL_PARAMETERS
from seal_sim_pkg.interface.files import RosYamlLoader, load_ros_parameters, preset_path
from seal_sim_pkg.interface.paramspec import ParameterError

from conftest import REPO

pytestmark = pytest.mark.unit


def test_the_defaults_are_the_seal_of_the_preset_on_both_nodes():
    rig = rig_launch()
    assert [n.executable for n in rig.nodes] == ["simulator", "monitor"]
    preset = preset_path(ARGUMENTS["config"][0])
    sim, mon = rig.node("simulator").parameters, rig.node("monitor").parameters
    for name, value in load_ros_parameters(preset, "simulator").items():
        assert sim[name] == value
    for name in SHARED_SEAL_PARAMETERS:
        if name in sim:
            assert mon[name] == sim[name]  # the monitor is set for the same seal
    assert sim["real_time_factor"] == 1.0 and sim["wait_for_subscribers"] == 1
    assert "start_paused" not in sim and "use_sim_time" not in mon
    assert rig.namespace == "" and rig.remappings == []


def test_record_a_namespace_and_sim_time():
    rig = rig_launch(
        namespace="/rig1/", record="true", bag="b", pace="0", use_sim_time="true", paused="true"
    )
    assert rig.namespace == "rig1"
    assert ("/diagnostics", "diagnostics") in rig.remappings and (
        "/clock",
        "clock",
    ) in rig.remappings
    rec = rig.node("recorder").parameters
    assert rec["topics"] == ["/rig1" + t for t in RECORDED_TOPICS]
    assert rec["use_sim_time"] is True and rec["bag_path"].endswith("/b")
    sim = rig.node("simulator").parameters
    assert sim["real_time_factor"] == 0.0 and sim["wait_for_subscribers"] == 2
    assert sim["start_paused"] is True
    assert rig.node("monitor").parameters["use_sim_time"] is True


def test_a_scenario_is_played_by_the_simulator():
    sc = load_scenario("latched_danger_reset")  # a timeline of changes and of calls
    rig = rig_launch(scenario=sc.name)
    sim = rig.node("simulator").parameters
    steps, _ = simulator_timeline(sc)
    played = yaml.load(sim["schedule"], Loader=RosYamlLoader)
    assert played == [s for s in steps if not s.get("hold")]  # the runner's holds left out
    assert sim["end_time"] == sc.duration_s and sim["real_time_factor"] == sc.pace
    assert any("service calls left out" in note for note in rig.notes)
    sc = load_scenario("heavy_contact_probe_dropout")
    sim = rig_launch(scenario=sc.name, pace="1").node("simulator").parameters
    _, faults = simulator_timeline(sc)
    assert yaml.load(sim["instrument_faults"], Loader=RosYamlLoader) == faults
    assert sim["real_time_factor"] == 1.0  # pace:= over the scenario's own


@pytest.mark.parametrize(
    ("args", "named"),
    [
        ({"pace": "fast"}, "'pace'"),
        ({"pace": "-1"}, "'pace'"),
        ({"use_sim_time": "true"}, "'use_sim_time'"),
        ({"record": "maybe"}, "'record'"),
        ({"namespace": "1rig"}, "'namespace'"),
        ({"monitor_config": "/nonexistent.yaml"}, "'monitor_config'"),
        ({"config": "no_such_preset"}, "no_such_preset"),
        ({"scenario": "no_such_scenario"}, "no_such_scenario"),
    ],
)
def test_a_bad_argument_is_named_before_anything_starts(args, named):
    with pytest.raises((ParameterError, FileNotFoundError)) as err:
        rig_launch(**args)
    assert named in str(err.value)


GUARDED = """
import sys, time
from seal_sim_pkg.ros import shutdown
guard = shutdown.install("probe")
print("starting", flush=True)
time.sleep(float(sys.argv[1]))  # start-up
guard.running()
print("running", flush=True)
while not guard.requested.wait(0.05):
    pass
guard.stopping()
print("stopping after", shutdown.signal.Signals(guard.received[0]).name, flush=True)
time.sleep(1.0)  # the shutdown, signals arriving meanwhile
print("received", len(guard.received), flush=True)
shutdown.ignore_from_now_on()
sys.exit(0)
"""


def _wait_line(proc: subprocess.Popen, text: str, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if text in line:
            return
    raise AssertionError(f"no {text!r}")


def test_a_stop_signal_ends_the_loop_and_later_ones_are_ignored():
    proc = subprocess.Popen(
        [sys.executable, "-c", GUARDED, "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_line(proc, "running")
    proc.send_signal(signal.SIGINT)
    _wait_line(proc, "stopping after SIGINT")
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGINT):
        proc.send_signal(sig)
        time.sleep(0.05)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "received 4" in out and "Traceback" not in err


def test_a_stop_signal_during_start_up_ends_the_process_at_once():
    proc = subprocess.Popen(
        [sys.executable, "-c", GUARDED, "60"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_line(proc, "starting")
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0 and time.monotonic() - t0 < 5.0
    assert "probe: SIGTERM during start-up: stopped" in err and "Traceback" not in err


HUNG_TEARDOWN = """
import sys, threading, time
from seal_sim_pkg.ros import shutdown
guard = shutdown.install("probe")
guard.running()
guard.stopping()
# a node run in a thread of the process is not the process's: never ended by its watchdog
inner = []
t = threading.Thread(target=lambda: inner.append(shutdown.StopSignals("inner")))
t.start(); t.join()
assert inner[0].exit_if_teardown_hangs(0, 0.1) is None
if sys.argv[1] == "done":  # the teardown ends in time: the watchdog is cancelled
    guard.exit_if_teardown_hangs(0, 0.3).cancel()
    time.sleep(1.0)
    print("went on", flush=True)
    sys.exit(4)
if sys.argv[1] == "gil":  # blocked in C with the GIL held: no Python thread runs
    import ctypes
    guard.exit_if_teardown_hangs(0, 0.3)
    print("tearing down", flush=True)
    ctypes.PyDLL(None).sleep(60)  # PyDLL: the call keeps the GIL
guard.exit_if_teardown_hangs(int(sys.argv[1]), 0.3)
print("tearing down", flush=True)
time.sleep(60)  # rclpy's teardown, blocked for good
"""


@pytest.mark.parametrize("code", [0, 1])
def test_a_node_whose_teardown_hangs_ends_itself_with_its_code(code):
    t0 = time.monotonic()
    res = subprocess.run(
        [sys.executable, "-c", HUNG_TEARDOWN, str(code)], capture_output=True, text=True, timeout=30
    )
    assert res.returncode == code, res.stderr
    assert time.monotonic() - t0 < 20.0
    assert "tearing down" in res.stdout
    assert "probe: rclpy's teardown still not done after 0.3 s: exiting" in res.stderr


def test_a_teardown_blocked_with_the_gil_held_ends_by_faulthandler_with_its_stacks():
    t0 = time.monotonic()
    res = subprocess.run(
        [sys.executable, "-c", HUNG_TEARDOWN, "gil"], capture_output=True, text=True, timeout=30
    )
    assert res.returncode == 1, res.stderr  # faulthandler's exit, 1 s after the node's limit
    assert time.monotonic() - t0 < 20.0
    assert "tearing down" in res.stdout and "teardown still not done" not in res.stderr
    assert "Timeout (0:00:01.300000)!" in res.stderr and "<string>" in res.stderr


def test_a_teardown_done_in_time_cancels_the_watchdog():
    res = subprocess.run(
        [sys.executable, "-c", HUNG_TEARDOWN, "done"], capture_output=True, text=True, timeout=30
    )
    assert res.returncode == 4 and "went on" in res.stdout, res.stderr
    assert "teardown still not done" not in res.stderr


def test_the_entry_module_names_the_nodes():
    res = subprocess.run(
        [sys.executable, "-m", "seal_sim_pkg.ros.entry"], capture_output=True, text=True, cwd=REPO
    )
    assert res.returncode == 1 and "simulator,monitor,recorder" in res.stderr


#: an event loop that takes SIGINT through a wakeup fd, as launch's does, under a storm of them
LAUNCH_LOOP = r"""
import asyncio, os, signal, socket, sys, threading
from seal_sim_pkg.app.launch_setup import sigint_through_launch_loop

if sys.argv[1] == "user handler":
    signal.signal(signal.SIGINT, lambda s, f: print("user handler", flush=True))
in_thread = []
worker = threading.Thread(target=lambda: in_thread.append(sigint_through_launch_loop()))
worker.start()
worker.join()
print("from a thread", in_thread[0])
print("installed", sigint_through_launch_loop())
print("installed again", sigint_through_launch_loop())
loop = asyncio.new_event_loop()
read, write = socket.socketpair()
read.setblocking(False)
write.setblocking(False)
signal.set_wakeup_fd(write.fileno())
seen = []
loop.add_reader(read.fileno(), lambda: seen.extend(read.recv(4096)))


async def storm():
    for _ in range(200):
        os.kill(os.getpid(), signal.SIGINT)
        await asyncio.sleep(0)
    await asyncio.sleep(0.2)


try:
    loop.run_until_complete(storm())
except KeyboardInterrupt:
    print("KeyboardInterrupt")
print("through the loop", len(seen), set(seen) == {signal.SIGINT}, flush=True)
"""


def test_sigint_reaches_launch_through_its_loop_alone():
    """After the launch file's call, a SIGINT raises no KeyboardInterrupt in ``ros2 launch``'s
    process (which can strike inside asyncio and leave launch waiting for good after its
    nodes): launch's loop still gets every one through the wakeup fd."""
    res = subprocess.run(
        [sys.executable, "-c", LAUNCH_LOOP, "default"],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    lines = res.stdout.splitlines()
    assert lines[:3] == ["from a thread False", "installed True", "installed again False"], lines
    assert "KeyboardInterrupt" not in res.stdout and "Traceback" not in res.stderr, res
    count, every = lines[3].split()[-2:]
    assert lines[3].startswith("through the loop") and every == "True", lines
    assert 0 < int(count) <= 200, lines  # signals pending together are delivered once


def test_a_sigint_handler_of_launch_s_user_is_left_in_place():
    res = subprocess.run(
        [sys.executable, "-c", LAUNCH_LOOP, "user handler"],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    lines = res.stdout.splitlines()
    assert lines[:3] == ["from a thread False", "installed False", "installed again False"], lines
    assert lines.count("user handler") > 0 and "KeyboardInterrupt" not in res.stdout, lines
