"""``seal-rig play BAG``: republish a recorded run so consumers can be tested on it.

Reads the bag with ``rosbags`` (raw CDR, no deserialisation except the tilt blocks'
time stamps), publishes each recorded topic with the recorded QoS (block streams:
depth 1000), paced by the recorded timestamps divided by ``rate`` (0: as fast as
possible), and publishes ``/clock`` with the data time of the end of each tilt block,
as the simulator does. By default the monitor's outputs recorded in the bag
(``/seal/contact_alarm``, ``/seal/spectrum``, ``/diagnostics``) and the recorded
``/clock`` are not republished: a live monitor under test produces its own.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

__all__ = ["play_bag", "DEFAULT_EXCLUDE"]

DEFAULT_EXCLUDE = ("/seal/contact_alarm", "/seal/spectrum", "/diagnostics", "/clock")
BLOCK_TOPICS = ("/seal/tilt", "/seal/film_thickness", "/seal/contact_force")


def _qos(recorded, topic: str):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    depth = 1000 if topic in BLOCK_TOPICS else 10
    if not recorded:
        return QoSProfile(depth=depth)
    q = recorded[0]
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=max(depth, int(q.depth)),
        reliability=ReliabilityPolicy(int(q.reliability.value)),
        durability=DurabilityPolicy(int(q.durability.value)),
    )


def play_bag(bag: str | Path, rate: float = 1.0, topics: list[str] | None = None, wait_for_subscribers: int = 1,
             wait_timeout_s: float = 60.0, progress=None) -> dict[str, int]:
    """Publish the bag once; returns messages published per topic."""
    import rclpy
    from rclpy.node import Node
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    from rosgraph_msgs.msg import Clock

    from .blocks import unpack_block
    from .nodeutil import message_class, time_msg

    if not (rate >= 0 and math.isfinite(rate)):
        raise ValueError(f"--rate = {rate!r} is out of range: must be >= 0 (0 = as fast as possible)")
    store = get_typestore(Stores.ROS2_JAZZY)
    counts: dict[str, int] = {}
    rclpy.init(args=[])
    node = Node("player")
    try:
        with Reader(Path(bag)) as reader:
            conns = [c for c in reader.connections
                     if (c.topic in topics if topics else c.topic not in DEFAULT_EXCLUDE)]
            pubs = {}
            for c in conns:
                pubs[c.topic] = node.create_publisher(message_class(c.msgtype), c.topic, _qos(c.ext.offered_qos_profiles, c.topic))
                counts[c.topic] = 0
            clock_pub = node.create_publisher(Clock, "/clock", 10)
            block_pubs = [pubs[t] for t in BLOCK_TOPICS if t in pubs]
            if wait_for_subscribers and block_pubs:
                end = time.monotonic() + wait_timeout_s
                while min(p.get_subscription_count() for p in block_pubs) < wait_for_subscribers:
                    if time.monotonic() > end:
                        raise TimeoutError(f"no {wait_for_subscribers} subscriber(s) on the block topics within {wait_timeout_s:g} s")
                    rclpy.spin_once(node, timeout_sec=0.05)
            t_wall0 = time.monotonic()
            ts0 = None
            total = sum(c.msgcount for c in conns)
            done = 0
            for conn, ts, raw in reader.messages(connections=conns):
                if ts0 is None:
                    ts0 = ts
                if rate > 0:
                    due = t_wall0 + (ts - ts0) * 1e-9 / rate
                    delay = due - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                pubs[conn.topic].publish(bytes(raw))
                counts[conn.topic] += 1
                done += 1
                if conn.topic == "/seal/tilt":
                    _, rows = unpack_block(store.deserialize_cdr(raw, conn.msgtype))
                    if rows.shape[0]:
                        dt = float(rows[1, 0] - rows[0, 0]) if rows.shape[0] > 1 else 0.0
                        clock_pub.publish(Clock(clock=time_msg(float(rows[-1, 0]) + dt)))
                if progress is not None and done % 50 == 0:
                    progress(done, total)
            # let reliable deliveries complete before the publishers go away
            end = time.monotonic() + 2.0
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return counts
