"""The rig's nodes brought up together on a private ROS domain, and what they say, in one object.

:class:`RigSession` is what ``seal-rig run``, ``seal-rig scenario run`` and the pytest fixture
``seal_rig_scenario`` share: a free ROS domain (locked, never the caller's), the recorder and the
monitor started and matched before any data flows, then the simulator; a listener that keeps the
monitor's level changes (:attr:`alarms`, from its alarm history: every change, in order, a missed
one counted), the ground truth (:attr:`truth`), the simulator's status and the recorder's
(:meth:`record_incomplete`); an orderly stop (simulator first, then the consumers take what is in
flight) that also runs when anything fails.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from std_srvs.srv import SetBool, Trigger

from ..core.scenario import TruthRecord
from ..interface.contract import (
    ERROR,
    LEVEL_NAMES,
    NODE_MONITOR,
    NODE_RECORDER,
    NODE_SIMULATOR,
    RECORDER_HARDWARE_ID,
    SERVICE_ALARM_RESET,
    SERVICE_PAUSE,
    SERVICE_RESET,
    SIMULATOR_HARDWARE_ID,
    TOPIC_ALARM,
    TOPIC_DIAGNOSTICS,
    TOPIC_INDICATOR_CHANGES,
    TOPIC_TRUTH,
    absolute,
)
from ..interface.files import output_dir
from ..interface.paramspec import ParameterError
from ..ros.listener import AlarmHistory, Listener
from ..ros.processes import (
    DomainLock,
    NodeProcess,
    apply_env,
    claim_domain,
    ros_env,
    signals_deferred,
)
from ..ros.qos import alarm_subscriber_qos, diagnostics_qos, service_qos, truth_qos

__all__ = ["AlarmChange", "RigSession", "free_domain"]

#: after the simulator has stopped, the monitor takes what is still in flight until its status
#: reaches the end of the last block streamed, this long at most (s; its status comes every
#: 0.2 s) ...
MONITOR_CATCH_UP_MAX_S = 1.0
#: ... and until the ground truth has not grown for this long (s): the session's listener has
#: taken the last of it, whose end is the mark
MONITOR_CATCH_UP_MIN_S = 0.1


@dataclass(frozen=True)
class AlarmChange:
    """A level change of the monitor: data time, level, message, when it arrived (wall).

    ``sequence``: its number in the monitor's alarm history (0 where not known).
    """

    t: float
    level: int
    message: str
    arrived: float
    sequence: int = 0

    @property
    def level_name(self) -> str:
        """OK, WARN, ERROR or STALE."""
        return LEVEL_NAMES[self.level]


def _level(msg: Any) -> int:
    return int(msg.level if isinstance(msg.level, int) else msg.level[0])


def _values(msg: Any) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.values}


def _truth(msg: Any) -> TruthRecord:
    v = _values(msg)
    return TruthRecord(
        t0=float(v["t_start_s"]),
        t1=float(v["t_end_s"]),
        contact=v["contact"] == "true",
        h_min_over_sigma=float(v["h_min_over_sigma_min"]),
        f_z_max_N=float(v["contact_force_max_N"]),
        faults=tuple(f for f in v.get("faults", "").split(",") if f),
        step=v.get("scenario_step", ""),
        shaft_speed=float(v.get("shaft_speed_rad_s", "nan")),
    )


def _foreign_nodes(tmp: Path, domain_id: int, wait_s: float = 0.5) -> list[str]:
    """Nodes already on ``domain_id`` (localhost discovery), seen within ``wait_s``."""
    apply_env(ros_env(tmp, domain_id))
    with Listener("seal_rig_domain_probe") as probe:
        time.sleep(wait_s)  # discovery: median 0.08 s on this machine (docs/ros_from_pypi.md)
        names = probe.node.get_node_names()
    return sorted(n for n in names if n != "seal_rig_domain_probe")


def free_domain(requested: int | None, tmp: Path, attempts: int = 8) -> DomainLock:
    """A ROS domain for one run: locked against other seal_rig runs and with no node on it.

    ``requested`` (``--domain``) must be free or the run is refused, naming what is on it.
    """
    held: list[DomainLock] = []
    try:
        for _ in range(attempts):
            lock = claim_domain(requested, avoid=[h.domain_id for h in held])
            foreign = _foreign_nodes(tmp, lock.domain_id)
            if not foreign:
                return lock
            held.append(lock)
            if requested is not None:
                raise ParameterError(
                    f"ROS domain {requested} is in use: nodes {', '.join(foreign)} run on it; "
                    "choose another --domain (or none: a free one is picked)"
                )
        raise RuntimeError(f"no free ROS domain found in {attempts} attempts")
    finally:
        for h in held:
            h.release()


class RigSession:
    """Recorder (optional), monitor and simulator as processes on a private ROS domain.

    Args:
        out_dir: logs go to ``out_dir/logs``, the bag (when recording) to ``out_dir/bag``.
        sim_args, mon_args: the nodes' ``--ros-args``.
        record: start the recorder too.
        domain_id: a ROS domain to use (refused if in use), default a free one.
        interrupted: polled while the rig starts; True ends the start with KeyboardInterrupt.
        simulator_paused: the simulator is started paused (``start_paused``), so it is started
            together with the consumers instead of after them (its start-up overlaps theirs).
    """

    def __init__(
        self,
        out_dir: Path,
        sim_args: list[str],
        mon_args: list[str],
        record: bool = True,
        domain_id: int | None = None,
        interrupted: Callable[[], bool] = lambda: False,
        simulator_paused: bool = False,
    ) -> None:
        self.out_dir = Path(out_dir)
        self.simulator_paused = simulator_paused
        self.sim_args = list(sim_args)
        self.mon_args = list(mon_args)
        self.record = record
        self.requested_domain = domain_id
        self.interrupted = interrupted
        self.domain: DomainLock | None = None
        self.env: dict[str, str] = {}
        self.listener: Listener | None = None
        self.procs: dict[str, NodeProcess] = {}
        #: level changes of the monitor, in arrival order
        self.alarms: list[AlarmChange] = []
        self._last_level: int | None = None
        self._last_alarm_values: dict[str, str] = {}
        #: the ground truth, one record per block, in arrival order, and when each arrived
        self.truth: list[TruthRecord] = []
        self.truth_arrived: list[float] = []
        #: the simulator's last status values
        self.sim_status: dict[str, str] = {}
        #: the monitor's alarm history, overall and per indicator (read under the listener's
        #: lock): ``missed`` counts changes that never arrived
        self.history = AlarmHistory()
        self.indicator_history = AlarmHistory()
        self._history_seen = 0
        #: the recorder's last status (level, message, values), and every problem it reported
        self.recorder_status: tuple[int, str, dict[str, str]] | None = None
        self.recorder_problems: list[str] = []
        #: the nodes' exit codes, once stopped
        self.exit_codes: dict[str, int | None] = {}
        self._boxes: dict[str, list[tuple[float, Any]]] = {}
        self.bag_dir = self.out_dir / "bag"

    # ------------------------------------------------------------------ lifecycle
    @property
    def domain_id(self) -> int:
        """The ROS domain the rig runs on."""
        return int(self.env["ROS_DOMAIN_ID"])

    def start(self) -> RigSession:
        """Claim a domain, start the consumers, wait until they are matched, start the simulator."""
        output_dir(self.out_dir)
        output_dir(self.out_dir / "logs")
        self.domain = free_domain(self.requested_domain, self.out_dir)
        self.env = ros_env(self.out_dir, self.domain.domain_id)
        apply_env(self.env)
        L = self.listener = Listener("seal_rig_session")
        self._boxes = {
            "alarm": L.subscribe(
                DiagnosticStatus,
                TOPIC_ALARM,
                alarm_subscriber_qos(),
                lambda m: (_level(m), m.message, _values(m)),
            ),
            "truth": L.subscribe(DiagnosticStatus, TOPIC_TRUTH, truth_qos(), _truth),
            "diag": L.subscribe(
                DiagnosticArray,
                TOPIC_DIAGNOSTICS,
                diagnostics_qos(),
                lambda m: (
                    [_values(s) for s in m.status if s.hardware_id == SIMULATOR_HARDWARE_ID],
                    [
                        (_level(s), s.message, _values(s))
                        for s in m.status
                        if s.hardware_id == RECORDER_HARDWARE_ID
                    ],
                ),
            ),
        }
        self.history = L.alarm_history()
        self.indicator_history = L.alarm_history(TOPIC_INDICATOR_CHANGES)
        if self.record:
            self._start(NODE_RECORDER, ["-p", f"bag_path:={self.bag_dir}"])
        self._start(NODE_MONITOR, self.mon_args)
        if self.simulator_paused:  # no data flows before it is resumed
            self._start(NODE_SIMULATOR, self.sim_args)

        # the recorder must hold the monitor's alarm stream before data flows (transient-local
        # depth 1 would give a late match only the latest state), and we must too
        def matched() -> bool:
            self._check(starting=True)
            topic = absolute(TOPIC_ALARM)
            subs = {i.node_name for i in L.node.get_subscriptions_info_by_topic(topic)}
            pubs = {i.node_name for i in L.node.get_publishers_info_by_topic(topic)}
            return (NODE_RECORDER in subs or not self.record) and NODE_MONITOR in pubs

        L.wait_for(matched, timeout=120, what=f"recorder and monitor on {absolute(TOPIC_ALARM)}")
        L.wait_for(
            lambda: bool(self._boxes["alarm"]), timeout=60, what="the monitor's first status"
        )
        if not self.simulator_paused:
            self._start(NODE_SIMULATOR, self.sim_args)
        return self

    def _start(self, name: str, args: list[str]) -> None:
        log = self.out_dir / "logs" / f"{name}.log"
        k = 2
        while log.exists():  # a restarted node keeps its first log
            log = self.out_dir / "logs" / f"{name}-{k}.log"
            k += 1
        self.procs[name] = NodeProcess(name, args, self.env, log).__enter__()

    def _check(self, starting: bool = False) -> None:
        if starting and self.interrupted():
            raise KeyboardInterrupt  # Ctrl-C before the stream starts: nothing to keep
        for p in self.procs.values():
            if not p.alive():
                code = p.proc.returncode if p.proc is not None else None
                raise RuntimeError(
                    f"{p.name} exited with code {code}; see {p.log_path}:\n{p.log()[-2000:]}"
                )

    def stop(self) -> dict[str, int | None]:
        """Simulator first, then let the monitor and the recorder take what is in flight.

        Returns the exit codes. Safe to call twice and after a failed start. SIGINT and SIGTERM
        arriving meanwhile are handled once every node has stopped (:func:`signals_deferred`).
        """
        with signals_deferred():
            return self._stop()

    def _stop(self) -> dict[str, int | None]:
        codes: dict[str, int | None] = {}
        sim = self.procs.pop(NODE_SIMULATOR, None)
        if sim is not None:
            sim.__exit__(None, None, None)
            codes[NODE_SIMULATOR] = sim.proc.returncode if sim.proc else None
            self._monitor_catch_up()
        self.poll()
        consumers = [
            (name, p) for name in (NODE_MONITOR, NODE_RECORDER) if (p := self.procs.pop(name, None))
        ]
        for _, p in consumers:  # both stop at once (the recorder drains what is in flight)
            p.begin_stop()
        for name, p in consumers:
            p.__exit__(None, None, None)
            codes[name] = p.proc.returncode if p.proc else None
        self.exit_codes.update(codes)
        if self.listener is not None:
            self.listener.close()
            self.listener = None
        if self.domain is not None:
            self.domain.release()
            self.domain = None
        return codes

    def _monitor_catch_up(self) -> None:
        """Wait until the monitor has analysed the last block streamed (reliable, in flight).

        At most :data:`MONITOR_CATCH_UP_MAX_S`: a monitor that fell behind further, or a frame
        the simulator never completed, is stopped then. The recorder needs no wait here: it
        takes what is in flight when it is stopped, until the streams are quiet.
        """
        mon = self.procs.get(NODE_MONITOR)
        if mon is None or not mon.alive():
            return
        t0 = changed = time.monotonic()
        last = self.data_time()
        while (now := time.monotonic()) - t0 < MONITOR_CATCH_UP_MAX_S:
            self.poll()
            if (mark := self.data_time()) != last:  # the listener still takes ground truth
                last, changed = mark, now
            seen = self.monitor_data_time()
            # the status gives the data time to the microsecond (docs/interfaces.md)
            if now - changed >= MONITOR_CATCH_UP_MIN_S and seen >= mark - 1e-5:
                return
            time.sleep(0.01)

    def __enter__(self) -> RigSession:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    # ------------------------------------------------------------------ what the rig says
    def poll(self) -> None:
        """Take what arrived: level changes, ground truth, the simulator's status."""
        L = self.listener
        if L is None:
            return
        with L.lock:
            alarms, truth, diags = (self._boxes[k][:] for k in ("alarm", "truth", "diag"))
            for box in self._boxes.values():
                box.clear()
            changes = self.history.entries[self._history_seen :]
            self._history_seen = len(self.history.entries)
        for _, (_, _, values) in alarms:
            self._last_alarm_values = values
        # the level changes from the alarm history: each one, in order, whatever the pace (the
        # latched status above is the current state only: of a burst of changes between two
        # of its messages it shows the last)
        for ch in changes:
            if ch.level != self._last_level:
                self.alarms.append(AlarmChange(ch.t, ch.level, ch.message, ch.arrived, ch.sequence))
                self._last_level = ch.level
        self.truth.extend(rec for _, rec in truth)
        self.truth_arrived.extend(arrived for arrived, _ in truth)
        for _, (statuses, recorder) in diags:
            if statuses:
                self.sim_status = statuses[-1]
            for level, message, values in recorder:
                self.recorder_status = (level, message, values)
                if level != 0 and message not in self.recorder_problems[-1:]:
                    self.recorder_problems.append(message)

    def alarms_missed(self) -> int:
        """Level changes of the monitor this session never received (its history's gaps)."""
        if self.listener is None:
            return self.history.missed
        with self.listener.lock:
            return self.history.missed

    def record_incomplete(self) -> str:
        """Why the bag does not hold the whole run ('' when it does).

        Once the rig is stopped the recorder's exit code decides (1: it lost data; its last
        split is written after its last status); before, its status on /diagnostics (it cannot
        write: a full disk, a size limit; what it lost). The reason is the recorder's own.
        """
        if not self.record:
            return ""
        code = self.exit_codes.get(NODE_RECORDER)
        status = self.recorder_status
        lost = status is not None and status[2].get("messages_lost", "0") not in ("", "0")
        failing = status is not None and status[0] >= ERROR
        if code is None and not (failing or lost):
            return ""
        if code == 0:
            return ""
        log = self.out_dir / "logs" / f"{NODE_RECORDER}.log"
        parts = [] if code is None else [f"the recorder exited with code {code} (data lost; {log})"]
        if status is not None and (failing or lost):
            parts.append(status[1])
        elif self.recorder_problems:
            parts.append(self.recorder_problems[-1])
        return "; ".join(parts)

    @property
    def level(self) -> int | None:
        """The monitor's current level (None before its first status)."""
        return self._last_level

    @property
    def monitor_values(self) -> dict[str, str]:
        """The values of the monitor's latest status."""
        return self._last_alarm_values

    def monitor_data_time(self) -> float:
        """The data time the monitor's latest status says it has analysed up to, nan before."""
        try:
            return float(self._last_alarm_values.get("data_time_s", "nan"))
        except ValueError:  # not a number: as if not said
            return math.nan

    def data_time(self) -> float:
        """The latest data time of the ground truth (the end of its last block), nan before."""
        return self.truth[-1].t1 if self.truth else math.nan

    def wait(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        """Poll until ``predicate`` holds (AssertionError after ``timeout`` s); nodes watched."""
        end = time.monotonic() + timeout
        while True:
            self.poll()
            self._check()
            if predicate():
                return
            if time.monotonic() > end:
                raise TimeoutError(f"timed out after {timeout:g} s waiting for {what}")
            time.sleep(0.02)

    # ------------------------------------------------------------------ actions
    def _call(self, srv: Any, name: str, request: Any, timeout: float = 20.0) -> Any:
        assert self.listener is not None
        return self.listener.call(
            srv, name, request, timeout, qos=service_qos(), error=TimeoutError
        )

    def alarm_reset(self) -> tuple[bool, str]:
        """Call the monitor's alarm reset; (accepted: nothing latched is still active, message)."""
        res = self._call(Trigger, SERVICE_ALARM_RESET, Trigger.Request())
        return "still active" not in res.message, str(res.message)

    def reset_simulator(self) -> str:
        """The simulator's own reset (a new run from the initial state, data time going on)."""
        return str(self._call(Trigger, SERVICE_RESET, Trigger.Request()).message)

    def set_paused(self, paused: bool) -> None:
        """Pause or resume the simulator's stream."""
        self._call(SetBool, SERVICE_PAUSE, SetBool.Request(data=paused))

    def stop_simulator(self) -> int | None:
        """Stop the simulator process (SIGINT); returns its exit code (None: none was running)."""
        sim = self.procs.pop(NODE_SIMULATOR, None)
        if sim is None:
            return None
        sim.__exit__(None, None, None)
        return sim.proc.returncode if sim.proc else None

    def start_simulator(self, args: list[str] | None = None) -> None:
        """Start the simulator process (again) with ``args`` (default: the session's)."""
        self._start(NODE_SIMULATOR, self.sim_args if args is None else list(args))

    def stop_monitor(self) -> int | None:
        """Stop the monitor process (SIGINT); returns its exit code (None: none was running)."""
        mon = self.procs.pop(NODE_MONITOR, None)
        if mon is None:
            return None
        mon.__exit__(None, None, None)
        return mon.proc.returncode if mon.proc else None

    def start_monitor(self) -> None:
        """Start the monitor process (again) with the session's arguments."""
        self._start(NODE_MONITOR, self.mon_args)

    def truth_matched(self) -> int:
        """Publishers of the ground truth matched with this session's truth subscription.

        A simulator resumed before its truth publisher has matched would stream its first
        blocks' truth to nobody (the truth is volatile, as the blocks are).
        """
        assert self.listener is not None
        return self.listener.subscriptions[TOPIC_TRUTH].get_publisher_count()
