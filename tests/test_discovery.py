"""Discovery of a node that joins running ones (the simulator after its consumers).

seal_rig's runs and tests give Fast DDS participants a 0.25 s announcement period
(config/fastdds_discovery.xml through ``ros_env``): with Fast DDS's 3 s a joining participant
was often matched only at the others' next announcement, 1-4 s later.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from seal_sim_pkg.testing import release_domain
from seal_sim_pkg.testing import ros_env as make_env

SUBSCRIBER = """
import sys, rclpy
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
rclpy.init()
node = Node(sys.argv[1])
subs = [node.create_subscription(Float64MultiArray, t, lambda m: None, 10) for t in sys.argv[2:]]
print("ready", flush=True)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""

JOINER = """
import sys, time, rclpy
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
rclpy.init()
node = Node("joiner")
t0 = time.monotonic()
pubs = [node.create_publisher(Float64MultiArray, t, 10) for t in sys.argv[1:]]
while min(p.get_subscription_count() for p in pubs) < 2 and time.monotonic() - t0 < 20:
    rclpy.spin_once(node, timeout_sec=0.01)
print(f"{time.monotonic() - t0:.3f}", flush=True)
"""

TOPICS = ["seal/tilt", "seal/film_thickness", "seal/contact_force"]


@pytest.mark.unit
def test_runs_take_the_discovery_profile_unless_one_is_set(tmp_path, monkeypatch):
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    env = make_env(tmp_path)
    try:
        profile = Path(env["FASTRTPS_DEFAULT_PROFILES_FILE"])
        ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
        lease = ET.parse(profile).getroot().find(".//f:leaseAnnouncement", ns)
        assert lease is not None
        period = int(lease.find("f:sec", ns).text) + int(lease.find("f:nanosec", ns).text) * 1e-9
        assert period == pytest.approx(0.25)
    finally:
        release_domain(int(env["ROS_DOMAIN_ID"]))
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", "/etc/my_fastdds.xml")
    env = make_env(tmp_path)
    release_domain(int(env["ROS_DOMAIN_ID"]))
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/etc/my_fastdds.xml"  # the user's own


@pytest.mark.ros
@pytest.mark.timing  # matching times in wall time
def test_a_node_joining_running_ones_is_matched_within_a_second(ros_env):
    subscribers = [
        subprocess.Popen(
            [sys.executable, "-c", SUBSCRIBER, name, *TOPICS],
            env=ros_env,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        for name in ("consumer_a", "consumer_b")
    ]
    try:
        for p in subscribers:
            assert p.stdout is not None and p.stdout.readline().strip() == "ready"
        time.sleep(1.0)  # the two have found each other and are past their first announcements
        took = []
        for _ in range(5):
            res = subprocess.run(
                [sys.executable, "-c", JOINER, *TOPICS],
                env=ros_env,
                capture_output=True,
                text=True,
                timeout=60,
            )
            took.append(float(res.stdout.strip()))
    finally:
        for p in subscribers:  # helpers: their own stop is not under test
            p.kill()
            p.wait(10)
    # with Fast DDS's 3 s announcements: 2.7 s in most tries here, 0.05 s when lucky
    assert statistics.median(took) <= 0.6 and max(took) <= 1.5, took
