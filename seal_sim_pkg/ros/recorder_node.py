"""ROS 2 node ``recorder``: rosbag2 (MCAP) recording of the rig, without rosbag2.

What ``ros2 bag record`` would write, with the ``rosbags`` library:

* subscribes with ``raw=True`` (serialized bytes, no deserialisation) to the configured
  topics (default: the seal streams, the alarm and spectrum, ``/diagnostics`` and
  ``/clock``) as soon as they appear in the graph, with a QoS compatible with their
  publishers (reliable if they all are, transient-local if they all are; depth 1000);
* writes a rosbag2 bag, storage MCAP, bag format version 9, Jazzy type store, absolute
  topic names, the publishers' QoS as ``offered_qos_profiles``, message timestamps =
  receive time on the node's clock;
* **kill safety**: the bag is split every ``split_duration_s`` (1 s) of wall time into
  complete MCAP files, each closed before the next starts, and ``metadata.yaml`` is
  rewritten atomically after each split. A recorder killed with SIGKILL leaves a bag
  that opens as is and holds everything up to the last completed split (at most
  ``split_duration_s`` plus one write before the kill); only the unfinished split,
  kept in memory, is lost. SIGINT / SIGTERM write the last split and exit cleanly.

Run: ``ros2 run seal_rig recorder --ros-args -p bag_path:=runs/x/bag``.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from pathlib import Path

import rclpy
import yaml
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from ..interface.contract import (
    BLOCK_QOS_DEPTH,
    BLOCK_TOPICS,
    NODE_RECORDER,
    RECORDED_TOPICS,
    TOPIC_ALARM,
    TOPIC_CLOCK,
    TOPIC_TYPES,
    absolute,
)
from .nodeutil import message_class, run_node

__all__ = ["DEFAULT_TOPICS", "RecorderNode", "main"]

DEFAULT_TOPICS = list(RECORDED_TOPICS)
#: depth of the recorder's subscriptions: that of the deepest stream it records
RECORD_DEPTH = BLOCK_QOS_DEPTH
#: Types and QoS of the rig's own topics: subscribed at start-up, before their publishers
#: exist, so that nothing published after the recorder is up is missed (other topics are
#: subscribed when discovered, with a QoS compatible with their publishers). /clock is
#: subscribed best-effort, which matches reliable and best-effort clocks alike.
KNOWN_TOPICS = {
    topic: (
        msgtype,
        "best_effort" if topic == TOPIC_CLOCK else "reliable",
        "transient_local" if topic == absolute(TOPIC_ALARM) else "volatile",
    )
    for topic, msgtype in TOPIC_TYPES.items()
}


class RecorderError(ValueError):
    pass


def _qos_to_rosbags(q):
    """An rclpy QoSProfile as rosbags' Qos (for offered_qos_profiles)."""

    def t(d):
        ns = d.nanoseconds
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    return Qos(
        QosHistory(int(q.history)),
        int(q.depth),
        QosReliability(int(q.reliability)),
        QosDurability(int(q.durability)),
        t(q.deadline),
        t(q.lifespan),
        QosLiveliness(int(q.liveliness)),
        t(q.liveliness_lease_duration),
        bool(q.avoid_ros_namespace_conventions),
    )


class SegmentedBagWriter:
    """A rosbag2 MCAP bag written as complete split files.

    The bag's metadata.yaml is updated atomically after each split.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise RecorderError(f"parameter 'bag_path' = '{self.path}' is a file, not a folder")
        if self.path.is_dir() and any(self.path.iterdir()):
            raise RecorderError(
                f"parameter 'bag_path' = '{self.path}' exists and is not empty; choose a new folder"
            )
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            probe = self.path / ".write_test"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            raise RecorderError(
                f"parameter 'bag_path' = '{self.path}' cannot be written: {exc.strerror or exc}"
            ) from None
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.connections: dict[str, tuple[str, list]] = {}  # topic -> (msgtype, [Qos])
        self.files: list[dict] = []
        self.file_counts: dict[str, dict[str, int]] = {}  # split name -> topic -> messages
        self.topic_meta: dict[str, dict] = {}
        self.meta: dict | None = None
        self.segment = 0
        #: splits lost after they were written (the folder or files deleted while recording)
        self.lost: list[str] = []

    def add_topic(self, topic: str, msgtype: str, qos_profiles: list) -> None:
        self.connections[topic] = (msgtype, qos_profiles)

    def write_segment(self, messages: list[tuple[str, int, bytes]]) -> None:
        """Write one complete split file and update metadata.yaml.

        Args:
            messages: (topic, timestamp_ns, serialized) of the split's messages.
        """
        self._check_written()
        if not messages:
            return
        if not self.path.is_dir():
            self.path.mkdir(parents=True, exist_ok=True)  # record on, what follows is not lost
        tmp = self.path / f".split_{self.segment}"
        if tmp.exists():
            shutil.rmtree(tmp)
        with Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {}
            for topic, (msgtype, qos) in self.connections.items():
                conns[topic] = w.add_connection(
                    topic, msgtype, typestore=self.typestore, offered_qos_profiles=qos
                )
            for topic, ts, data in messages:
                w.write(conns[topic], ts, data)
        name = f"{self.path.name}_{self.segment}.mcap"
        os.replace(tmp / f"{tmp.name}.mcap", self.path / name)
        seg_meta = yaml.safe_load((tmp / "metadata.yaml").read_text())[
            "rosbag2_bagfile_information"
        ]
        shutil.rmtree(tmp)
        self.segment += 1
        self._merge(seg_meta, name)

    def _check_written(self) -> list[str]:
        """Splits written before that are gone now (deleted while recording); returns them.

        They leave the metadata, which lists only what the bag holds.
        """
        gone = [f["path"] for f in self.files if not (self.path / f["path"]).is_file()]
        if gone:
            self.lost += gone
            self.files = [f for f in self.files if f["path"] not in gone]
            for name in gone:
                self.file_counts.pop(name, None)
            if self.files:
                self._write_metadata()
        return gone

    def _merge(self, seg: dict, name: str) -> None:
        if self.meta is None:
            self.meta = dict(seg)
            self.meta["files"] = []
            self.meta["relative_file_paths"] = []
        counts: dict[str, int] = {}
        for tm in seg["topics_with_message_count"]:
            topic = tm["topic_metadata"]["name"]
            self.topic_meta[topic] = tm["topic_metadata"]
            counts[topic] = int(tm["message_count"])
        self.file_counts[name] = counts
        f = dict(seg["files"][0])
        f["path"] = name
        self.files.append(f)
        self._write_metadata()

    def _write_metadata(self) -> None:
        assert self.meta is not None
        topic_counts: dict[str, int] = {}
        for counts in self.file_counts.values():
            for topic, n in counts.items():
                topic_counts[topic] = topic_counts.get(topic, 0) + n
        start = min(x["starting_time"]["nanoseconds_since_epoch"] for x in self.files)
        end = max(
            x["starting_time"]["nanoseconds_since_epoch"] + x["duration"]["nanoseconds"]
            for x in self.files
        )
        m = self.meta
        m["files"] = self.files
        m["relative_file_paths"] = [x["path"] for x in self.files]
        m["starting_time"] = {"nanoseconds_since_epoch": start}
        m["duration"] = {"nanoseconds": end - start}
        m["message_count"] = sum(topic_counts.values())
        m["topics_with_message_count"] = [
            {"topic_metadata": self.topic_meta[t], "message_count": c}
            for t, c in topic_counts.items()
        ]
        tmp = self.path / ".metadata.yaml.tmp"
        tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": m}, sort_keys=False))
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, self.path / "metadata.yaml")


class RecorderNode(Node):
    """Records the rig's topics into a rosbag2 MCAP bag (see module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_RECORDER, **kwargs)
        self.declare_parameter(
            "bag_path",
            "",
            ParameterDescriptor(
                description="folder of the bag to write (must not exist or be empty)",
                read_only=True,
            ),
        )
        self.declare_parameter(
            "topics",
            DEFAULT_TOPICS,
            ParameterDescriptor(description="absolute topic names to record", read_only=True),
        )
        self.declare_parameter(
            "split_duration_s",
            1.0,
            ParameterDescriptor(
                description="wall time per complete split file [s]; bounds what a SIGKILL loses",
                additional_constraints="allowed: [0.1, 3600] s",
                read_only=True,
            ),
        )
        bag_path = str(self.get_parameter("bag_path").value)
        if not bag_path:
            raise RecorderError(
                "parameter 'bag_path' is empty: give the bag folder, e.g. -p bag_path:=runs/x/bag"
            )
        topics = list(self.get_parameter("topics").value)
        bad = [t for t in topics if not t.startswith("/")]
        if bad or not topics:
            raise RecorderError(
                f"parameter 'topics' = {topics!r} must list absolute topic names "
                "(starting with '/')"
            )
        split = float(self.get_parameter("split_duration_s").value)
        if not 0.1 <= split <= 3600.0:
            raise RecorderError(
                f"parameter 'split_duration_s' = {split!r} is out of range: "
                "must be in [0.1, 3600] s"
            )
        self.writer = SegmentedBagWriter(Path(bag_path))
        #: the process's exit code at a clean shutdown: 1 once recorded data was lost
        self.exit_code = 0
        self.wanted = topics
        self.subscribed: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self._buffer: list[tuple[str, int, bytes]] = []
        for topic in topics:
            if topic in KNOWN_TOPICS:
                type_name, rel, dur = KNOWN_TOPICS[topic]
                qos = QoSProfile(
                    history=HistoryPolicy.KEEP_LAST,
                    depth=RECORD_DEPTH,
                    reliability=ReliabilityPolicy.RELIABLE
                    if rel == "reliable"
                    else ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL
                    if dur == "transient_local"
                    else DurabilityPolicy.VOLATILE,
                )
                self._subscribe(topic, type_name, qos)
        # wall time, also with use_sim_time: splits bound what a kill loses in wall time, and a
        # topic under a namespace is found before any /clock has come
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.1, self._discover, clock=steady)
        self.create_timer(split, self._rotate, clock=steady)
        self._discover()
        self.get_logger().info(
            f"recording {', '.join(topics)} into {bag_path} (MCAP, split every {split:g} s)"
        )

    def _subscribe(self, topic: str, type_name: str, qos: QoSProfile) -> None:
        self.writer.add_topic(topic, type_name, [])
        self.counts[topic] = 0
        self.subscribed[topic] = self.create_subscription(
            message_class(type_name), topic, self._make_callback(topic), qos, raw=True
        )
        self.get_logger().info(f"recording {topic} [{type_name}]")

    def _discover(self) -> None:
        if len(self.subscribed) == len(self.wanted) and all(
            q for _, q in self.writer.connections.values()
        ):
            return  # every topic subscribed, every publisher QoS known: nothing left to look up
        graph = dict(self.get_topic_names_and_types())
        for topic in self.subscribed:
            # the publishers' QoS for the bag's offered_qos_profiles, once they are known
            if not self.writer.connections[topic][1] and topic in graph:
                pubs = self.get_publishers_info_by_topic(topic)
                if pubs:
                    self.writer.add_topic(
                        topic,
                        self.writer.connections[topic][0],
                        [_qos_to_rosbags(pubs[0].qos_profile)],
                    )
        for topic in self.wanted:
            if topic in self.subscribed or topic not in graph:
                continue
            pubs = self.get_publishers_info_by_topic(topic)
            if not pubs:
                continue
            type_name = graph[topic][0]
            qos_list = [p.qos_profile for p in pubs]
            reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in qos_list)
            latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in qos_list)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=RECORD_DEPTH,
                reliability=ReliabilityPolicy.RELIABLE
                if reliable
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL
                if latched
                else DurabilityPolicy.VOLATILE,
            )
            self._subscribe(topic, type_name, qos)
            self.writer.add_topic(topic, type_name, [_qos_to_rosbags(q) for q in qos_list[:1]])

    def _make_callback(self, topic: str):
        clock = self.get_clock()

        def cb(data: bytes) -> None:
            self._buffer.append((topic, clock.now().nanoseconds, data))
            self.counts[topic] += 1

        return cb

    def _rotate(self) -> None:
        buf, self._buffer = self._buffer, []
        lost_before = len(self.writer.lost)
        try:
            self.writer.write_segment(buf)
        except OSError as exc:  # disk full, folder not writable: record on, say what was lost
            self.exit_code = 1
            self.get_logger().error(
                f"could not write a split of {len(buf)} messages to {self.writer.path}: {exc}"
            )
        if len(self.writer.lost) > lost_before:
            self.exit_code = 1
            self.get_logger().error(
                f"split(s) {', '.join(self.writer.lost[lost_before:])} of {self.writer.path} were "
                "deleted while recording; metadata.yaml now lists only the splits that remain"
            )

    def close(self) -> None:
        """Write what is buffered as the last split."""
        self._rotate()


#: after the stop was asked for, the recorder takes what is still in flight until the block
#: streams have been quiet this long (s; a simulator stopped by the same signal has stopped by
#: then) ...
DRAIN_QUIET_S = 0.25
#: ... or this long at most (s): a recorder that fell behind takes its backlog this long, and the
#: whole stop (drain, last split, shutdown) stays within the 5 s ``ros2 launch`` allows before
#: its SIGTERM
DRAIN_MAX_S = 3.0


def _finish(node: RecorderNode) -> None:
    """Take what is still in flight, then write the last split and the metadata.

    Runs after the stop signal (``run_node``): no signal interrupts it, so the last split and
    ``metadata.yaml`` (listing every split) are always written in full.
    """
    streams = [t for t in node.counts if t.endswith(tuple(absolute(b) for b in BLOCK_TOPICS))]

    def received() -> int:
        return sum(node.counts[t] for t in streams or node.counts)

    executor = node.executor
    t0 = last_change = time.monotonic()
    seen = received()
    while executor is not None and rclpy.ok():
        now = time.monotonic()
        if now - t0 > DRAIN_MAX_S or now - last_change > DRAIN_QUIET_S:
            break
        executor.spin_once(timeout_sec=0.05)
        if received() != seen:
            seen, last_change = received(), time.monotonic()
    node.close()
    node.get_logger().info(
        f"bag closed: {node.writer.path} ({len(node.writer.files)} split(s), "
        f"{sum(node.counts.values())} messages)"
    )


def main(args: list[str] | None = None) -> int:
    """Run the recorder node until Ctrl-C / SIGTERM, write the last split; returns the exit code."""
    return run_node(RecorderNode, NODE_RECORDER, (RecorderError,), args, before_destroy=_finish)


if __name__ == "__main__":
    sys.exit(main())
