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

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock

from ..interface.bags import BagError, RigBag, TopicInfo, open_bag
from ..interface.blocks import unpack_block
from ..interface.contract import (
    BLOCK_QOS_DEPTH,
    BLOCK_TOPICS,
    CLOCK_QOS_DEPTH,
    METER_QOS_DEPTH,
    MONITOR_OUTPUT_TOPICS,
    TOPIC_CLOCK,
    TOPIC_METERS,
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
    if topic == absolute(TOPIC_METERS):
        depth = METER_QOS_DEPTH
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
    warn: Callable[[str], None] | None = None,
) -> dict[str, int]:
    """Publish the bag once; returns messages published per topic.

    A damaged bag is played from its intact splits (``warn`` is told which are damaged);
    :class:`BagError` if nothing can be read or ``topics`` names topics the bag does not hold.
    """
    if not (rate >= 0 and math.isfinite(rate)):
        raise BagError(f"--rate = {rate!r} is out of range: must be >= 0 (0 = as fast as possible)")
    store = get_typestore(Stores.ROS2_JAZZY)
    counts: dict[str, int] = {}
    with open_bag(bag) as rig_bag:
        if topics:
            unknown = sorted(set(topics) - set(rig_bag.topics))
            if unknown:
                raise BagError(
                    f"topic(s) {', '.join(unknown)} not in the bag '{bag}'; it holds: "
                    + ", ".join(sorted(rig_bag.topics))
                )
        if rig_bag.damaged and warn is not None:
            warn(f"damaged split(s) skipped: {rig_bag.damage_report()}")
        selected = {
            t: info
            for t, info in rig_bag.topics.items()
            if (t in topics if topics else t not in DEFAULT_EXCLUDE)
        }
        rclpy.init(args=[])
        node = Node("player")
        try:
            counts = _publish(
                node, rig_bag, selected, store, rate, wait_for_subscribers, wait_timeout_s, progress
            )
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
    return counts


def _publish(
    node: Node,
    rig_bag: RigBag,
    selected: dict[str, TopicInfo],
    store: Any,
    rate: float,
    wait_for_subscribers: int,
    wait_timeout_s: float,
    progress: Callable[[int, int], None] | None,
) -> dict[str, int]:
    counts: dict[str, int] = {}
    pubs = {}
    for topic, info in selected.items():
        pubs[topic] = node.create_publisher(
            message_class(info.msgtype), topic, _qos(info.qos, topic)
        )
        counts[topic] = 0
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
    total = sum(info.count for info in selected.values())
    messages = rig_bag.messages(selected)
    for done, (topic, msgtype, ts, raw) in enumerate(messages, start=1):
        if ts0 is None:
            ts0 = ts
        if rate > 0:
            due = t_wall0 + (ts - ts0) * 1e-9 / rate
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        pubs[topic].publish(raw)
        counts[topic] += 1
        if topic == absolute(TOPIC_TILT):
            clock = _block_end(store, raw, msgtype)
            if clock is not None:
                clock_pub.publish(Clock(clock=time_msg(clock)))
        if progress is not None and done % 50 == 0:
            progress(done, total)
    # let reliable deliveries complete before the publishers go away
    end = time.monotonic() + 2.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    return counts


def _block_end(store: Any, raw: bytes, msgtype: str) -> float | None:
    """Data time of the end of a tilt block (last sample plus one interval); None if unusable."""
    try:
        _, rows = unpack_block(store.deserialize_cdr(raw, msgtype))
    except Exception:  # a damaged message is republished as it is, without a clock
        return None
    if not rows.shape[0] or not np.all(np.isfinite(rows[:, 0])):
        return None
    dt = float(rows[1, 0] - rows[0, 0]) if rows.shape[0] > 1 else 0.0
    return float(rows[-1, 0]) + dt
