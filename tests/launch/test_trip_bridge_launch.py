"""launch_testing: the trip bridge against the rig playing a scenario (docs/alarm_testing.md).

The rig comes up paused (``paused:=true``) playing the scenario; the bridge (trip_bridge.py
beside this file) joins it; the test resumes the stream once its own subscription to the ground
truth is matched, waits for the bridge's trip and checks it came within MAX_REVOLUTIONS of the
truth's first contact. After the shutdown every process must have exited with code 0.

    launch_test tests/launch/test_trip_bridge_launch.py                    # heavy_contact
    launch_test tests/launch/test_trip_bridge_launch.py scenario:=flat_face_failure
    colcon test --packages-select seal_rig --pytest-args tests/launch/test_trip_bridge_launch.py
"""

import math
import os
import sys
import time
import unittest
from pathlib import Path

import launch_testing
import launch_testing.actions
import launch_testing.asserts
import pytest
import rclpy
from ament_index_python.packages import get_package_share_directory
from diagnostic_msgs.msg import DiagnosticStatus
from launch.actions import DeclareLaunchArgument, ExecuteProcess, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import SetBool

from launch import LaunchDescription

BRIDGE = Path(__file__).with_name("trip_bridge.py")
#: the bridge must trip within this many shaft revolutions of the truth's first contact
MAX_REVOLUTIONS = 20.0
#: the ground truth: one status per 10 ms block, reliable, as the simulator publishes it
TRUTH_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


@pytest.mark.launch_test
@pytest.mark.ros  # the kind of test in seal_rig's own suite (tests/conftest.py)
@pytest.mark.slow
def generate_test_description():
    rig = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(
            os.path.join(get_package_share_directory("seal_rig"), "launch", "seal_rig.launch.py")
        ),
        launch_arguments={"scenario": LaunchConfiguration("scenario"), "paused": "true"}.items(),
    )
    bridge = ExecuteProcess(cmd=[sys.executable, str(BRIDGE)], name="trip_bridge", output="screen")
    return (
        LaunchDescription(
            [
                DeclareLaunchArgument(
                    "scenario", default_value="heavy_contact", description="a contact scenario"
                ),
                rig,
                bridge,
                launch_testing.actions.ReadyToTest(),
            ]
        ),
        {"bridge": bridge},
    )


def _text(proc_output, process):
    return "".join(io.text.decode(errors="replace") for io in proc_output[process])


class TestTrip(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rclpy.init()
        cls.node = rclpy.create_node("trip_test")

    @classmethod
    def tearDownClass(cls):
        cls.node.destroy_node()
        rclpy.shutdown()

    def spin_until(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while not predicate():
            self.assertLess(time.monotonic(), deadline, f"timed out waiting for {what}")
            rclpy.spin_once(self.node, timeout_sec=0.1)

    def test_trips_within_revolutions_of_the_contact(self, proc_output, bridge):
        truth = []
        sub = self.node.create_subscription(DiagnosticStatus, "seal/truth", truth.append, TRUTH_QOS)
        pause = self.node.create_client(SetBool, "seal/pause")
        # the bridge has heard the monitor, and the truth reaches us, before the stream starts
        proc_output.assertWaitFor("ready", process=bridge, timeout=120, stream="stdout")
        self.spin_until(lambda: sub.get_publisher_count() > 0, 60, "the truth's publisher")
        self.assertTrue(pause.wait_for_service(timeout_sec=60), "no seal/pause service")
        answer = pause.call_async(SetBool.Request(data=False))
        self.spin_until(answer.done, 30, "the simulator resuming")

        self.spin_until(lambda: "TRIP" in _text(proc_output, bridge), 180, "the bridge's trip")
        trip_line = next(ln for ln in _text(proc_output, bridge).splitlines() if "TRIP" in ln)
        trip_t = float(trip_line.split()[4])  # "TRIP at data time <t> s: <message>"

        def values(msg):
            return {kv.key: kv.value for kv in msg.values}

        self.spin_until(
            lambda: truth and float(values(truth[-1])["t_end_s"]) >= trip_t, 30, "the truth"
        )
        onset = next(values(m) for m in truth if values(m)["contact"] == "true")
        onset_t = float(onset["t_start_s"])
        revolutions = (trip_t - onset_t) * float(onset["shaft_speed_rad_s"]) / (2.0 * math.pi)
        print(f"contact at {onset_t:.3f} s, trip at {trip_t:.3f} s: {revolutions:.1f} rev")
        self.assertGreaterEqual(trip_t, onset_t, "tripped before the faces touched")
        self.assertLessEqual(revolutions, MAX_REVOLUTIONS, trip_line)


@launch_testing.post_shutdown_test()
class TestShutdown(unittest.TestCase):
    def test_every_process_exited_cleanly(self, proc_info):
        launch_testing.asserts.assertExitCodes(proc_info)  # 0 for the rig's nodes and the bridge

    def test_no_traceback(self, proc_output):
        for process in proc_output.processes():
            self.assertNotIn("Traceback", _text(proc_output, process), process)
