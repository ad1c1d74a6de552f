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
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock

from ..interface.blocks import unpack_block
from ..interface.contract import (
    BLOCK_QOS_DEPTH,
    BLOCK_TOPICS,
    CLOCK_QOS_DEPTH,
    MONITOR_OUTPUT_TOPICS,
    TOPIC_CLOCK,
    TOPIC_TILT,
    absolute,
)
from .nodeutil import message_class, time_msg
from .qos import clock_qos

__all__ = ["DEFAULT_EXCLUDE", "play_bag"]

#: not republished by default: a live monitor under test produces its own outputs and the
#: player its own /clock
DEFAULT_EXCLUDE = (*(absolute(t) for t in MONITOR_OUTPUT_TOPICS), TOPIC_CLOCK)
_BLOCK_TOPICS = tuple(absolute(t) for t in BLOCK_TOPICS)


def _qos(recorded: list[Any], topic: str) -> QoSProfile:
    depth = BLOCK_QOS_DEPTH if topic in _BLOCK_TOPICS else CLOCK_QOS_DEPTH
    if not recorded:
        return QoSProfile(depth=depth)
    q = recorded[0]
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(depth, int(q.depth)),
        reliability=ReliabilityPolicy(int(q.reliability.value)),
        durability=DurabilityPolicy(int(q.durability.value)),
    )


def play_bag(
    bag: str | Path,
    rate: float = 1.0,
    topics: list[str] | None = None,
    wait_for_subscribers: int = 1,
    wait_timeout_s: float = 60.0,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, int]:
    """Publish the bag once; returns messages published per topic."""
    if not (rate >= 0 and math.isfinite(rate)):
        raise ValueError(
            f"--rate = {rate!r} is out of range: must be >= 0 (0 = as fast as possible)"
        )
    store = get_typestore(Stores.ROS2_JAZZY)
    counts: dict[str, int] = {}
    rclpy.init(args=[])
    node = Node("player")
    try:
        with Reader(Path(bag)) as reader:
            conns = [
                c
                for c in reader.connections
                if (c.topic in topics if topics else c.topic not in DEFAULT_EXCLUDE)
            ]
            pubs = {}
            for c in conns:
                pubs[c.topic] = node.create_publisher(
                    message_class(c.msgtype), c.topic, _qos(c.ext.offered_qos_profiles, c.topic)
                )
                counts[c.topic] = 0
            clock_pub = node.create_publisher(Clock, TOPIC_CLOCK, clock_qos())
            block_pubs = [pubs[t] for t in _BLOCK_TOPICS if t in pubs]
            if wait_for_subscribers and block_pubs:
                end = time.monotonic() + wait_timeout_s
                while min(p.get_subscription_count() for p in block_pubs) < wait_for_subscribers:
                    if time.monotonic() > end:
                        raise TimeoutError(
                            f"no {wait_for_subscribers} subscriber(s) on the block topics "
                            f"within {wait_timeout_s:g} s"
                        )
                    rclpy.spin_once(node, timeout_sec=0.05)
            t_wall0 = time.monotonic()
            ts0 = None
            total = sum(c.msgcount for c in conns)
            for done, (conn, ts, raw) in enumerate(reader.messages(connections=conns), start=1):
                if ts0 is None:
                    ts0 = ts
                if rate > 0:
                    due = t_wall0 + (ts - ts0) * 1e-9 / rate
                    delay = due - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                pubs[conn.topic].publish(bytes(raw))
                counts[conn.topic] += 1
                if conn.topic == absolute(TOPIC_TILT):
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
