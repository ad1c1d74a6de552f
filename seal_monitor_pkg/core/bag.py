"""A recorded rig run as the offline tools see it: rosbag2 bags read with ``rosbags`` (no ROS).

Two ways to read a bag:

* :func:`scan_bag` streams it: the bag's header (topics, storage, damaged splits) in a
  :class:`BagRun` without blocks, then every block in recorded order, one at a time, while the
  recorded alarms and the seal's roughness and clearance are collected. The report and
  ``seal-rig analyze`` read bags this way, in memory that does not grow with the recording.
* :func:`read_bag` holds the whole run in memory (every block, every alarm and diagnostic);
  for tests and short bags.

:class:`BlockBagWriter` writes a bag of block streams without ROS (tests, benchmarks).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_typestore

from seal_sim_pkg.interface.bags import RigBag, open_bag
from seal_sim_pkg.interface.blocks import BlockFormatError, block_from_cdr, unpack_block
from seal_sim_pkg.interface.contract import (
    BLOCK_KIND,
    BLOCK_ROW_LABEL,
    CONTACT_CHANNELS,
    CONTACT_FORCE_THRESHOLD_N,
    METER_CHANNELS,
    METER_KIND,
    SIMULATOR_HARDWARE_ID,
    TILT_CHANNELS,
    TOPIC_ALARM,
    TOPIC_CONTACT,
    TOPIC_DIAGNOSTICS,
    TOPIC_FILM,
    TOPIC_METERS,
    TOPIC_TILT,
    TOPIC_TRUTH,
    TOPIC_TYPES,
    absolute,
    film_channels,
)

from .analyser import block_problem

__all__ = [
    "BAG_BLOCK_TOPICS",
    "ENVELOPE_BINS",
    "TAIL_SAMPLES",
    "BagRun",
    "BagSource",
    "BlockBagWriter",
    "Decimated",
    "Envelope",
    "RunDigest",
    "Tail",
    "TiltSpan",
    "bin_samples",
    "digest_for",
    "has_block",
    "opened_bag",
    "read_bag",
    "scan_bag",
    "scan_seal_reports",
    "serialize_block",
    "tilt_span",
]

#: absolute block topic in a bag -> the monitor core's name for it
BAG_BLOCK_TOPICS = {absolute(topic): kind for topic, kind in BLOCK_KIND.items()}
BAG_BLOCK_TOPICS[absolute(TOPIC_METERS)] = METER_KIND  # optional: bags before it have none
#: the message type of the block streams
_BLOCK_TYPE = "std_msgs/msg/Float64MultiArray"
#: envelopes hold at most about this many bins (whole revolutions each; merged pairwise when a
#: run outgrows them); the report's figures are 1100 px wide
ENVELOPE_BINS = 4000
#: samples kept of the end of each stream (zoom windows, the orbit of the last 50 revolutions):
#: 12.8 s at 20480 Hz, 50 revolutions down to 25 rad/s
TAIL_SAMPLES = 2**18


#: a bag folder, or a bag already open (:func:`~seal_sim_pkg.interface.bags.open_bag`)
BagSource = str | Path | RigBag


@contextlib.contextmanager
def opened_bag(source: BagSource) -> Iterator[RigBag]:
    """The bag of ``source``: opened here and closed after, or the open one, left open.

    Opening a bag reads the summary of every split (about 2 ms a split: 7 s for the 3600 splits
    of a one-hour recording), so the readers that look at one bag in turn share one opening.
    """
    if isinstance(source, RigBag):
        yield source
        return
    with open_bag(source) as bag:
        yield bag


@dataclass
class BagRun:
    """What a bag holds, in data time."""

    blocks: dict[str, list[tuple[tuple[str, ...], np.ndarray]]] = field(default_factory=dict)
    order: list[tuple[str, int]] = field(default_factory=list)  # (kind, index) in recorded order
    alarms: list[dict[str, Any]] = field(default_factory=list)  # recorded /seal/contact_alarm
    diagnostics: list[dict[str, Any]] = field(default_factory=list)
    topics: dict[str, dict[str, Any]] = field(default_factory=dict)  # name -> {msgtype, count, qos}
    storage: str = ""
    version: int = 0
    #: damaged splits that could not be read, with the recording time they covered
    damaged: list[str] = field(default_factory=list)
    #: messages in the readable splits that did not deserialise or unpack
    undecodable: int = 0
    #: the recorded ground truth (seal/truth): one mapping of its values per span of blocks in the
    #: same state (contact, faults, shaft speed, scenario step)
    truth: list[dict[str, str]] = field(default_factory=list)

    def series(self, kind: str) -> tuple[tuple[str, ...], np.ndarray]:
        """Channels and all rows of one stream kind ("tilt", "film", "contact"), concatenated.

        Only the blocks the analyser can use, in the layout of the first of them.
        """
        parts = [
            (ch, a) for ch, a in self.blocks.get(kind, []) if block_problem(kind, ch, a) is None
        ]
        if not parts:
            return (), np.empty((0, 0))
        channels = parts[0][0]
        return channels, np.concatenate([a for ch, a in parts if ch == channels])


def _status_dict(st: Any, stamp_ns: int) -> dict[str, Any]:
    return {
        "stamp_ns": stamp_ns,
        "name": st.name,
        "hardware_id": st.hardware_id,
        "level": int(st.level),
        "message": st.message,
        "values": {kv.key: kv.value for kv in st.values},
    }


#: what must be equal for consecutive truth records to merge (see :func:`_add_truth`)
_TRUTH_STATE_KEYS = ("contact", "faults", "scenario_step")
#: shaft speeds within this fraction of each other merge (a ramp: one record per 0.1 %)
_TRUTH_SPEED_REL = 1e-3


def _truth_float(rec: dict[str, str], key: str) -> float:
    try:
        return float(rec.get(key, "nan"))
    except ValueError:
        return math.nan


def _add_truth(truth: list[dict[str, str]], rec: dict[str, str]) -> None:
    """Append a truth record, merged into the last one when it continues it in the same state.

    The simulator publishes one record per block (100 a second); a long recording would hold
    millions. A record merges into the last when it follows it in data time (its start within
    half a block of the last one's end: not after a restart or a gap), with the same contact
    flag, faults and scenario step and a shaft speed within 0.1 %: the span keeps ``t_start_s``
    of the first, ``t_end_s`` of the last, the extremes of the force and film over the span
    and its duration-weighted ``contact_time_fraction``. Memory grows with the changes, not the
    run; the report draws the spans.
    """
    if truth:
        last = truth[-1]
        t0, t1 = _truth_float(rec, "t_start_s"), _truth_float(rec, "t_end_s")
        l0, l1 = _truth_float(last, "t_start_s"), _truth_float(last, "t_end_s")
        n_last, n_rec = (
            _truth_float(last, "shaft_speed_rad_s"),
            _truth_float(rec, "shaft_speed_rad_s"),
        )
        follows = 0.0 <= t0 - l1 <= 0.5 * (t1 - t0)
        same_speed = abs(n_rec - n_last) <= _TRUTH_SPEED_REL * max(abs(n_last), 1.0) or (
            math.isnan(n_rec) and math.isnan(n_last)
        )
        if follows and same_speed and all(last.get(k) == rec.get(k) for k in _TRUTH_STATE_KEYS):
            d_last, d_rec = l1 - l0, t1 - t0
            f_last = _truth_float(last, "contact_time_fraction")
            f_rec = _truth_float(rec, "contact_time_fraction")
            if d_last + d_rec > 0.0 and math.isfinite(f_last) and math.isfinite(f_rec):
                frac = (f_last * d_last + f_rec * d_rec) / (d_last + d_rec)
                last["contact_time_fraction"] = f"{frac:.4f}"
            last["t_end_s"] = rec.get("t_end_s", last.get("t_end_s", ""))
            for key, worst in (
                ("contact_force_max_N", max),
                ("h_min_over_sigma_min", min),
                ("h_min_over_C0_min", min),
            ):
                if key in last and key in rec:
                    with contextlib.suppress(ValueError):  # a malformed value stays as it was
                        last[key] = str(worst(float(last[key]), float(rec[key])))
            return
    truth.append(rec)


def _alarm_state(alarm: dict[str, Any]) -> tuple[int, bool]:
    """What the offline tools read of a recorded alarm: its level, and whether it is a stall."""
    return alarm["level"], alarm["message"].startswith("no data")


def scan_bag(
    path: BagSource, run: BagRun | None = None, *, keep_diagnostics: bool = True
) -> Iterator[tuple[str, tuple[str, ...], np.ndarray]]:
    """Stream a rig bag: yields (kind, channels, rows) of every block in recorded order.

    ``run`` (a new :class:`BagRun` if None) receives the bag's header when the generator starts
    (topics, storage, version, damaged splits), and as the stream goes on the recorded alarms,
    the diagnostics and the count of undecodable messages; its ``blocks`` stay empty. With
    ``keep_diagnostics=False`` only the first simulator status that reports the seal's
    roughness and clearance is kept (what :func:`~seal_monitor_pkg.core.offline.recorded_seal`
    reads), and of the monitor's alarms (5 a second) those that change the level or the stall
    flag and the first that names the seal (what the live timeline and ``recorded_seal``
    read): both would grow with the recording. The truth is kept as spans (:func:`_add_truth`).
    ``rows`` may be a read-only view of the message. A damaged bag is salvaged split by split;
    raises :class:`~seal_sim_pkg.interface.bags.BagError` when nothing can be read.
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    run = BagRun() if run is None else run
    alarm_topic = absolute(TOPIC_ALARM)
    truth_topic = absolute(TOPIC_TRUTH)
    seal_keys = {"surface_sigma_m", "clearance_m"}
    have_seal = have_alarm_seal = False
    with opened_bag(path) as bag:
        run.storage, run.version = bag.storage, bag.version
        run.damaged = [d.describe() for d in bag.damaged]
        for topic, info in bag.topics.items():
            run.topics[topic] = {
                "msgtype": info.msgtype,
                "count": info.count,
                "qos": info.qos,
                "msgdef": info.msgdef,
                "rihs01": info.digest,
            }
        wanted = [*BAG_BLOCK_TOPICS, alarm_topic, truth_topic, TOPIC_DIAGNOSTICS]
        for topic, msgtype, ts, raw in bag.messages(wanted):
            if topic in BAG_BLOCK_TOPICS and msgtype == _BLOCK_TYPE:
                block = block_from_cdr(raw)  # the common case, without deserialising
                if block is not None:
                    yield BAG_BLOCK_TOPICS[topic], *block
                    continue
            try:
                msg: Any = store.deserialize_cdr(raw, msgtype)
            except Exception:  # a message that does not deserialise is skipped
                run.undecodable += 1
                continue
            if topic in BAG_BLOCK_TOPICS:
                try:
                    channels, rows = unpack_block(msg)
                except BlockFormatError:
                    run.undecodable += 1
                    continue
                yield BAG_BLOCK_TOPICS[topic], channels, rows
            elif topic == truth_topic:
                _add_truth(run.truth, {kv.key: kv.value for kv in msg.values})
            elif topic == alarm_topic:
                alarm = {
                    "stamp_ns": ts,
                    "level": int(msg.level),
                    "message": msg.message,
                    "values": {kv.key: kv.value for kv in msg.values},
                }
                names_seal = seal_keys <= set(alarm["values"])
                if (
                    keep_diagnostics
                    or not run.alarms
                    or _alarm_state(alarm) != _alarm_state(run.alarms[-1])
                    or (names_seal and not have_alarm_seal)
                ):
                    run.alarms.append(alarm)
                have_alarm_seal = have_alarm_seal or names_seal
            elif keep_diagnostics:
                run.diagnostics.extend(_status_dict(st, ts) for st in msg.status)
            elif not have_seal:
                for st in msg.status:
                    d = _status_dict(st, ts)
                    v = d["values"]
                    if d["hardware_id"] == SIMULATOR_HARDWARE_ID and {
                        "surface_sigma_m",
                        "clearance_m",
                    } <= set(v):
                        run.diagnostics.append(d)
                        have_seal = True
                        break


def scan_seal_reports(path: BagSource) -> BagRun:
    """The recorded alarms and simulator reports that can name the seal's sigma and C0.

    A :class:`BagRun` with no blocks: the alarms up to the first that carries
    ``surface_sigma_m`` and ``clearance_m`` (the monitor reports them from its start, and
    :func:`~seal_monitor_pkg.core.offline.recorded_seal` takes the first such alarm over any
    simulator report), and the first simulator status that carries them. Reads the alarm and
    diagnostics topics only, and stops at that alarm.
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    run = BagRun()
    alarm_topic = absolute(TOPIC_ALARM)
    keys = {"surface_sigma_m", "clearance_m"}
    with opened_bag(path) as bag:
        for topic, msgtype, ts, raw in bag.messages([alarm_topic, TOPIC_DIAGNOSTICS]):
            try:
                msg: Any = store.deserialize_cdr(raw, msgtype)
            except Exception:  # counted by the main pass
                continue
            if topic == alarm_topic:
                values = {kv.key: kv.value for kv in msg.values}
                run.alarms.append(
                    {
                        "stamp_ns": ts,
                        "level": int(msg.level),
                        "message": msg.message,
                        "values": values,
                    }
                )
                if keys <= set(values):
                    break
            elif not run.diagnostics:
                for st in msg.status:
                    d = _status_dict(st, ts)
                    if d["hardware_id"] == SIMULATOR_HARDWARE_ID and keys <= set(d["values"]):
                        run.diagnostics.append(d)
                        break
    return run


@dataclass
class TiltSpan:
    """Where the usable tilt stream of a bag starts and ends (what the steady window needs)."""

    channels: tuple[str, ...]  #: the layout of the first usable tilt block
    t_first: float  #: data time of its first sample (s)
    t_last: float  #: data time of the last sample of the last usable block of that layout (s)
    dt: float  #: sample spacing of the first block (s)
    shaft_speed: float  #: mean shaft speed over the last usable block (rad/s; nan if unknown)


def _usable_tilt(
    store: Any, raw: bytes, msgtype: str, channels: tuple[str, ...] | None
) -> tuple[tuple[str, ...], np.ndarray] | None:
    try:
        ch, rows = unpack_block(store.deserialize_cdr(raw, msgtype))
    except Exception:  # undecodable: the main pass counts it
        return None
    if block_problem("tilt", ch, rows) is not None or (channels is not None and ch != channels):
        return None
    return ch, rows


def tilt_span(path: BagSource) -> TiltSpan | None:
    """The first and the last usable tilt block of a bag, read without the rest (None if none).

    "Usable" as :meth:`BagRun.series` has it: no block problem, the layout of the first usable
    block. The last one is looked for in the last 2 s of the recording, then 16 s, ... .
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    topic = absolute(TOPIC_TILT)
    with opened_bag(path) as bag:
        first = None
        for _, msgtype, _, raw in bag.messages([topic]):
            first = _usable_tilt(store, raw, msgtype, None)
            if first is not None:
                break
        if first is None:
            return None
        channels, rows = first
        t = rows[:, 0]
        dt = float(t[1] - t[0]) if t.size > 1 else 0.0
        end = bag.end_time_ns
        window = 2_000_000_000
        last = None
        while last is None:
            start = end - window
            for _, msgtype, _, raw in bag.messages([topic], start=max(start, 0)):
                got = _usable_tilt(store, raw, msgtype, channels)
                if got is not None:
                    last = got
            if start <= 0:
                break
            window *= 8
        _, tail = last if last is not None else first
        speed = math.nan
        if tail.shape[0] > 1 and tail[-1, 0] > tail[0, 0]:
            ang = np.unwrap(tail[:, channels.index("shaft_angle")])
            speed = float((ang[-1] - ang[0]) / (tail[-1, 0] - tail[0, 0]))
        return TiltSpan(channels, float(t[0]), float(tail[-1, 0]), dt, speed)


def bin_samples(dt: float, speed: float, span_s: float) -> int:
    """Samples per envelope bin: one revolution at ``speed`` (1000 rad/s if unknown).

    Widened to whole revolutions so that a run of ``span_s`` fills at most ENVELOPE_BINS bins.
    """
    if not dt > 0.0:
        return 1
    speed = abs(speed) if math.isfinite(speed) and speed != 0.0 else 1000.0
    k = max(1, round(2.0 * math.pi / speed / dt))
    revs = span_s / dt / k
    return k * max(1, math.ceil(revs / ENVELOPE_BINS))


def digest_for(span: TiltSpan | None) -> RunDigest:
    """The digest of a bag of that tilt span: the steady window its second half of data time."""
    if span is None:
        return RunDigest(math.inf, 1)
    return RunDigest(
        0.5 * (span.t_first + span.t_last),
        bin_samples(span.dt, span.shaft_speed, span.t_last - span.t_first),
    )


def has_block(path: BagSource, kind: str) -> bool:
    """Whether the bag holds a decodable block of stream ``kind`` (reads up to the first one)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    topic = next(t for t, k in BAG_BLOCK_TOPICS.items() if k == kind)
    with opened_bag(path) as bag:
        for _, msgtype, _, raw in bag.messages([topic]):
            try:
                unpack_block(store.deserialize_cdr(raw, msgtype))
            except Exception:  # undecodable or not a block: look further
                continue
            return True
    return False


def read_bag(path: str | Path) -> BagRun:
    """Read a whole rig bag into memory with the Jazzy type store (see :func:`scan_bag`).

    Raises :class:`~seal_sim_pkg.interface.bags.BagError` when nothing can be read.
    """
    run = BagRun()
    for kind, channels, rows in scan_bag(path, run):
        run.blocks.setdefault(kind, []).append((channels, np.array(rows)))
        run.order.append((kind, len(run.blocks[kind]) - 1))
    return run


# ---------------------------------------------------------------------- bounded digests of a run
class Envelope:
    """Minimum and maximum of a trace in bins of ``bin_samples`` consecutive samples.

    Bins are merged pairwise (and ``bin_samples`` doubled) whenever there are more than
    2 x ``max_bins``, so the memory is bounded whatever the length of the trace. ``t`` of a
    bin is the mean sample time of its samples (as the report has always drawn it). The last,
    incomplete bin is not reported (nor was it).
    """

    def __init__(self, bin_samples: int, max_bins: int = ENVELOPE_BINS) -> None:
        self.bin_samples = max(1, int(bin_samples))
        self.max_bins = max_bins
        self._t: list[np.ndarray] = []
        self._lo: list[np.ndarray] = []
        self._hi: list[np.ndarray] = []
        self._bins = 0
        self._part_t: list[np.ndarray] = []
        self._part_y: list[np.ndarray] = []
        self._part_n = 0
        self.samples = 0

    def add(self, t: np.ndarray, y: np.ndarray) -> None:
        """Append samples (times ``t``, values ``y``)."""
        self.samples += t.size
        k = self.bin_samples
        if self._part_n:
            need = k - self._part_n
            self._part_t.append(t[:need])
            self._part_y.append(y[:need])
            self._part_n += min(need, t.size)
            t, y = t[need:], y[need:]
            if self._part_n < k:
                return
            pt, py = np.concatenate(self._part_t), np.concatenate(self._part_y)
            self._push(pt[None, :].mean(axis=1), py.min(keepdims=True), py.max(keepdims=True))
            self._part_t, self._part_y, self._part_n = [], [], 0
        m = (t.size // k) * k
        if m:
            tt, yy = t[:m].reshape(-1, k), y[:m].reshape(-1, k)
            self._push(tt.mean(axis=1), yy.min(axis=1), yy.max(axis=1))
        if m < t.size:
            self._part_t, self._part_y = [t[m:].copy()], [y[m:].copy()]
            self._part_n = t.size - m

    def _push(self, t: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        self._t.append(t)
        self._lo.append(lo)
        self._hi.append(hi)
        self._bins += t.size
        if self._bins > 2 * self.max_bins:
            self._merge()
        elif len(self._t) >= 64:  # one array per block would cost more than the bins themselves
            self._t, self._lo, self._hi = ([a] for a in self.bins())

    def _merge(self) -> None:
        t, lo, hi = self.bins()
        n = (t.size // 2) * 2
        # an odd last bin becomes the start of the next, wider one: its samples are gone, so it
        # is kept as a bin of its own (one bin at the merge point is half as wide)
        self._t = [0.5 * (t[:n:2] + t[1:n:2]), t[n:]]
        self._lo = [np.minimum(lo[:n:2], lo[1:n:2]), lo[n:]]
        self._hi = [np.maximum(hi[:n:2], hi[1:n:2]), hi[n:]]
        self._bins = n // 2 + (t.size - n)
        self.bin_samples *= 2  # the pending samples go on into a bin of the new width

    def bins(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, min, max) of the complete bins."""
        if not self._t:
            return np.empty(0), np.empty(0), np.empty(0)
        return np.concatenate(self._t), np.concatenate(self._lo), np.concatenate(self._hi)


class Tail:
    """The last ``capacity`` rows of a stream's chosen columns (a ring buffer).

    Kept column by column (each column a ring of its own): a block's channels go in without
    being stacked into rows first.
    """

    def __init__(self, columns: int, capacity: int = TAIL_SAMPLES) -> None:
        self._buf = np.empty((columns, capacity))
        self._n = 0  # rows written in all
        self.capacity = capacity

    def add(self, rows: np.ndarray) -> None:
        """Append rows (N x columns)."""
        self.add_columns(*np.asarray(rows).T)

    def add_columns(self, *columns: np.ndarray) -> None:
        """Append the columns of N rows, one 1-D array each, in column order."""
        cap = self.capacity
        n = min(columns[0].shape[0], cap)
        i = self._n % cap
        first = min(n, cap - i)
        for buf, col in zip(self._buf, columns, strict=True):
            col = col[-cap:]
            buf[i : i + first] = col[:first]
            if first < n:
                buf[: n - first] = col[first:]
        self._n += n

    def rows(self) -> np.ndarray:
        """The kept rows, oldest first."""
        cap = self.capacity
        if self._n <= cap:
            return self._buf[:, : self._n].T.copy()
        i = self._n % cap
        return np.concatenate((self._buf[:, i:], self._buf[:, :i]), axis=1).T.copy()


class Decimated:
    """Rows of a slow stream in bounded memory: every row until ``capacity``, then every 2nd, ...

    When full, every other kept row is dropped and the stride doubles, so the kept rows stay
    evenly spaced over the whole run (the meters are smooth at the report's resolution).
    """

    def __init__(self, columns: int, capacity: int = 8192) -> None:
        self.capacity = capacity
        self.stride = 1
        self._rows: list[np.ndarray] = []
        self._kept = 0
        self._seen = 0  # rows offered in all
        self._columns = columns

    def add(self, rows: np.ndarray) -> None:
        """Append rows (N x columns), keeping every ``stride``-th row of the stream."""
        idx = np.arange(self._seen, self._seen + rows.shape[0])
        self._seen += rows.shape[0]
        keep = rows[idx % self.stride == 0]
        if keep.shape[0]:
            self._rows.append(np.array(keep, dtype=float))
            self._kept += keep.shape[0]
        if self._kept > self.capacity:
            kept = self.rows()[::2]
            self._rows, self._kept = [kept], kept.shape[0]
            self.stride *= 2

    def rows(self) -> np.ndarray:
        """The kept rows, oldest first."""
        if not self._rows:
            return np.empty((0, self._columns))
        if len(self._rows) > 1:
            self._rows = [np.concatenate(self._rows)]
        return self._rows[0]


class RunDigest:
    """What the summary and the report need of a run's block streams, in bounded memory.

    Fed with every block in recorded order (:meth:`add`); keeps, per stream, only the blocks of
    the layout of its first usable block (as :meth:`BagRun.series` concatenates them), and of
    those: sample counts and the first and last sample times; over the steady window
    (t >= ``window_start_s``, data time of the tilt stream): the h_min extremes, the contact
    force maximum and the samples above the contact threshold; the first contact sample; the
    envelopes of h_min and of the axial contact force in bins of ``bin_samples``; the last
    :data:`TAIL_SAMPLES` of (t, gamma_xi, gamma_eta), (t, h_min) and (t, f_z); the meter stream
    (when the bag has it) decimated to a few thousand rows in :data:`METER_CHANNELS` order
    (:class:`Decimated`; a channel a block lacks is NaN), and its steady-window means and maxima.
    """

    def __init__(self, window_start_s: float, bin_samples: int) -> None:
        self.window_start_s = window_start_s
        self.channels: dict[str, tuple[str, ...]] = {}
        self.samples = {"tilt": 0, "film": 0, "contact": 0, METER_KIND: 0}
        self.t_first: dict[str, float] = {}
        self.t_last: dict[str, float] = {}
        self.h_min_window = (math.inf, -math.inf)
        self.contact_window_max = -math.inf
        self.contact_window_above = 0
        self.contact_window_samples = 0
        self.contact_onset_s: float | None = None
        self.h_envelope = Envelope(bin_samples)
        self.f_envelope = Envelope(bin_samples)
        self.tilt_tail = Tail(3)
        self.film_tail = Tail(2)
        self.contact_tail = Tail(2)
        self.meters = Decimated(len(METER_CHANNELS))
        #: steady window of the meters: sums, maxima and sample count per channel
        self.meter_window_sum = np.zeros(len(METER_CHANNELS))
        self.meter_window_max = np.full(len(METER_CHANNELS), -math.inf)
        self.meter_window_samples = 0

    def add(
        self,
        kind: str,
        channels: tuple[str, ...],
        rows: np.ndarray,
        problem: str | bool | None = True,
    ) -> None:
        """One block as recorded (unusable blocks and other layouts are skipped).

        ``problem``: the block's :func:`~seal_monitor_pkg.core.analyser.block_problem` when the
        caller has it (the analyser just judged the block), else True (judged here).
        """
        if problem is True:
            problem = block_problem(kind, channels, rows)
        if kind not in self.samples or problem is not None:
            return
        first = self.channels.setdefault(kind, channels)
        if channels != first or rows.shape[0] == 0:
            return
        t = rows[:, 0]
        self.samples[kind] += t.size
        self.t_first.setdefault(kind, float(t[0]))
        self.t_last[kind] = float(t[-1])
        # the block's samples in the steady window (t >= window_start_s; t increases): none,
        # all, or from the first one on (a mask only in the block that straddles its start)
        ws = self.window_start_s
        some = bool(t[-1] >= ws)
        sel: slice | np.ndarray = slice(None) if t[0] >= ws or not some else t >= ws
        if kind == "tilt":
            self.tilt_tail.add_columns(
                t, rows[:, channels.index("gamma_xi")], rows[:, channels.index("gamma_eta")]
            )
        elif kind == METER_KIND:
            rows = np.column_stack(
                [
                    rows[:, channels.index(c)] if c in channels else np.full(t.size, math.nan)
                    for c in METER_CHANNELS
                ]
            )
            self.meters.add(rows)
            if some:
                self.meter_window_sum += rows[sel].sum(axis=0)
                self.meter_window_max = np.fmax(self.meter_window_max, rows[sel].max(axis=0))
                self.meter_window_samples += rows[sel].shape[0]
        elif kind == "film":
            h = rows[:, channels.index("h_min")]
            if some:
                lo, hi = self.h_min_window
                self.h_min_window = (min(lo, float(h[sel].min())), max(hi, float(h[sel].max())))
            self.h_envelope.add(t, h)
            self.film_tail.add_columns(t, h)
        else:
            f = rows[:, channels.index("f_z")]
            above = f > CONTACT_FORCE_THRESHOLD_N
            if self.contact_onset_s is None and above.any():
                self.contact_onset_s = float(t[int(np.argmax(above))])
            if some:
                self.contact_window_max = max(self.contact_window_max, float(f[sel].max()))
                self.contact_window_above += int(np.count_nonzero(above[sel]))
                self.contact_window_samples += f[sel].shape[0]
            self.f_envelope.add(t, f)
            self.contact_tail.add_columns(t, f)


def serialize_block(store: Any, channels: tuple[str, ...], rows: np.ndarray) -> bytes:
    """A block (rows N x C of ``channels``) as a serialized ``std_msgs/msg/Float64MultiArray``."""
    t = store.types
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    n, c = rows.shape
    dim = t["std_msgs/msg/MultiArrayDimension"]
    layout = t["std_msgs/msg/MultiArrayLayout"](
        dim=[dim(BLOCK_ROW_LABEL, n, n * c), dim(",".join(channels), c, c)], data_offset=0
    )
    msg = t["std_msgs/msg/Float64MultiArray"](layout=layout, data=rows.ravel())
    return bytes(store.serialize_cdr(msg, "std_msgs/msg/Float64MultiArray"))


class BlockBagWriter:
    """Writes a rosbag2 MCAP bag of the rig's block streams without ROS (tests, benchmarks).

    The messages are those the simulator publishes (``std_msgs/msg/Float64MultiArray`` blocks
    of the layout of :mod:`seal_sim_pkg.interface.blocks`, ``/diagnostics`` with the
    simulator's seal report); bag timestamps are the blocks' data time. One storage file.
    """

    def __init__(self, path: str | Path, n_probes: int = 3) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.store = get_typestore(Stores.ROS2_JAZZY)
        self.film_channels = film_channels(n_probes)
        self._writer = Writer(Path(path), version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._conn = {
            topic: self._writer.add_connection(topic, TOPIC_TYPES[topic], typestore=self.store)
            for topic in (
                absolute(TOPIC_TILT),
                absolute(TOPIC_FILM),
                absolute(TOPIC_CONTACT),
                TOPIC_DIAGNOSTICS,
                absolute(TOPIC_ALARM),
                absolute(TOPIC_TRUTH),
            )
        }

    def _block(self, channels: tuple[str, ...], rows: np.ndarray) -> bytes:
        return serialize_block(self.store, channels, rows)

    def write_series(self, t: np.ndarray, data: dict[str, np.ndarray]) -> None:
        """One block of each stream: sample times ``t`` (s) and the channels by name.

        ``data`` holds shaft_angle (wrapped), gamma_xi, gamma_eta, u_z, h_min, probes (N x P),
        f_z, m_xi, m_eta.
        """
        tilt = np.column_stack([t] + [data[c] for c in TILT_CHANNELS[1:]])
        film = np.column_stack((t, data["h_min"], data["probes"]))
        contact = np.column_stack([t] + [data[c] for c in CONTACT_CHANNELS[1:]])
        self.write_blocks(tilt, film, contact)

    def write_blocks(self, tilt: np.ndarray, film: np.ndarray, contact: np.ndarray) -> None:
        """One block of each stream, given as the rows the streams carry.

        Time first; the columns of TILT_CHANNELS, of the film channels of the probes and of
        CONTACT_CHANNELS. Stamped with the last sample time.
        """
        stamp = round(float(tilt[-1, 0]) * 1e9)
        w, conn = self._writer, self._conn
        w.write(conn[absolute(TOPIC_TILT)], stamp, self._block(TILT_CHANNELS, tilt))
        w.write(conn[absolute(TOPIC_FILM)], stamp, self._block(self.film_channels, film))
        w.write(conn[absolute(TOPIC_CONTACT)], stamp, self._block(CONTACT_CHANNELS, contact))

    def write_meters(self, rows: np.ndarray, channels: tuple[str, ...] = METER_CHANNELS) -> None:
        """One block of the meter stream (rows N x C of ``channels``, time first)."""
        topic = absolute(TOPIC_METERS)
        if topic not in self._conn:  # only bags that have meters get the topic
            self._conn[topic] = self._writer.add_connection(
                topic, TOPIC_TYPES[topic], typestore=self.store
            )
        stamp = round(float(rows[-1, 0]) * 1e9)
        self._writer.write(self._conn[topic], stamp, self._block(channels, np.asarray(rows)))

    def write_seal_report(self, stamp_s: float, surface_sigma: float, clearance: float) -> None:
        """A /diagnostics message with the simulator's report of the seal's sigma and C0 (m)."""
        t = self.store.types
        kv = t["diagnostic_msgs/msg/KeyValue"]
        sec = int(stamp_s)
        header = t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=int((stamp_s - sec) * 1e9)),
            frame_id="",
        )
        status = t["diagnostic_msgs/msg/DiagnosticStatus"](
            level=0,
            name="simulator",
            message="streaming",
            hardware_id=SIMULATOR_HARDWARE_ID,
            values=[kv("surface_sigma_m", repr(surface_sigma)), kv("clearance_m", repr(clearance))],
        )
        msg = t["diagnostic_msgs/msg/DiagnosticArray"](header=header, status=[status])
        raw = self.store.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray")
        self._writer.write(self._conn[TOPIC_DIAGNOSTICS], round(stamp_s * 1e9), bytes(raw))

    def write_status(
        self, topic: str, stamp_s: float, level: int, message: str, values: dict[str, str]
    ) -> None:
        """A ``diagnostic_msgs/msg/DiagnosticStatus`` on ``topic`` (the alarm or the truth)."""
        t = self.store.types
        kv = t["diagnostic_msgs/msg/KeyValue"]
        status = t["diagnostic_msgs/msg/DiagnosticStatus"](
            level=level,
            name=topic,
            message=message,
            hardware_id=SIMULATOR_HARDWARE_ID,
            values=[kv(k, v) for k, v in values.items()],
        )
        raw = self.store.serialize_cdr(status, "diagnostic_msgs/msg/DiagnosticStatus")
        self._writer.write(self._conn[absolute(topic)], round(stamp_s * 1e9), bytes(raw))

    def close(self) -> None:
        """Finish the storage file and metadata.yaml."""
        self._writer.close()

    def __enter__(self) -> BlockBagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
