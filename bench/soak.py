"""Soak: the rig at x1 under random faults, restarts and operating steps, checked against the truth.

    .venv/bin/python bench/soak.py --duration 3600 --out runs/soak      # the hour
    .venv/bin/python bench/soak.py --duration 100 --out runs/soak-short  # what make test runs

Simulator, monitor and recorder run as processes on a private ROS domain (``RigSession``, as
``seal-rig run`` starts them), the simulator paced to wall time, on the seal of the
``speed_excursion`` scenario (set 1, sigma = 0.3 um: a thick film at 1000 rad/s, light contact
below about 850 rad/s, heavy contact above about 1350 rad/s). While it runs, this process:

* injects instrument faults one after another through the simulator's ``instrument_faults``
  parameter: every fault type in turn (a shuffled deck), random channels, streams, settings
  and windows (1-4 s), with 1.5-4 s between them;
* steps the operating point (the shaft speed, 650-1450 rad/s at 150 rad/s^2) every 25-70 s;
* restarts the simulator and the monitor (SIGINT, a new process) at random times, alternately,
  at least 45 s apart, with no fault from 3 s before a restart to 15 s after it;
* samples each node's resident memory (``/proc/<pid>/status``, VmRSS) every 10 s.

At the end it reads the bag back and checks, against the ground truth the simulator recorded in
it (``seal/truth``, one record per block):

* **nothing lost outside the faults**: every block of every simulator run is in the bag, on each
  of the three block streams, except those a ``lost_blocks`` fault on that stream dropped; the
  truth itself has no gap; the meter stream's samples have none but where a ``lost_blocks``
  fault on the meter stream dropped messages;
* **no contact alarm without contact or a fault that says so**: every change of the monitor
  to WARN or ERROR (from its alarm history as recorded) has contact in the truth from 0.05 s
  before it to 3 s after a contact ends (the catalogue's rule), or else a fault named in the
  truth in that window; none is left unexplained;
* **the monitor recovered within its stated times**: after a simulator restart, STALE within
  ``stale_timeout_s`` + 1 s (wall) of the end of its analysis of the old run (a monitor behind
  the stream analyses the last blocks after they were sent), and a level other than STALE by
  the new run's data time ``clock_fault_hold_s`` + 0.1 s (the hold is of data; its wall time is
  reported too); after a monitor restart, its first status and then a level other than STALE
  within 30 s of its start (a node's start-up on a loaded 2-core machine);
* **the blocks' count**: the last record of a run whose blocks did not go out (or blocks out
  without their truth record) as the simulator was stopped are counted apart: the simulator
  sends a block's truth and its data one after the other, and SIGINT can fall between;
* **the alarm history complete**: no sequence number missing, live (this process) or in the bag;
* **memory flat**: the least-squares slope of each node's RSS over each process life (after its
  first minute, or quarter for short runs; lives with at least 5 min, or 30 s, left after it)
  below ``--memory-slope-mb-h``: 30 MB/h for runs of
  half an hour and more; 2000 MB/h for shorter ones, whose minute or two the warm-up dominates
  (the monitor's queues of waiting frames fill during the stream faults), so that they catch only
  gross leaks (a node keeping every message it gets grows by several GB/h).

Prints the results as a table (docs/reliability.md) and writes ``soak.json``; exit code 0 when
every check held, 1 otherwise. The bag is deleted afterwards unless ``--keep-bag`` (an hour is
about 9 GB).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import random
import shutil
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np
import yaml

from seal_monitor_pkg.core.settings import MonitorSettings
from seal_sim_pkg.core.instruments import CHANNEL_FAULTS, STREAM_FAULTS, stream_channels
from seal_sim_pkg.interface.bags import open_bag
from seal_sim_pkg.interface.contract import (
    BLOCK_KIND,
    BLOCK_TOPICS,
    ERROR,
    LEVEL_NAMES,
    NODE_MONITOR,
    NODE_RECORDER,
    NODE_SIMULATOR,
    STALE,
    TOPIC_ALARM,
    TOPIC_ALARM_CHANGES,
    TOPIC_METERS,
    TOPIC_TRUTH,
    WARN,
    absolute,
)
from seal_sim_pkg.interface.files import config_dir, preset_path

SAMPLE_RATE = 20480.0
PRESET = "set1_no_contact"
SIGMA = "3.0e-7"  # the speed_excursion seal
SPEEDS = (650.0, 800.0, 1000.0, 1200.0, 1450.0)
RAMP = 150.0
#: a channel's typical size (SI), for fault settings in proportion to it
SCALE = {
    "shaft_angle": 1.0,
    "gamma_xi": 1e-3,
    "gamma_eta": 1e-3,
    "u_z": 1e-6,
    "h_min": 1e-6,
    "f_z": 1.0,
    "m_xi": 1e-2,
    "m_eta": 1e-2,
    "shaft_speed": 1.0,
    "leakage": 1e-8,
    "friction_torque": 1e-2,
    "friction_power": 1.0,
    "face_temperature": 1.0,
    "coning": 1e-5,
}
FALSE_ALARM_GRACE_S = 3.0  # the catalogue's: an alarm up to 3 s after a contact belongs to it
MONITOR_START_BOUND_S = 30.0
SIM_RESTART_EXTRA_S = 0.1  # two frames beyond the hold, of the new run's data
STALE_EXTRA_S = 1.0
MEMORY_SAMPLE_S = 10.0


# ---------------------------------------------------------------------- faults
def _scale(channel: str) -> float:
    if channel.startswith("probe_"):
        return 1e-6
    return SCALE.get(channel, 1.0)


def _bounded(x: float) -> float:
    return max(-1.0, min(1.0, x))


def random_fault(kind: str, rng: random.Random, longest_s: float = 4.0) -> dict[str, Any]:
    """One fault of ``kind`` with a random channel or streams, window and settings."""
    channels = stream_channels(3)
    streams = list(channels)
    f: dict[str, Any] = {"type": kind, "duration": round(rng.uniform(1.0, longest_s), 2)}
    if kind in ("keyphasor_loss", "double_trigger"):
        f["channel"] = "shaft_angle"
        if kind == "double_trigger":
            f["angle"] = round(rng.uniform(0.5, 5.5), 3)
        return f
    if kind in CHANNEL_FAULTS:
        ch = rng.choice([c for cs in channels.values() for c in cs if c != "shaft_angle"])
        f["channel"] = ch
        s = _scale(ch)
        sign = rng.choice((-1.0, 1.0))
        if kind == "bias":
            f["offset"] = _bounded(sign * rng.uniform(0.5, 2.0) * s)
        elif kind == "drift":
            f["rate"] = _bounded(sign * rng.uniform(0.2, 1.0) * s)
        elif kind == "spikes":
            f["amplitude"] = min(1.0, rng.uniform(1.0, 3.0) * s)
            f["rate_hz"] = round(rng.uniform(10.0, 100.0), 1)
        elif kind == "noise":
            f["std"] = min(1.0, rng.uniform(0.2, 1.0) * s)
        elif kind == "clip":
            f["high"] = rng.uniform(2.0, 5.0) * s
        return f
    f["streams"] = rng.sample(streams, rng.randint(1, len(streams)))
    if kind == "lost_blocks":
        f["probability"] = round(rng.uniform(0.1, 0.5), 2)
    elif kind == "late_blocks":
        f["max_delay_s"] = round(rng.uniform(0.05, 0.3), 3)
    elif kind == "rate_drop":
        f["factor"] = round(rng.uniform(0.3, 0.8), 2)
    elif kind == "stall":
        f["duration"] = round(rng.uniform(0.5, 2.0), 2)
        del f["streams"]  # a stall holds every stream
    return f


# ---------------------------------------------------------------------- the run
class Soak:
    """Drives the rig for ``duration`` s and keeps the log of what it did (wall times, ns)."""

    def __init__(self, args: argparse.Namespace) -> None:
        from seal_sim_pkg.app.session import RigSession

        self.args = args
        self.rng = random.Random(args.seed)
        self.out = Path(args.out)
        preset = preset_path(PRESET)
        self.sim_args = [
            "--params-file",
            str(preset),
            "-p",
            f"surface_sigma:={SIGMA}",
            "-p",
            "real_time_factor:=1.0",
            "-p",
            "wait_for_subscribers:=2",
        ]
        mon_args = [
            "--params-file",
            str(config_dir() / "monitor.yaml"),
            "--params-file",
            str(preset),
            "-p",
            f"surface_sigma:={SIGMA}",
        ]
        self.rig = RigSession(self.out, self.sim_args, mon_args, record=True)
        self.faults: list[dict[str, Any]] = []  # each with its wall time
        self.steps: list[dict[str, Any]] = []
        self.restarts: list[dict[str, Any]] = []
        self.memory: list[tuple[str, int, float, float]] = []  # node, pid, wall s, RSS MB
        self.deck: list[str] = []

    def _fault_kind(self) -> str:
        if not self.deck:
            self.deck = [*CHANNEL_FAULTS, *STREAM_FAULTS]
            self.rng.shuffle(self.deck)
        return self.deck.pop()

    def _plan_restarts(self, duration: float) -> list[tuple[float, str]]:
        n = max(2, round(duration / 360.0))
        kinds = [NODE_SIMULATOR, NODE_MONITOR]
        self.rng.shuffle(kinds)
        for _ in range(1000):
            times = sorted(self.rng.uniform(0.2, 0.85) * duration for _ in range(n))
            gap = min(45.0, duration / (n + 1))
            if all(b - a >= gap for a, b in itertools.pairwise(times)):
                break
        return [(t, kinds[i % 2]) for i, t in enumerate(times)]

    def _sample_memory(self, now: float) -> None:
        for name, p in list(self.rig.procs.items()):
            if p.proc is None or p.proc.poll() is not None:
                continue
            try:
                text = Path(f"/proc/{p.proc.pid}/status").read_text()
            except OSError:
                continue
            for line in text.splitlines():
                if line.startswith("VmRSS:"):
                    self.memory.append((name, p.proc.pid, now, int(line.split()[1]) / 1024.0))

    def _set(self, **values: Any) -> bool:
        L = self.rig.listener
        assert L is not None
        try:
            results = L.set_parameters(NODE_SIMULATOR, **values)
        except AssertionError:  # the simulator is being restarted: no service
            return False
        return all(r.successful for r in results)

    def _restart(self, kind: str) -> None:
        entry: dict[str, Any] = {"node": kind, "stop_ns": time.time_ns()}
        if kind == NODE_SIMULATOR:
            self.rig.stop_simulator()
            entry["stopped_ns"] = time.time_ns()
            self.rig.start_simulator(self.sim_args)
        else:
            self.rig.stop_monitor()
            entry["stopped_ns"] = time.time_ns()
            self.rig.start_monitor()
        entry["start_ns"] = time.time_ns()
        self.restarts.append(entry)

    def run(self) -> dict[str, int | None]:
        rig, args = self.rig, self.args
        duration = float(args.duration)
        rig.start()
        # the clock starts with the stream: a simulator starting up on a loaded machine (a
        # minute at load 20) answers no parameter change in time, and a fault set then was
        # reported refused although it was applied later
        rig.wait(lambda: bool(rig.truth), 600.0, "the simulator's first block")
        t0 = time.monotonic()
        restarts = self._plan_restarts(duration)
        short = duration < 600.0
        # no fault, no step from just before a restart until the new process is up
        quiet = [(t - 3.0, t + (12.0 if short else 15.0)) for t, _ in restarts]
        # nor at the end: a late block still held back when the simulator is stopped is never sent
        quiet.append((duration - 5.0, math.inf))
        next_fault = 5.0
        next_step = self.rng.uniform(min(25.0, duration / 5), min(70.0, duration / 2))
        next_mem = 0.0
        last_line = -30.0
        try:
            while True:
                now = time.monotonic() - t0
                if now >= duration:
                    break
                rig.wait(lambda: True, 1.0, "")  # take what arrived; nodes watched
                rig.truth.clear()  # the bag holds the truth; this process keeps none of it
                rig.truth_arrived.clear()
                if now >= next_mem:
                    self._sample_memory(now)
                    next_mem = now + (MEMORY_SAMPLE_S if duration >= 600 else 2.0)
                if restarts and now >= restarts[0][0]:
                    _, kind = restarts.pop(0)
                    self._restart(kind)
                    continue
                if now >= next_fault:
                    f = random_fault(self._fault_kind(), self.rng, 2.0 if short else 4.0)
                    end = now + f["duration"] / f.get("factor", 1.0) + 0.5
                    if any(a <= end and now <= b for a, b in quiet):
                        next_fault = max(b for a, b in quiet if a <= end and now <= b)
                        self.deck.append(f["type"])  # its turn comes after the restart
                        continue
                    ok = self._set(instrument_faults=yaml.safe_dump([f], default_flow_style=True))
                    self.faults.append(dict(f, wall_ns=time.time_ns(), accepted=ok))
                    next_fault = end + self.rng.uniform(*((0.5, 1.5) if short else (1.5, 4.0)))
                if now >= next_step and any(a <= now <= b for a, b in quiet):
                    next_step = max(b for a, b in quiet if a <= now <= b)
                if now >= next_step:
                    speed = self.rng.choice([s for s in SPEEDS if s != self._speed()])
                    ok = self._set(shaft_speed=speed, speed_ramp_rate=RAMP)
                    self.steps.append({"wall_ns": time.time_ns(), "shaft_speed": speed, "ok": ok})
                    next_step = now + self.rng.uniform(25.0, 70.0)
                if not args.quiet and now - last_line >= 30.0:
                    last_line = now
                    level = LEVEL_NAMES.get(rig.level, "-") if rig.level is not None else "-"
                    print(
                        f"soak: {now:6.0f} / {duration:g} s  faults {len(self.faults)}  "
                        f"restarts {len(self.restarts)}  steps {len(self.steps)}  "
                        f"alarm {level}  changes {len(rig.alarms)}",
                        file=sys.stderr,
                        flush=True,
                    )
                time.sleep(0.05)
        finally:
            self._sample_memory(time.monotonic() - t0)
            codes = rig.stop()
        return codes

    def _speed(self) -> float:
        return self.steps[-1]["shaft_speed"] if self.steps else 1000.0


# ---------------------------------------------------------------------- the checks
def _runs(records: list[tuple[int, float, Any]]) -> list[list[tuple[int, float, Any]]]:
    """Records (stamp, data time, payload) split where the data time goes back (a restart)."""
    runs: list[list[tuple[int, float, Any]]] = []
    last = math.inf
    for rec in records:
        if not runs or rec[1] < last - 1e-9:
            runs.append([])
        runs[-1].append(rec)
        last = rec[1]
    return runs


def read_bag(bag: Path) -> dict[str, Any]:
    """The bag's blocks (first sample index), truth records and alarm changes, in order."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    blocks: dict[str, list[tuple[int, float, int]]] = {BLOCK_KIND[t]: [] for t in BLOCK_TOPICS}
    meters: list[tuple[int, float, np.ndarray]] = []
    truth: list[tuple[int, float, tuple[float, bool, tuple[str, ...]]]] = []
    changes: list[dict[str, Any]] = []
    topics = {absolute(t): BLOCK_KIND[t] for t in BLOCK_TOPICS}
    meter_topic, truth_topic = absolute(TOPIC_METERS), absolute(TOPIC_TRUTH)
    history_topic, status_topic = absolute(TOPIC_ALARM_CHANGES), absolute(TOPIC_ALARM)
    status: list[tuple[int, float, int]] = []  # the monitor's status (5 Hz): stamp, data time
    with open_bag(bag) as b:
        damaged = b.damage_report()
        wanted = [*topics, meter_topic, truth_topic, history_topic, status_topic]
        for topic, msgtype, ts, raw in b.messages(wanted):
            msg = store.deserialize_cdr(raw, msgtype)
            if topic in topics:
                t = float(msg.data[0])
                blocks[topics[topic]].append((ts, t, round(t * SAMPLE_RATE)))
            elif topic == meter_topic:
                n, c = msg.layout.dim[0].size, msg.layout.dim[1].size
                t_rows = np.asarray(msg.data, dtype=float).reshape(n, c)[:, 0]
                if n:
                    meters.append((ts, float(t_rows[0]), np.rint(t_rows * SAMPLE_RATE)))
            elif topic == truth_topic:
                v = {kv.key: kv.value for kv in msg.values}
                faults = tuple(f for f in v.get("faults", "").split(",") if f)
                truth.append(
                    (
                        ts,
                        float(v["t_start_s"]),
                        (float(v["t_end_s"]), v["contact"] == "true", faults),
                    )
                )
            elif topic == status_topic:
                v = {kv.key: kv.value for kv in msg.values}
                status.append((ts, float(v.get("data_time_s", "nan")), int(msg.level)))
            else:
                v = {kv.key: kv.value for kv in msg.values}
                changes.append(
                    {
                        "stamp": ts,
                        "sequence": int(v["sequence"]),
                        "stream": v["stream_id"],
                        "level": int(msg.level),
                        "t": float(v.get("data_time_s", "nan")),
                        "message": msg.message,
                    }
                )
    return {
        "blocks": blocks,
        "meters": meters,
        "truth": truth,
        "changes": changes,
        "status": status,
        "damaged": damaged,
    }


def _lost_to_fault(faults: tuple[str, ...], stream: str) -> bool:
    return any(
        f.startswith("lost_blocks:") and stream in f.split(":", 1)[1].split("+") for f in faults
    )


def check_blocks(data: dict[str, Any]) -> dict[str, Any]:
    """Every block of every run in the bag, but for those lost_blocks faults dropped."""
    truth_runs = _runs(data["truth"])
    out: dict[str, Any] = {"runs": len(truth_runs), "streams": {}, "problems": []}
    dt = 1.0 / SAMPLE_RATE
    truth_gaps = 0
    for run in truth_runs:
        for (_, _, (a1, _, _)), (_, b0, _) in itertools.pairwise(run):
            if b0 - a1 > 1.5 * dt:
                truth_gaps += 1
    out["truth_records"] = sum(len(r) for r in truth_runs)
    out["data_s"] = sum(r[-1][2][0] - r[0][1] for r in truth_runs if r)
    out["truth_gaps"] = truth_gaps
    for stream, recs in data["blocks"].items():
        runs = _runs(recs)
        st = {
            "expected": 0,
            "in_bag": len(recs),
            "lost_to_faults": 0,
            "lost": 0,
            "extra": 0,
            "after_last_truth": 0,
            "unsent_at_stop": 0,
        }
        if len(runs) != len(truth_runs):
            out["problems"].append(
                f"{stream}: {len(runs)} runs in the bag, the truth has {len(truth_runs)}"
            )
        for run, truth in zip(runs, truth_runs, strict=False):
            have = {k for _, _, k in run}
            want = {round(t0 * SAMPLE_RATE): faults for _, t0, (_, _, faults) in truth}
            st["expected"] += len(want)
            last = max(want, default=-1)
            for k, faults in want.items():
                if k in have:
                    continue
                if _lost_to_fault(faults, stream):
                    st["lost_to_faults"] += 1
                elif k == last:  # the simulator stopped between a block's truth and its data
                    st["unsent_at_stop"] += 1
                else:
                    st["lost"] += 1
            # a block published as the simulator was stopped, its truth record not yet
            extra = have - set(want)
            st["after_last_truth"] += sum(1 for k in extra if k > last)
            st["extra"] += sum(1 for k in extra if k <= last)
        out["streams"][stream] = st
    # the meters: every meter sample of each run, but for the messages a lost_blocks fault on
    # the meter stream dropped (the truth of the blocks the gap spans names it)
    meter_runs = _runs([(ts, t, k) for ts, t, k in data["meters"]])
    if len(meter_runs) != len(truth_runs):
        out["problems"].append(
            f"meters: {len(meter_runs)} runs in the bag, the truth has {len(truth_runs)}"
        )
    gaps = to_faults = 0
    for run, truth in zip(meter_runs, truth_runs, strict=False):
        k = np.concatenate([x for _, _, x in run]) if run else np.empty(0)
        if k.size <= 2:
            continue
        t0 = np.array([t for _, t, _ in truth])
        t1 = np.array([p[0] for _, _, p in truth])
        d = np.diff(k)
        stride = np.median(d)
        for i in np.flatnonzero(d > stride + 0.5):
            a, b = k[i] / SAMPLE_RATE, k[i + 1] / SAMPLE_RATE  # the samples either side
            spanned = np.flatnonzero((t1 > a) & (t0 < b))
            if any(_lost_to_fault(truth[j][2][2], "meters") for j in spanned):
                to_faults += 1
            else:
                gaps += 1
    out["meter_runs"] = len(meter_runs)
    out["meter_gaps"] = gaps
    out["meter_gaps_to_faults"] = to_faults
    return out


def _spans(flags: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> list[tuple[float, float]]:
    spans: list[tuple[float, float]] = []
    idx = np.flatnonzero(flags)
    if idx.size == 0:
        return spans
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate(([idx[0]], idx[breaks + 1]))
    ends = np.concatenate((idx[breaks], [idx[-1]]))
    return [(float(t0[a]), float(t1[b])) for a, b in zip(starts, ends, strict=True)]


def check_alarms(data: dict[str, Any]) -> dict[str, Any]:
    """Each WARN/ERROR change against the truth of the run it belongs to."""
    truth_runs = _runs(data["truth"])
    if not truth_runs:
        return {
            "alarms": 0,
            "with_contact": 0,
            "with_contact_before_a_restart": 0,
            "with_fault": 0,
            "unexplained": 0,
            "unexplained_list": [],
            "fault_types_behind_alarms": {},
            "contact_spans": 0,
        }
    runs = []
    for run in truth_runs:
        stamps = np.array([s for s, _, _ in run], dtype=np.int64)
        t0 = np.array([t for _, t, _ in run])
        t1 = np.array([p[0] for _, _, p in run])
        contact = np.array([p[1] for _, _, p in run])
        faults = [p[2] for _, _, p in run]
        runs.append((stamps, t0, t1, _spans(contact, t0, t1), faults))
    # contact going on when a run ended (the simulator stopped in contact): the data the
    # monitor analyses next is the new run's, and the grace after that contact runs on there
    carried = [math.inf]
    for prev in runs[:-1]:
        spans, end = prev[3], prev[2][-1]
        carried.append(end - spans[-1][1] if spans and spans[-1][1] >= end - 0.02 else math.inf)
    counts: Counter[str] = Counter()
    unexplained = []
    by_fault: Counter[str] = Counter()
    for ch in data["changes"]:
        if ch["level"] not in (WARN, ERROR) or not math.isfinite(ch["t"]):
            continue
        counts["alarms"] += 1
        # the run it belongs to: the last begun before it arrived whose data reach its time
        r = max((i for i, run in enumerate(runs) if run[0][0] <= ch["stamp"]), default=0)
        while r > 0 and ch["t"] > runs[r][2][-1] + 0.5:
            r -= 1
        stamps, t0, t1, spans, faults = runs[r]
        t = ch["t"]
        if any(a - 0.05 <= t <= b + FALSE_ALARM_GRACE_S for a, b in spans):
            counts["with_contact"] += 1
            continue
        if t - t0[0] + carried[r] <= FALSE_ALARM_GRACE_S:
            counts["with_contact"] += 1
            counts["across_restart"] += 1
            continue
        window = np.flatnonzero((t1 >= t - FALSE_ALARM_GRACE_S) & (t0 <= t + 0.05))
        named = sorted({f for i in window for f in faults[i]})
        if named:
            counts["with_fault"] += 1
            for f in named:
                by_fault[f.split(":")[0]] += 1
            continue
        counts["unexplained"] += 1
        unexplained.append({"t": t, "level": LEVEL_NAMES[ch["level"]], "message": ch["message"]})
    return {
        "alarms": counts["alarms"],
        "with_contact": counts["with_contact"],
        "with_contact_before_a_restart": counts["across_restart"],
        "with_fault": counts["with_fault"],
        "unexplained": counts["unexplained"],
        "unexplained_list": unexplained[:20],
        "fault_types_behind_alarms": dict(by_fault),
        "contact_spans": sum(len(r[3]) for r in runs),
    }


def monitor_lag(data: dict[str, Any]) -> dict[str, float]:
    """How far the monitor's analysis ran behind the stream (s): its status's data time against
    when the recorder got the truth of that data time (median, 99th percentile, max)."""
    runs = []
    for run in _runs(data["truth"]):
        stamps = np.array([x[0] for x in run], dtype=float)
        runs.append((stamps, np.array([x[2][0] for x in run])))
    lags = []
    for ts, t, _ in data["status"]:
        if not math.isfinite(t):
            continue
        # the run this status's data time is of: the current run if it reaches t, else the one
        # before (analysed late, after a restart); a run long gone that reached t too is not it.
        # Stamps are the recorder's receive times: a recorder starved of CPU stamps a block's
        # truth after the monitor's status of it (0 then)
        best = math.inf
        for stamps, t1 in reversed([r for r in runs if r[0][0] <= ts][-2:]):
            if t1[0] - 0.02 <= t <= t1[-1] + 0.02:  # a block's last sample: its t_end, rounded
                best = max(ts - float(np.interp(t, t1, stamps)), 0.0) * 1e-9
                break
        if math.isfinite(best):
            lags.append(best)
    if not lags:
        return {"median_s": math.nan, "p99_s": math.nan, "max_s": math.nan}
    a = np.array(lags)
    return {
        "median_s": float(np.median(a)),
        "p99_s": float(np.percentile(a, 99)),
        "max_s": float(a.max()),
    }


def check_history(data: dict[str, Any]) -> dict[str, Any]:
    """The recorded alarm history: each monitor life numbered 1, 2, ... without a gap."""
    last: dict[str, int] = {}
    gaps = 0
    for ch in data["changes"]:
        prev = last.get(ch["stream"], 0)
        if ch["sequence"] > prev + 1:
            gaps += ch["sequence"] - prev - 1
        last[ch["stream"]] = max(prev, ch["sequence"])
    return {"monitor_lives": len(last), "changes": len(data["changes"]), "gaps": gaps}


def check_recovery(data: dict[str, Any], restarts: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """How soon the monitor said STALE and came back after each restart (s, against bounds)."""
    s = MonitorSettings()
    truth_runs = _runs(data["truth"])
    changes = data["changes"]
    out = []
    sim_index = 0
    for r in restarts:
        entry: dict[str, Any] = {"node": r["node"]}
        if r["node"] == NODE_SIMULATOR:
            sim_index += 1
            if sim_index >= len(truth_runs):
                entry.update(ok=False, why="no run after this restart in the bag")
                out.append(entry)
                continue
            old, new = truth_runs[sim_index - 1], truth_runs[sim_index]
            last_ns, first_ns = old[-1][0], new[0][0]
            # a monitor behind the stream (a loaded machine) analyses the old run's last blocks
            # after they were sent: its silence begins when its analysis stops advancing
            stale = next(
                (c for c in changes if c["stamp"] >= last_ns and c["level"] == STALE), None
            )
            before = [c for c in changes if c["stamp"] < last_ns]
            if before and before[-1]["level"] == STALE:  # already STALE when the stream ended
                stale = {"stamp": last_ns}
            ref, prev_t = last_ns, -math.inf
            for ts, t, _ in data["status"]:
                if stale is None or ts >= stale["stamp"]:
                    break
                if ts < old[0][0] or not math.isfinite(t):
                    continue
                if t < prev_t - 0.5:  # from the run before's data (analysed late) to this run's
                    prev_t = -math.inf
                if t > prev_t:
                    if ts > last_ns:
                        ref = ts
                    prev_t = t
            if ref > last_ns:
                entry["monitor_behind_s"] = (ref - last_ns) * 1e-9
            last_ns = ref
            # the first change of the new run's data to a level other than STALE: a monitor
            # behind the stream still analyses the old run's last blocks after the new run's
            # first went out (a data time beyond what the new run had sent by then)
            new_stamps = np.array([x[0] for x in new], dtype=float)
            new_t = np.array([x[2][0] for x in new])

            def of_new_run(
                c: dict[str, Any], stamps: np.ndarray = new_stamps, t_sent: np.ndarray = new_t
            ) -> bool:
                return bool(c["t"] <= float(np.interp(float(c["stamp"]), stamps, t_sent)) + 0.5)

            back = next(
                (
                    c
                    for c in changes
                    if c["stamp"] >= first_ns and c["level"] != STALE and of_new_run(c)
                ),
                None,
            )
            entry["stale_after_s"] = None if stale is None else (stale["stamp"] - last_ns) * 1e-9
            entry["stale_bound_s"] = s.stale_timeout_s + STALE_EXTRA_S
            entry["recovered_after_s"] = None if back is None else (back["stamp"] - first_ns) * 1e-9
            # the stated time is of data: STALE for clock_fault_hold_s of the new run's data
            entry["recovered_at_data_time_s"] = None if back is None else back["t"]
            entry["recovery_bound_s"] = s.clock_fault_hold_s + SIM_RESTART_EXTRA_S
            entry["down_s"] = (first_ns - last_ns) * 1e-9
        else:
            start = r["start_ns"]
            lives = [c for c in changes if c["stamp"] >= start and c["sequence"] == 1]
            stream = lives[0]["stream"] if lives else None
            mine = [c for c in changes if c["stream"] == stream]
            first = mine[0] if mine else None
            back = next((c for c in mine if c["level"] != STALE), None)
            entry["first_status_after_s"] = (
                None if first is None else (first["stamp"] - start) * 1e-9
            )
            entry["recovered_after_s"] = None if back is None else (back["stamp"] - start) * 1e-9
            entry["recovery_bound_s"] = MONITOR_START_BOUND_S
        rec = entry.get("recovered_at_data_time_s", entry.get("recovered_after_s"))
        stale = entry.get("stale_after_s", 0.0)
        entry["ok"] = (
            rec is not None
            and rec <= entry["recovery_bound_s"]
            and (stale is not None and stale <= entry.get("stale_bound_s", math.inf))
        )
        out.append(entry)
    return out


def check_memory(
    samples: list[tuple[str, int, float, float]], bound: float, warm: float, span: float
) -> dict:
    """Per node: the RSS slope (MB/h) of each process life after its warm-up, and the peak.

    Only lives with at least ``span`` s after their warm-up are fitted (a shorter one shows the
    warm-up, not a trend).
    """
    out = {}
    for node in (NODE_SIMULATOR, NODE_MONITOR, NODE_RECORDER):
        lives: dict[int, list[tuple[float, float]]] = {}
        for name, pid, t, mb in samples:
            if name == node:
                lives.setdefault(pid, []).append((t, mb))
        slopes = []
        for pts in lives.values():
            t = np.array([p[0] for p in pts])
            mb = np.array([p[1] for p in pts])
            keep = t >= t[0] + warm
            if keep.sum() >= 5 and t[keep][-1] - t[keep][0] >= span:
                slope = float(np.polyfit(t[keep], mb[keep], 1)[0]) * 3600.0
                slopes.append((float(t[keep][-1] - t[keep][0]), slope))
        peak = max((p[3] for p in samples if p[0] == node), default=math.nan)
        longest = max(slopes, default=(0.0, math.nan))
        out[node] = {
            "lives": len(lives),
            "slope_mb_per_h": longest[1],
            "slopes_mb_per_h": [round(s, 2) for _, s in slopes],
            "fitted_over_s": longest[0],
            "peak_rss_mb": peak,
            "ok": all(s <= bound for _, s in slopes),
        }
    return out


# ---------------------------------------------------------------------- report
def _items(counts: dict[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) or "-"


def table(res: dict[str, Any]) -> str:
    """The soak's results as the markdown table of docs/reliability.md."""
    f, b, a, h = res["faults"], res["blocks"], res["alarms"], res["history"]
    rs = res["restarts"]
    lines = [
        "| what | result |",
        "|---|---|",
        f"| run | {res['duration_s']:.0f} s at x1, seed {res['seed']}, load {res['load']} |",
        f"| pace achieved | {b.get('data_s', math.nan):.0f} s of data in {res['wall_s']:.0f} s "
        f"of wall time: x{b.get('data_s', math.nan) / res['wall_s']:.2f} (restarts' gaps "
        "included) |",
        f"| faults injected | {f['count']} ({_items(f['by_type'])}) |",
        f"| operating steps | {res['steps']} (shaft speed among "
        f"{', '.join(f'{s:g}' for s in SPEEDS)} rad/s) |",
        f"| restarts | simulator {rs['simulator']}, monitor {rs['monitor']} |",
        f"| simulator runs (truth) | {b['runs']}, {b['truth_records']} blocks, "
        f"truth gaps {b['truth_gaps']} |",
    ]
    for stream, st in b["streams"].items():
        lines.append(
            f"| blocks `{stream}` | {st['expected']} published, {st['in_bag']} in the bag, "
            f"{st['lost_to_faults']} dropped by lost_blocks faults, "
            f"**{st['lost']} lost otherwise**, {st['extra']} without truth; at a stop "
            f"{st['after_last_truth']} sent without their truth, {st['unsent_at_stop']} "
            "truth without its block |"
        )
    lines += [
        f"| meter samples | {b['meter_runs']} runs, {b.get('meter_gaps_to_faults', 0)} gaps "
        f"where lost_blocks faults dropped meter messages, **{b['meter_gaps']} gaps otherwise** |",
        f"| alarms (changes to WARN/ERROR) | {a['alarms']}: {a['with_contact']} with contact "
        f"({a['with_contact_before_a_restart']} in the grace of a contact the simulator "
        f"stopped in), {a['with_fault']} with a fault named "
        f"({_items(a['fault_types_behind_alarms'])}), **{a['unexplained']} without either** |",
        f"| contact spans in the truth | {a['contact_spans']} |",
        f"| the monitor behind the stream | median {res['monitor_lag']['median_s']:.2f} s, "
        f"99 % {res['monitor_lag']['p99_s']:.2f} s, max {res['monitor_lag']['max_s']:.2f} s |",
        f"| alarm history | {h['changes']} changes over {h['monitor_lives']} monitor lives; "
        f"gaps: {h['gaps']} in the bag, {res['live_missed']} live |",
    ]
    for r in res["recovery"]:
        if r["node"] == NODE_SIMULATOR:
            behind = r.get("monitor_behind_s")
            lines.append(
                f"| simulator restart | STALE {_s(r.get('stale_after_s'))} after the end of "
                "the stream"
                + (f" as the monitor analysed it ({behind:.2f} s late)" if behind else "")
                + f" (bound {r.get('stale_bound_s', math.nan):g} s); back at data time "
                f"{_s(r.get('recovered_at_data_time_s'))} of the new run (bound "
                f"{r.get('recovery_bound_s', math.nan):g} s), "
                f"{_s(r.get('recovered_after_s'))} after its first block |"
            )
        else:
            lines.append(
                f"| monitor restart | first status {_s(r['first_status_after_s'])}, analysing "
                f"{_s(r['recovered_after_s'])} after its start "
                f"(bound {r['recovery_bound_s']:g} s) |"
            )
    for node, m in res["memory"].items():
        lines.append(
            f"| memory `{node}` | slope {m['slope_mb_per_h']:+.2f} MB/h over "
            f"{m['fitted_over_s']:.0f} s (each life: {m['slopes_mb_per_h']}), peak RSS "
            f"{m['peak_rss_mb']:.0f} MB (bound {res['memory_bound_mb_per_h']:g} MB/h) |"
        )
    verdict = "PASS" if res["passed"] else "FAIL: " + "; ".join(res["failed"])
    lines += [f"| exit codes | {res['exit_codes']} |", f"| verdict | {verdict} |"]
    return "\n".join(lines)


def _s(x: float | None) -> str:
    return "never" if x is None else f"{x:.2f} s"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=3600.0, help="wall (= rig) seconds")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=None, help="run folder (default runs/soak-<time>)")
    ap.add_argument("--keep-bag", action="store_true")
    ap.add_argument("--memory-slope-mb-h", type=float, default=None)
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    if not 30.0 <= args.duration <= 86400.0:
        ap.error(f"--duration = {args.duration:g} is out of range: must be in [30, 86400] s")
    args.out = args.out or f"runs/soak-{time.strftime('%Y%m%d-%H%M%S')}"
    bound = args.memory_slope_mb_h or (30.0 if args.duration >= 1800 else 2000.0)
    load_start = os.getloadavg()
    soak = Soak(args)
    t_wall = time.monotonic()
    codes = soak.run()
    wall = time.monotonic() - t_wall
    load_end = os.getloadavg()
    if not args.quiet:
        print("soak: reading the bag back ...", file=sys.stderr, flush=True)
    data = read_bag(soak.rig.bag_dir)
    res: dict[str, Any] = {
        "duration_s": args.duration,
        "wall_s": wall,
        "seed": args.seed,
        "load": f"{load_start[0]:.1f} at the start, {load_end[0]:.1f} at the end (1-min averages)",
        "faults": {
            "count": len(soak.faults),
            "accepted": sum(f["accepted"] for f in soak.faults),
            "by_type": dict(Counter(f["type"] for f in soak.faults)),
            "list": soak.faults,
        },
        "steps": len(soak.steps),
        "step_log": soak.steps,
        "restart_log": soak.restarts,
        "restarts": {
            "simulator": sum(r["node"] == NODE_SIMULATOR for r in soak.restarts),
            "monitor": sum(r["node"] == NODE_MONITOR for r in soak.restarts),
        },
        "blocks": check_blocks(data),
        "alarms": check_alarms(data),
        "history": check_history(data),
        "monitor_lag": monitor_lag(data),
        "live_missed": soak.rig.alarms_missed(),
        "recovery": check_recovery(data, soak.restarts),
        "memory": check_memory(
            soak.memory,
            bound,
            60.0 if args.duration >= 600 else args.duration / 4,
            300.0 if args.duration >= 1800 else 30.0,
        ),
        "memory_bound_mb_per_h": bound,
        "memory_samples": soak.memory,
        "exit_codes": codes,
        "bag_damaged": data["damaged"],
        "record_incomplete": soak.rig.record_incomplete(),
    }
    failed = []
    types = {*CHANNEL_FAULTS, *STREAM_FAULTS}
    if set(res["faults"]["by_type"]) != types:
        failed.append(f"fault types not injected: {sorted(types - set(res['faults']['by_type']))}")
    if res["faults"]["accepted"] != res["faults"]["count"]:
        failed.append("a fault was refused by the simulator")
    b = res["blocks"]
    if b["problems"] or b["truth_gaps"] or b["meter_gaps"]:
        failed.append(
            f"bag: {b['problems']} truth gaps {b['truth_gaps']}, meter gaps {b['meter_gaps']}"
        )
    if any(st["lost"] or st["extra"] for st in b["streams"].values()):
        failed.append("blocks lost outside the faults")
    if b["runs"] != res["restarts"]["simulator"] + 1:
        failed.append(
            f"{b['runs']} simulator runs in the bag, expected {res['restarts']['simulator'] + 1}"
        )
    if res["alarms"]["unexplained"]:
        failed.append(f"{res['alarms']['unexplained']} alarm(s) without contact or fault")
    if res["history"]["gaps"] or res["live_missed"]:
        failed.append("alarm history gaps")
    if not all(r["ok"] for r in res["recovery"]):
        failed.append("a recovery outside its bound")
    if not all(m["ok"] for m in res["memory"].values()):
        failed.append("memory not flat")
    if any(c != 0 for c in codes.values()) or res["record_incomplete"] or data["damaged"]:
        failed.append(f"exit codes {codes} / record {res['record_incomplete']!r}")
    res["failed"] = failed
    res["passed"] = not failed
    out = Path(args.out)
    (out / "soak.json").write_text(json.dumps(res, indent=2, default=str))
    print(table(res))
    if not args.keep_bag and res["passed"]:
        shutil.rmtree(soak.rig.bag_dir, ignore_errors=True)
    return 0 if res["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
