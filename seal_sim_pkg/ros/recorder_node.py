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
* **a full disk** (ENOSPC, a quota, a file-size limit): a split that cannot be written is
  removed again (nothing half-written stays in the bag, whose metadata.yaml still lists the
  splits up to the last written one) and its messages are held in memory, up to
  ``max_held_mb``, and written as soon as the disk takes them again (each rotation tries, the
  oldest first); what does not fit is dropped and counted. The node stays up and says so on
  ``/diagnostics`` (status ``seal_rig recorder: bag``: ERROR while it cannot write, with the
  reason and the data time the bag holds up to; WARN once it writes again having lost
  messages; OK otherwise), and exits with code 1 when anything was lost. SIGXFSZ is ignored,
  so that a file-size limit (``ulimit -f``) is a write error it reports, not its end.

Run: ``ros2 run seal_rig recorder --ros-args -p bag_path:=runs/x/bag``.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
import shutil
import signal
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2 import writer as rosbags_writer
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import Float64MultiArray

from ..interface.blocks import unpack_block
from ..interface.contract import (
    BLOCK_QOS_DEPTH,
    BLOCK_TOPICS,
    ERROR,
    NODE_RECORDER,
    OK,
    RECORDED_TOPICS,
    RECORDER_HARDWARE_ID,
    RECORDER_STATUS_NAME,
    TOPIC_ALARM,
    TOPIC_ALARM_CHANGES,
    TOPIC_CLOCK,
    TOPIC_DIAGNOSTICS,
    TOPIC_INDICATOR_ALARMS,
    TOPIC_INDICATOR_CHANGES,
    TOPIC_TYPES,
    WARN,
    absolute,
)
from .nodeutil import message_class, run_node
from .qos import diagnostics_qos

__all__ = ["DEFAULT_TOPICS", "RecorderNode", "main"]

DEFAULT_TOPICS = list(RECORDED_TOPICS)
#: depth of the recorder's subscriptions: that of the deepest stream it records
RECORD_DEPTH = BLOCK_QOS_DEPTH
#: default of ``queue_depth``: the recorder's own queue, ten times the publishers' (100 s of
#: blocks). The middleware fills it in its own threads while this node's Python thread is
#: busy or starved of CPU (writing a split, a machine loaded far beyond its cores); at the
#: publishers' depth a recorder that fell 10 s behind lost the oldest messages of every topic
DEFAULT_QUEUE_DEPTH = 10 * BLOCK_QOS_DEPTH
#: Types and QoS of the rig's own topics: subscribed at start-up, before their publishers
#: exist, so that nothing published after the recorder is up is missed (other topics are
#: subscribed when discovered, with a QoS compatible with their publishers). /clock is
#: subscribed best-effort, which matches reliable and best-effort clocks alike.
LATCHED_TOPICS = tuple(
    absolute(t)
    for t in (TOPIC_ALARM, TOPIC_ALARM_CHANGES, TOPIC_INDICATOR_CHANGES, TOPIC_INDICATOR_ALARMS)
)
KNOWN_TOPICS = {
    topic: (
        msgtype,
        "best_effort" if topic == TOPIC_CLOCK else "reliable",
        "transient_local" if topic in LATCHED_TOPICS else "volatile",
    )
    for topic, msgtype in TOPIC_TYPES.items()
}
#: the streams whose sample times say how far the bag reaches in data time (the first recorded)
DATA_TIME_TOPICS = tuple(absolute(t) for t in BLOCK_TOPICS)
#: bytes a split file takes beyond its messages' (MCAP records, schemas, summary): for the free
#: space check before a retry
SPLIT_OVERHEAD_BYTES = 64 * 1024
#: the recorder's status on /diagnostics, every this long (s, wall time)
DIAGNOSTICS_PERIOD_S = 1.0

#: a rotation that writes held splits stops after this long (s), the rest waits for the next one
#: (the node keeps taking messages meanwhile)
MAX_WRITE_S = 2.0
#: held splits written together as one split file, up to this size (bytes)
MERGE_BYTES = 32 * 1024 * 1024
#: libyaml's loader and dumper where PyYAML has them: metadata.yaml lists every split and is
#: written after each one, which the pure-Python dumper made cost 1.5 s a split after an hour
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


class RecorderError(ValueError):
    pass


class _LibYAML:
    """What rosbags' Writer asks of ``ruamel.yaml.YAML(typ='safe')``, done by libyaml.

    The Writer dumps each connection's QoS and the split's metadata twice with ruamel's
    pure-Python emitter: 0.1-0.2 s a split here, most of the recorder's CPU time at x1 (a split a
    second), so that on a loaded machine it fell behind the stream and lost the oldest messages.
    The same documents, the same order, from PyYAML's C emitter.
    """

    def __init__(self, typ: str = "safe", **_: object) -> None:
        self.default_flow_style: bool | None = False

    def dump(self, data: object, stream: IO[str]) -> None:
        yaml.dump(
            data,
            stream,
            Dumper=_YAML_DUMPER,
            default_flow_style=self.default_flow_style,
            sort_keys=False,
        )


@contextlib.contextmanager
def _libyaml_for_rosbags() -> Iterator[None]:
    """Run rosbags' Writer with :class:`_LibYAML` (this process's writes only)."""
    saved = getattr(rosbags_writer, "YAML", None)
    if saved is None:  # another rosbags: leave it as it is
        yield
        return
    # rosbags calls only YAML(typ=...) and .dump(data, stream), which _LibYAML provides
    setattr(rosbags_writer, "YAML", _LibYAML)  # noqa: B010 (rosbags does not export the name)
    try:
        yield
    finally:
        setattr(rosbags_writer, "YAML", saved)  # noqa: B010


def _data_time(messages: list[tuple[str, int, bytes]], first: bool = False) -> float | None:
    """The time of the last sample of the last block among ``messages`` (None: no block).

    ``first``: the time of the first sample of the first block instead.
    """
    for topic, _, data in messages if first else reversed(messages):
        if topic in DATA_TIME_TOPICS:
            try:
                rows = unpack_block(deserialize_message(data, Float64MultiArray))[1]
                t = float(rows[0 if first else -1, 0])
            except Exception:  # a block it cannot read says nothing about the data time
                continue
            if math.isfinite(t):
                return t
    return None


def _reason(exc: BaseException) -> str:
    """Why a write failed, in words (the OS's for an OSError: 'No space left on device')."""
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return str(exc) or type(exc).__name__


def _qos_to_rosbags(q: QoSProfile) -> Qos:
    """An rclpy QoSProfile as rosbags' Qos (for offered_qos_profiles)."""

    def t(d: Duration) -> QosTime:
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
        self.connections: dict[str, tuple[str, list[Qos]]] = {}  # topic -> (msgtype, [Qos])
        #: metadata.yaml's documents (YAML mappings as rosbags writes them)
        self.files: list[dict[str, Any]] = []
        self.file_counts: dict[str, dict[str, int]] = {}  # split name -> topic -> messages
        self.topic_meta: dict[str, dict[str, Any]] = {}
        self.meta: dict[str, Any] | None = None
        #: each split's entry in metadata.yaml, as text (with the entry it was dumped from)
        self._entry_text: dict[str, tuple[dict[str, Any], str]] = {}
        self.segment = 0
        #: splits lost after they were written (the folder or files deleted while recording)
        self.lost: list[str] = []
        #: metadata.yaml could not be updated after the last split (retried with the next one);
        #: until then it lists the splits before
        self.metadata_error: str = ""
        #: bytes of the split files written
        self.bytes_written = 0

    def add_topic(self, topic: str, msgtype: str, qos_profiles: list[Qos]) -> None:
        self.connections[topic] = (msgtype, qos_profiles)

    def write_segment(self, messages: list[tuple[str, int, bytes]]) -> None:
        """Write one complete split file and update metadata.yaml.

        Args:
            messages: (topic, timestamp_ns, serialized) of the split's messages.
        """
        self._check_written()
        if self.metadata_error:
            self.retry_metadata()
        if not messages:
            return
        if not self.path.is_dir():
            self.path.mkdir(parents=True, exist_ok=True)  # record on, what follows is not lost
        tmp = self.path / f".split_{self.segment}"
        try:
            if tmp.exists():
                shutil.rmtree(tmp)
            with (
                _libyaml_for_rosbags(),
                Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP) as w,
            ):
                conns = {}
                for topic, (msgtype, qos) in self.connections.items():
                    conns[topic] = w.add_connection(
                        topic, msgtype, typestore=self.typestore, offered_qos_profiles=qos
                    )
                for topic, ts, data in messages:
                    w.write(conns[topic], ts, data)
            seg_meta = yaml.load((tmp / "metadata.yaml").read_text(), Loader=_YAML_LOADER)[
                "rosbag2_bagfile_information"
            ]
            name = f"{self.path.name}_{self.segment}.mcap"
            os.replace(tmp / f"{tmp.name}.mcap", self.path / name)
        except BaseException:
            # a split half written (disk full, a size limit) leaves nothing behind: the space it
            # took is given back, the bag stays as it was
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        shutil.rmtree(tmp, ignore_errors=True)
        self.segment += 1
        with contextlib.suppress(OSError):
            self.bytes_written += (self.path / name).stat().st_size
        # the split is complete on disk; metadata.yaml that lists it may still not fit
        self._merge(seg_meta, name)

    def retry_metadata(self) -> None:
        """Write metadata.yaml again after it failed (it lists the splits before until then)."""
        if self.meta is not None and self.files:
            self._write_metadata()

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

    def _merge(self, seg: dict[str, Any], name: str) -> None:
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

    def free_bytes(self) -> int | None:
        """Space left for the bag (bytes; None when the file system does not say)."""
        try:
            st = os.statvfs(self.path if self.path.is_dir() else self.path.parent)
        except OSError:
            return None
        return int(st.f_bavail * st.f_frsize)

    def _metadata_text(self, m: dict[str, Any]) -> str:
        """metadata.yaml's text: what changes dumped anew, each split's entry dumped once.

        The list of splits grows by one a split; dumped whole after each it cost 1.9 s a split
        (libyaml; 4.7 s pure Python) once an hour's 3600 splits were listed.
        """
        head = {k: v for k, v in m.items() if k not in ("files", "relative_file_paths")}
        text = yaml.dump(
            {"rosbag2_bagfile_information": head}, Dumper=_YAML_DUMPER, sort_keys=False
        )
        paths, entries = [], []
        for f in m["files"]:
            name = f["path"]
            cached = self._entry_text.get(name)
            if cached is None or cached[0] != f:
                body = yaml.dump([f], Dumper=_YAML_DUMPER, sort_keys=False)
                cached = self._entry_text[name] = (
                    dict(f),
                    "".join("  " + line + "\n" for line in body.splitlines()),
                )
            paths.append(f"  - {name}\n")
            entries.append(cached[1])
        return text + "  relative_file_paths:\n" + "".join(paths) + "  files:\n" + "".join(entries)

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
        try:
            tmp.write_text(self._metadata_text(m))
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, self.path / "metadata.yaml")
        except OSError as exc:  # the old metadata.yaml stays whole: it lists the splits before
            tmp.unlink(missing_ok=True)
            self.metadata_error = _reason(exc)
            return
        self.metadata_error = ""


class RecorderNode(Node):
    """Records the rig's topics into a rosbag2 MCAP bag (see module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_RECORDER, **kwargs)
        bag_path, topics, split = self._declare_parameters()
        self.writer = SegmentedBagWriter(Path(bag_path))
        # the write path's state (what /diagnostics reports)
        self._held: list[list[tuple[str, int, bytes]]] = []  # splits not yet written, oldest first
        self._held_bytes = 0
        self.messages_written = 0
        self.messages_lost = 0
        #: data time span (s) of the messages dropped (first, last), of the blocks among them
        self.lost_span: tuple[float, float] | None = None
        self.write_failures = 0
        self.write_error = ""  # why the last write failed ('' once a write succeeded again)
        self._failing_since: float | None = None  # monotonic time the writes began to fail
        self._written_t: float | None = None  # data time of the last block written
        #: data time of the last block in the splits metadata.yaml lists (what a reader gets)
        self.last_data_time: float | None = None
        self._reported: tuple[int, str] | None = None
        self.wanted = topics
        self.subscribed: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self._buffer: list[tuple[str, int, bytes]] = []
        for topic in topics:
            if topic in KNOWN_TOPICS:
                type_name, rel, dur = KNOWN_TOPICS[topic]
                qos = QoSProfile(
                    history=HistoryPolicy.KEEP_LAST,
                    depth=self.queue_depth,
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
        # the rotation and the status are also done from the message callbacks when their timer
        # is late by more than a period: behind the stream (a backlog), the events executor
        # runs the subscriptions' events before the timers', and the splits (what a kill loses)
        # and the status would wait until the backlog is gone
        self._split_s = split
        self._last_rotate = self._last_diagnostics = time.monotonic()
        self.create_timer(split, self._rotate, clock=steady)
        self.pub_diag = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, diagnostics_qos())
        # a wall-clock timer: the status goes on when /clock (use_sim_time) stops
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics, clock=steady)
        self._discover()
        self.get_logger().info(
            f"recording {', '.join(topics)} into {bag_path} (MCAP, split every {split:g} s)"
        )

    def _declare_parameters(self) -> tuple[str, list[str], float]:
        """Declare and check the parameters; returns bag_path, topics and split_duration_s.

        Also sets ``max_held_bytes`` and ``queue_depth``. A bad value is a RecorderError naming
        it, before anything is written.
        """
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
        self.declare_parameter(
            "max_held_mb",
            256.0,
            ParameterDescriptor(
                description="messages held in memory while the bag cannot be written (disk "
                "full), written when it can again; beyond this they are dropped [MB]",
                additional_constraints="allowed: [0, 1e6] MB",
                read_only=True,
            ),
        )
        held_mb = self.get_parameter("max_held_mb").value
        if isinstance(held_mb, int) and not isinstance(held_mb, bool):
            held_mb = float(held_mb)
        if not isinstance(held_mb, float) or not 0.0 <= held_mb <= 1.0e6:
            raise RecorderError(
                f"parameter 'max_held_mb' = {held_mb!r} is out of range: must be in [0, 1e6] MB"
            )
        self.max_held_bytes = int(held_mb * 1e6)
        self.declare_parameter(
            "queue_depth",
            DEFAULT_QUEUE_DEPTH,
            ParameterDescriptor(
                description="messages per topic the recorder's subscriptions queue while it is "
                "busy (its middleware takes them meanwhile)",
                additional_constraints=f"allowed: [{RECORD_DEPTH}, 1000000]",
                read_only=True,
            ),
        )
        depth = self.get_parameter("queue_depth").value
        if (
            isinstance(depth, bool)
            or not isinstance(depth, int)
            or not (RECORD_DEPTH <= depth <= 1_000_000)
        ):
            raise RecorderError(
                f"parameter 'queue_depth' = {depth!r} is out of range: must be an integer in "
                f"[{RECORD_DEPTH}, 1000000]"
            )
        self.queue_depth = int(depth)
        return bag_path, topics, split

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
                depth=self.queue_depth,
                reliability=ReliabilityPolicy.RELIABLE
                if reliable
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL
                if latched
                else DurabilityPolicy.VOLATILE,
            )
            self._subscribe(topic, type_name, qos)
            self.writer.add_topic(topic, type_name, [_qos_to_rosbags(q) for q in qos_list[:1]])

    def _make_callback(self, topic: str) -> Callable[[bytes], None]:
        clock = self.get_clock()

        def cb(data: bytes) -> None:
            self._buffer.append((topic, clock.now().nanoseconds, data))
            self.counts[topic] += 1
            now = time.monotonic()
            if now - self._last_rotate >= 2.0 * self._split_s:
                self._rotate()
            if now - self._last_diagnostics >= 2.0 * DIAGNOSTICS_PERIOD_S:
                self._publish_diagnostics()

        return cb

    @property
    def exit_code(self) -> int:
        """The process's exit code at a clean shutdown: 1 once recorded data was lost."""
        lost = self.messages_lost or self.writer.lost or self._held or self._buffer
        return 1 if lost else 0

    def _hold(self, buf: list[tuple[str, int, bytes]]) -> None:
        """Keep a split's messages until they can be written; beyond ``max_held_mb``, drop them."""
        size = sum(len(d) for _, _, d in buf)
        if self._held and self._held_bytes + size > self.max_held_bytes:
            self._drop(buf, "the messages held in memory reached max_held_mb")
            return
        self._held.append(buf)
        self._held_bytes += size

    def _drop(self, buf: list[tuple[str, int, bytes]], why: str) -> None:
        self.messages_lost += len(buf)
        first, last = _data_time(buf, first=True), _data_time(buf)
        if first is not None and last is not None:
            a, b = self.lost_span or (first, last)
            self.lost_span = (min(a, first), max(b, last))
        self.get_logger().error(
            f"dropped {len(buf)} messages that could not be written to {self.writer.path} "
            f"({why}); {self.messages_lost} lost so far",
            throttle_duration_sec=5.0,
        )

    def _rotate(self) -> None:
        self._last_rotate = time.monotonic()
        buf, self._buffer = self._buffer, []
        lost_before = len(self.writer.lost)
        if buf:
            self._hold(buf)
        t_end = time.monotonic() + MAX_WRITE_S
        while self._held and time.monotonic() < t_end:
            # what waits is written as one split (a split costs about as much again in its
            # metadata as in its data: catching up split by split starved the subscriptions)
            count, size = 0, 0
            for b in self._held:
                if count and size + sum(len(d) for _, _, d in b) > MERGE_BYTES:
                    break
                count += 1
                size += sum(len(d) for _, _, d in b)
            split = [m for b in self._held[:count] for m in b]
            if self._failing_since is not None and self._no_room_for(split):
                break  # the disk is still full: no attempt that would fill it again
            try:
                self.writer.write_segment(split)
            except Exception as exc:  # disk full, a size limit, folder gone: hold, say so
                self._write_failed(exc, split)
                break
            del self._held[:count]
            self._held_bytes -= size
            self.messages_written += len(split)
            t = _data_time(split)
            if t is not None:
                self._written_t = t
            if self._failing_since is not None:
                self.get_logger().info(
                    f"writing {self.writer.path} again after "
                    f"{time.monotonic() - self._failing_since:.1f} s of write failures "
                    f"({self.messages_lost} messages lost)"
                )
                self._failing_since = None
                self.write_error = ""
        if not self._held and self.writer.metadata_error:
            self.writer.retry_metadata()
        if not self.writer.metadata_error:
            self.last_data_time = self._written_t
        if len(self.writer.lost) > lost_before:
            self.get_logger().error(
                f"split(s) {', '.join(self.writer.lost[lost_before:])} of {self.writer.path} were "
                "deleted while recording; metadata.yaml now lists only the splits that remain"
            )
        state = self._state()
        if (state[0], state[1]) != self._reported:
            self._publish_diagnostics()

    def _no_room_for(self, split: list[tuple[str, int, bytes]]) -> bool:
        """The file system says the split cannot fit (not checked for a size limit: EFBIG)."""
        if self.write_error != os.strerror(errno.ENOSPC):
            return False
        free = self.writer.free_bytes()
        need = sum(len(d) for _, _, d in split) + SPLIT_OVERHEAD_BYTES
        return free is not None and free < need

    def _write_failed(self, exc: BaseException, split: list[tuple[str, int, bytes]]) -> None:
        self.write_failures += 1
        first = self._failing_since is None
        if first:
            self._failing_since = time.monotonic()
        self.write_error = _reason(exc)
        log = self.get_logger()
        message = (
            f"cannot write the bag {self.writer.path}: {self.write_error}; it holds the data "
            f"up to t = {self._t_text(self.last_data_time)} s; holding "
            f"{sum(len(b) for b in self._held)} messages ({self._held_bytes / 1e6:.1f} MB) in "
            "memory until it can"
        )
        if first:
            log.error(message)
        else:
            log.error(message, throttle_duration_sec=10.0)

    @staticmethod
    def _t_text(t: float | None) -> str:
        return "-" if t is None else f"{t:.3f}"

    def _state(self) -> tuple[int, str, dict[str, str]]:
        """The recorder's status: level, message, values (docs/interfaces.md, "Recorder")."""
        held = sum(len(b) for b in self._held)
        kept = self._t_text(self.last_data_time)
        deleted = len(self.writer.lost)
        if self.write_error or self.writer.metadata_error:
            level = ERROR
            why = self.write_error or f"metadata.yaml: {self.writer.metadata_error}"
            message = (
                f"cannot write the bag: {why}; the bag holds the data up to t = {kept} s; "
                f"{held} messages held in memory"
                + (f", {self.messages_lost} lost" if self.messages_lost else "")
            )
        elif self.messages_lost or deleted:
            level = WARN
            parts = []
            if self.messages_lost:
                span = (
                    f" (data from t = {self.lost_span[0]:.3f} to {self.lost_span[1]:.3f} s)"
                    if self.lost_span
                    else ""
                )
                parts.append(f"{self.messages_lost} messages could not be written{span}")
            if deleted:
                parts.append(f"{deleted} split(s) deleted while recording")
            message = "recording, but the record is incomplete: " + "; ".join(parts)
        else:
            level = OK
            message = "recording"
        lost_a, lost_b = self.lost_span or (math.nan, math.nan)
        free = self.writer.free_bytes()
        values = {
            "bag_path": str(self.writer.path),
            "splits_written": str(self.writer.segment),
            "messages_written": str(self.messages_written),
            "bytes_written": str(self.writer.bytes_written),
            "last_data_time_s": "-"
            if self.last_data_time is None
            else f"{self.last_data_time:.6f}",
            "messages_held": str(held),
            "bytes_held": str(self._held_bytes),
            "messages_lost": str(self.messages_lost),
            "lost_data_from_s": f"{lost_a:.6f}",
            "lost_data_to_s": f"{lost_b:.6f}",
            "splits_deleted": str(deleted),
            "write_failures": str(self.write_failures),
            "write_error": self.write_error or self.writer.metadata_error,
            "free_bytes": "" if free is None else str(free),
        }
        return level, message, values

    def _publish_diagnostics(self) -> None:
        self._last_diagnostics = time.monotonic()
        level, message, values = self._state()
        self._reported = (level, message)
        arr = DiagnosticArray(
            status=[
                DiagnosticStatus(
                    level=level.to_bytes(1, "little"),
                    name=RECORDER_STATUS_NAME,
                    message=message,
                    hardware_id=RECORDER_HARDWARE_ID,
                    values=[KeyValue(key=k, value=v) for k, v in values.items()],
                )
            ]
        )
        arr.header.stamp = self.get_clock().now().to_msg()
        # the context may be shutting down (the last split is written after it)
        with contextlib.suppress(Exception):
            self.pub_diag.publish(arr)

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
    if hasattr(signal, "SIGXFSZ"):  # a file-size limit is a write error to report, not the end
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    # the events executor: a third of the CPU a message of rclpy's default executor, which
    # rebuilt its wait set of every subscription for each message (docs/performance.md)
    return run_node(
        RecorderNode,
        NODE_RECORDER,
        (RecorderError,),
        args,
        before_destroy=_finish,
        executor_factory=EventsExecutor,
    )


if __name__ == "__main__":
    sys.exit(main())
