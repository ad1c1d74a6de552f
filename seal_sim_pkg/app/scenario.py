"""``seal-rig scenario``: alarm integration tests of the monitor (or your consumer) on the rig.

A scenario (:mod:`seal_sim_pkg.core.scenario`, files in ``config/scenarios``) is played on the
rig: simulator, monitor and recorder on a private ROS domain, the timeline's operating changes
and the instrument faults applied by the simulator at their data times, service calls and
restarts done here. The monitor's level changes and the ground truth are scored against the
scenario's expectations; the run leaves ``DIR/NAME/result.json``, the bag, a report with the
verdict on top and the alarm timeline drawn against the truth (:mod:`.pages`), and for a batch
``DIR/index.html`` and JUnit XML.
"""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing
import os
import signal
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from seal_monitor_pkg.core.offline import analyze_to_dir

from ..core.scenario import (
    SAME_TIME_S,
    Check,
    Scenario,
    TruthRecord,
    catalogue,
    contact_spans,
    false_alarms,
    load_scenario,
    revolutions,
    score,
    simulator_timeline,
)
from ..interface.contract import (
    LEVEL_NAMES,
    NODE_SIMULATOR,
    SHARED_SEAL_PARAMETERS,
)
from ..interface.files import config_dir, output_dir, preset_path
from ..interface.paramspec import ParameterError
from .monitor_overrides import check_monitor_overrides, flat_parameters
from .pages import write_catalogue_index, write_scenario_report
from .paths import check_output_file, run_folder
from .session import AlarmChange, RigSession

__all__ = [
    "ScenarioResult",
    "ScenarioRun",
    "default_jobs",
    "run_catalogue",
    "run_scenario",
    "write_junit",
]


#: how close (s of data time) the truth must come to a call's time before the runner waits for
#: the simulator's hold there (more than a block: the truth's t1 is a block's last sample)
CALL_REACH_S = 0.02


def _ros_value(value: Any) -> Any:
    """A parameter value for a params file: whole numbers of doubles stay doubles."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return float(value)
    if isinstance(value, list):
        return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    return value


def _ros_literal(value: Any) -> str:
    """A value as a ``-p name:=value`` literal (YAML flow style, one line)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10**6).strip()
    return text.removesuffix("...").strip()


def _params_file(path: Path, node: str, values: dict[str, Any]) -> Path:
    """A params file for ``node``; the seal's shared parameters go in its '/**' section.

    They must: the preset's '/**' section comes after its node section, and ROS applies the
    sections in the order they first appear, so a node-section value would lose to the preset's.
    """
    shared = {k: v for k, v in values.items() if k in SHARED_SEAL_PARAMETERS}
    own = {k: v for k, v in values.items() if k not in SHARED_SEAL_PARAMETERS}
    doc: dict[str, Any] = {node: {"ros__parameters": own}}
    if shared:
        doc["/**"] = {"ros__parameters": shared}
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@dataclass
class ScenarioResult:
    """What a scenario run measured (``result.json``)."""

    name: str
    description: str
    passed: bool
    checks: list[Check]
    detection_latency_revs: float | None
    detection_latency_s: float | None
    false_alarms: int
    level_changes_per_min: float
    rig_time_s: float
    wall_time_s: float
    contact_spans: list[tuple[float, float]]
    fault_windows: list[tuple[str, float, float]]
    alarm_events: list[dict[str, Any]]
    error: str = ""
    #: wall time (s) of the run's phases: ``start`` (a domain claimed, the nodes up and matched,
    #: the simulator's first status), ``play`` (the stream to the scenario's end), ``stop`` (the
    #: nodes stopped, the bag closed), ``report`` (the analysis of the bag: summary, figures)
    phases_s: dict[str, float] = field(default_factory=dict)

    def as_json(self) -> dict[str, Any]:
        """The result as ``result.json`` holds it."""
        out = asdict(self)
        out["checks"] = [asdict(c) for c in self.checks]
        return out


class ScenarioRun:
    """A scenario on the rig, brought up and played step by step.

    This is also what the pytest fixture ``seal_rig_scenario`` drives.

    :meth:`start` brings the nodes up with the stream paused; :meth:`play` starts the stream and
    returns when the scenario's rig time has run; :meth:`stop` stops everything.
    """

    def __init__(
        self,
        scenario: Scenario,
        out_dir: Path,
        pace: float | None = None,
        record: bool = True,
        domain_id: int | None = None,
    ) -> None:
        self.scenario = scenario
        self.out_dir = output_dir(out_dir)
        self.pace = scenario.pace if pace is None else pace
        self.record = record
        sc = scenario
        check_monitor_overrides(sc)
        self._preset = preset_path(sc.preset)
        sim_args = self._simulator_args(0.0, True, "simulator_params.yaml")
        # The monitor's overrides go on the command line: in a params file they would lose to the
        # preset's '/**' section, which rcl applies after a node section that came first.
        monitor_values = flat_parameters(
            {
                # the seal's own parameters changed by the scenario reach the monitor too
                **{k: v for k, v in sc.set.items() if k in SHARED_SEAL_PARAMETERS},
                **sc.monitor,
            }
        )
        mon_args = [
            "--params-file",
            str(config_dir() / "monitor.yaml"),
            "--params-file",
            str(self._preset),
        ]
        for k, v in monitor_values.items():
            mon_args += ["-p", f"{k}:={_ros_literal(_ros_value(v))}"]
        self.rig = RigSession(
            self.out_dir,
            sim_args,
            mon_args,
            record=record,
            domain_id=domain_id,
            simulator_paused=True,
        )
        #: scenario time of the data before the last simulator restart
        self._offset = 0.0
        #: (wall time the restarted simulator's first data arrived, its offset), per restart
        self._alarm_segments: list[tuple[float, float]] = []
        self._awaiting_new_clock = False
        self._restarts = 0
        self.truth: list[TruthRecord] = []
        self.reset_answers: list[bool] = []
        self.call_times: list[float] = []
        self._calls = list(scenario.calls)
        self._t_wall0 = 0.0
        self.started = False

    def _simulator_args(self, offset: float, paused: bool, file_name: str) -> list[str]:
        """The simulator's arguments for the scenario from scenario time ``offset`` on.

        A restarted simulator's data time starts at 0: what is left of the timeline (operating
        steps, the runner's holds) and of the faults is shifted by ``offset``.
        """
        sc = self.scenario
        steps, faults = simulator_timeline(sc, offset)
        values = {
            **{k: _ros_value(v) for k, v in sc.set.items()},
            "real_time_factor": float(self.pace),
            "start_paused": paused,
            # once resumed, the stream starts when the monitor (and the recorder) are matched on
            # every block topic: resumed before discovery has finished (seconds on a loaded
            # machine), the first blocks went to nobody and the monitor began seconds late
            "wait_for_subscribers": 2 if self.record else 1,
            # the scenario's data end; the stream then holds at wall-clock pace until stopped
            "end_time": max(sc.duration_s - offset, 1e-3),
            "instrument_faults": yaml.safe_dump(faults, default_flow_style=True) if faults else "",
            "schedule": yaml.safe_dump(steps, default_flow_style=True) if steps else "",
        }
        sim_file = _params_file(self.out_dir / file_name, NODE_SIMULATOR, values)
        return ["--params-file", str(self._preset), "--params-file", str(sim_file)]

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> ScenarioRun:
        """Bring the nodes up; the simulator waits, paused, until :meth:`play`."""
        self.rig.start()
        return self

    def begin(self) -> None:
        """Start the stream (the simulator was started paused)."""
        if not self.started:
            self.rig.wait(
                lambda: bool(self.rig.sim_status) and self.rig.truth_matched() > 0,
                120,
                "the simulator's first status and its ground truth matched",
            )
            self._t_wall0 = time.monotonic()
            self.started = True
            # the simulator waits, paused at data time 0: calls there are done before it streams
            self._do_calls(0.0)

    def scenario_time(self) -> float:
        """Rig time of the scenario so far (across simulator restarts)."""
        self._collect()
        return self.truth[-1].t1 if self.truth else 0.0

    def _collect(self) -> None:
        self.rig.poll()
        new = self.rig.truth
        arrived = self.rig.truth_arrived
        self.rig.truth, self.rig.truth_arrived = [], []
        if new and self._awaiting_new_clock:  # the restarted simulator's first data
            self._alarm_segments.append((arrived[0], self._offset))
            self._awaiting_new_clock = False
        for rec in new:
            self.truth.append(
                TruthRecord(
                    rec.t0 + self._offset,
                    rec.t1 + self._offset,
                    rec.contact,
                    rec.h_min_over_sigma,
                    rec.f_z_max_N,
                    rec.faults,
                    rec.step,
                    rec.shaft_speed,
                )
            )

    def play(
        self, timeout_s: float | None = None, progress: Callable[[float], None] | None = None
    ) -> None:
        """Start the stream if needed and run the timeline until the scenario's rig time."""
        self.begin()
        duration = self.scenario.duration_s
        if timeout_s is None:
            timeout_s = 120.0 + 3.0 * duration / max(self.pace, 0.25)
        end = time.monotonic() + timeout_s
        while True:
            t = self.scenario_time()
            # the truth's t1 is its block's last sample: a block short of the call's time means
            # the simulator holds there (checked by _hold_at)
            if self._calls and self._calls[0].at <= t + CALL_REACH_S:
                at = self._calls[0].at
                self._hold_at(at)
                self._do_calls(at)
                continue
            if progress is not None:
                progress(t)
            if t >= duration - 1e-9:
                break
            if time.monotonic() > end:
                raise TimeoutError(
                    f"scenario {self.scenario.name}: rig time {t:.2f} of {duration:g} s after "
                    f"{timeout_s:g} s"
                )
            self.rig.wait(lambda: True, 1.0, "")  # nodes watched
            time.sleep(0.02)
        self._drain(duration)  # the monitor's verdict on the last frames is on its way

    def _drain(self, t: float, timeout_s: float = 3.0) -> None:
        """Wait (at most ``timeout_s``) until the monitor has analysed data up to time ``t``."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.rig.poll()
            if self.rig.monitor_data_time() + self._offset >= t - 0.05:
                return
            time.sleep(0.02)

    def _hold_at(self, at: float) -> None:
        """Wait until the simulator holds at scenario time ``at`` (a hold step of its schedule)."""

        def held() -> bool:
            st = self.rig.sim_status
            try:
                sim_t = float(st.get("sim_time_s", "nan")) + self._offset
            except ValueError:
                return False
            return st.get("paused") == "true" and sim_t >= at - 1e-6

        self.rig.wait(held, 30.0, f"the simulator holding at t = {at:g} s for the call")
        # the monitor has analysed the data up to the call (its status comes at 5 Hz: the pause
        # stays well inside its stale timeout)
        self._drain(at, 10.0)

    def _do_calls(self, t: float) -> None:
        """Every call due at scenario time ``t``, in the timeline's order, then resume the stream.

        The simulator holds at ``t`` meanwhile. Calls at one data time share one hold: resumed
        after the first, the simulator would run past the next one's hold (and after a restart
        the new process does not hold at its data time 0 at all). After a restart the calls
        before the new clock's start (scenario time ``_offset``) are due too: the new process's
        schedule has no hold for them.
        """
        while self._calls and self._calls[0].at <= max(t, self._offset) + SAME_TIME_S:
            self._do(self._calls.pop(0), t)
        self.rig.set_paused(False)

    def _do(self, call: Any, t: float) -> None:
        """One call; the stream stays held (:meth:`_do_calls` resumes it)."""
        self.call_times.append(t)
        if call.call == "restart_simulator":
            # the new process's data time 0 follows the old one's last block
            self.rig.stop_simulator()
            time.sleep(0.2)
            self._collect()  # what the old process sent before it stopped
            self.rig.wait(
                lambda: self.rig.truth_matched() == 0, 30.0, "the stopped simulator's unmatching"
            )
            tr = self.truth
            dt = tr[-1].t0 - tr[-2].t1 if len(tr) > 1 else 0.0
            # (never before the call: the calls due by then are done now, the new process's
            # schedule holds for the later ones only, simulator_timeline)
            self._offset = max(tr[-1].t1 + dt, t) if tr else t
            self._awaiting_new_clock = True
            self.rig.sim_status = {}  # the stopped process's status (paused at t) is no more
            self._restarts += 1
            name = f"simulator_params-{self._restarts + 1}.yaml"
            # started paused, resumed once this runner's truth subscription has matched it (the
            # stream itself then waits for the monitor and the recorder: wait_for_subscribers)
            self.rig.start_simulator(self._simulator_args(self._offset, True, name))
            self.rig.wait(
                lambda: self.rig.truth_matched() > 0,
                120,
                "the restarted simulator's ground truth matched",
            )
            return
        if call.call == "alarm_reset":
            accepted, _ = self.rig.alarm_reset()
            self.reset_answers.append(accepted)
        elif call.call == "reset":
            self.rig.reset_simulator()

    def stop(self) -> dict[str, int | None]:
        """Stop every node (the monitor last but the recorder); returns their exit codes."""
        codes = self.rig.stop()
        self._collect()
        return codes

    # ------------------------------------------------------------------ results
    def alarms(self) -> list[AlarmChange]:
        """The monitor's level changes in scenario time (data time across simulator restarts).

        After a restart the monitor's data time starts again too: a change that arrived after
        the restarted simulator's first data is on its clock (that restart's offset applies).
        """
        out = []
        segments = sorted(self._alarm_segments)
        for a in self.rig.alarms:
            if not math.isfinite(a.t):
                continue
            offset = 0.0
            for arrived, off in segments:
                if a.arrived >= arrived:
                    offset = off
            out.append(AlarmChange(a.t + offset, a.level, a.message, a.arrived))
        return out

    def result(self, error: str = "") -> ScenarioResult:
        """Score the run against the scenario's expectations."""
        sc = self.scenario
        end = sc.duration_s + 1e-9
        alarms = [a for a in self.alarms() if a.t <= end]
        truth = [r for r in self.truth if r.t0 < end]
        triples = [(a.t, a.level, a.message) for a in alarms]
        checks = score(sc, triples, truth, self.reset_answers, self.call_times)
        if error:
            checks.append(Check("the scenario ran to its end", False, {}, error))
        incomplete = self.rig.record_incomplete()  # a full disk: the bag lacks part of the run
        if incomplete:
            checks.append(Check("the record is complete", False, {}, incomplete))
        contacts = contact_spans(truth)
        onset = contacts[0][0] if contacts else None
        first = next(
            (a for a in alarms if onset is not None and a.t >= onset - 1e-9 and a.level in (1, 2)),
            None,
        )
        lat_s = None if first is None or onset is None else first.t - onset
        lat_revs = None if first is None or onset is None else revolutions(truth, onset, first.t)
        false = false_alarms(triples, contacts)
        rig_time = truth[-1].t1 if truth else 0.0
        minutes = max(rig_time / 60.0, 1.0 / 60.0)
        faults: dict[str, list[float]] = {}
        for r in truth:
            for f in r.faults:
                span = faults.setdefault(f, [r.t0, r.t1])
                span[1] = r.t1
        return ScenarioResult(
            name=sc.name,
            description=sc.description,
            passed=all(c.passed for c in checks),
            checks=checks,
            detection_latency_revs=lat_revs,
            detection_latency_s=lat_s,
            false_alarms=len(false),
            level_changes_per_min=max(len(alarms) - 1, 0) / minutes,
            rig_time_s=rig_time,
            wall_time_s=time.monotonic() - self._t_wall0 if self._t_wall0 else 0.0,
            contact_spans=contacts,
            fault_windows=[(f, a, b) for f, (a, b) in faults.items()],
            alarm_events=[
                {"data_time_s": a.t, "level": LEVEL_NAMES[a.level], "message": a.message}
                for a in alarms
            ],
            error=error,
        )


def run_scenario(
    name_or_path: str | Path,
    out_dir: Path,
    pace: float | None = None,
    report: bool = True,
    echo: Callable[[str], None] | None = None,
    progress: Callable[[str, float, float], None] | None = None,
    domain_id: int | None = None,
) -> ScenarioResult:
    """Play one scenario on the rig; writes ``out_dir/NAME/`` and returns its result.

    ``progress(name, rig_time_s, duration_s)`` is called while it plays.
    """
    t_start = time.monotonic()
    sc = load_scenario(name_or_path)
    folder = output_dir(run_folder(out_dir, sc.name))  # inside out_dir and unused
    run = ScenarioRun(sc, folder, pace, domain_id=domain_id)
    error = ""
    phases: dict[str, float] = {}
    mark = time.monotonic()

    def phase(name: str) -> None:
        nonlocal mark
        now = time.monotonic()
        phases[name] = phases.get(name, 0.0) + now - mark
        mark = now

    try:
        run.start()
        if echo is not None:
            echo(f"{sc.name}: ROS domain {run.rig.domain_id}")
        run.begin()
        phase("start")
        run.play(
            progress=None if progress is None else lambda t: progress(sc.name, t, sc.duration_s)
        )
    except (RuntimeError, TimeoutError) as exc:
        error = str(exc).splitlines()[0]
    finally:
        phase("play" if run.started else "start")
        run.stop()
        phase("stop")
    result = run.result(error)
    summary = None
    if report and (run.rig.bag_dir / "metadata.yaml").is_file():
        try:
            summary = analyze_to_dir(
                run.rig.bag_dir, folder, None, None, title=sc.name, timeline="live"
            )
        except Exception as exc:  # a report that fails must not hide the verdict
            (folder / "report_error.txt").write_text(f"{type(exc).__name__}: {exc}\n")
    phase("report")
    result.phases_s = {k: round(v, 3) for k, v in phases.items()}
    result.wall_time_s = time.monotonic() - t_start
    (folder / "result.json").write_text(json.dumps(result.as_json(), indent=2, default=str))
    if report:  # the page a person reads first: the verdict on top, then the figures
        try:
            write_scenario_report(folder, result, sc, run.truth, summary)
        except Exception as exc:  # nor must its page stop a catalogue
            with (folder / "report_error.txt").open("a") as fh:
                fh.write(f"report.html: {type(exc).__name__}: {exc}\n")
    if echo is not None:
        verdict = "PASS" if result.passed else "FAIL"
        echo(
            f"{verdict} {sc.name} ({result.rig_time_s:.1f} s rig time, "
            f"{result.wall_time_s:.1f} s wall)"
        )
        for c in result.checks:
            if not c.passed:
                echo(f"    failed: {c.expectation}: {c.why}")
    return result


def default_jobs() -> int:
    """Scenarios played side by side by default: the cores this process may run on."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not Linux
        return max(os.cpu_count() or 1, 1)


def _worker_started() -> None:
    """A worker process of :func:`run_catalogue`: SIGTERM unwinds it (its nodes stopped in order).

    The caller sends it SIGTERM when it is interrupted; as in ``seal-rig``'s own process, the
    signal raises SystemExit, so ``run_scenario``'s ``finally`` stops the scenario's nodes and
    the bag is closed before the worker exits.
    """

    def terminated(signum: int, frame: Any) -> None:
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, terminated)


def _run_in_worker(
    name: str | Path, out_dir: Path, pace: float | None, report: bool
) -> tuple[ScenarioResult, list[str]]:
    """One scenario in a worker process of :func:`run_catalogue`; its lines kept for the caller.

    Each worker claims its own ROS domain per scenario (:func:`~.session.free_domain`) and sets
    its own process's ROS environment: why scenarios run side by side in processes, not threads.
    """
    lines: list[str] = []
    result = run_scenario(name, out_dir, pace, report, echo=lines.append)
    return result, lines


def run_catalogue(
    names: Sequence[str | Path],
    out_dir: Path,
    pace: float | None = None,
    junit: Path | None = None,
    report: bool = True,
    echo: Callable[[str], None] | None = None,
    progress: Callable[[str, float, float], None] | None = None,
    domain_id: int | None = None,
    jobs: int | None = 1,
) -> list[ScenarioResult]:
    """Play several scenarios, ``jobs`` of them side by side (None: :func:`default_jobs`).

    ``jobs`` > 1: each scenario in a worker process (``concurrent.futures``, new interpreters),
    on a ROS domain of its own; the verdicts, result files and reports are those of a run one
    at a time. The results come back in the order of ``names``; the JUnit file is rewritten as
    each scenario ends (the ones ended so far, in that order), and with more than one scenario
    ``out_dir/index.html`` is written once, at the end (also after a Ctrl-C, with the ones that
    ended). ``progress`` is called for scenarios played one at a time only; ``domain_id`` needs
    ``jobs`` = 1 (one domain holds one rig).
    """
    if junit is not None:
        check_output_file(junit, "--junit")  # before the first scenario, not after the last
    if jobs is None:
        jobs = default_jobs()
    if jobs < 1:
        raise ParameterError(f"--jobs = {jobs} is out of range: must be >= 1")
    if domain_id is not None and jobs > 1 and len(names) > 1:
        raise ParameterError(
            f"--domain = {domain_id} with --jobs = {jobs}: one domain holds one rig at a time; "
            "give --jobs 1 or no --domain"
        )
    done: dict[int, ScenarioResult] = {}

    def ended(i: int, result: ScenarioResult) -> None:
        done[i] = result
        if junit is not None:
            write_junit([done[k] for k in sorted(done)], junit)

    try:
        if jobs == 1 or len(names) <= 1:
            for i, name in enumerate(names):
                ended(i, run_scenario(name, out_dir, pace, report, echo, progress, domain_id))
        else:
            _run_side_by_side(names, out_dir, pace, report, echo, min(jobs, len(names)), ended)
    finally:
        results = [done[k] for k in sorted(done)]
        if len(names) > 1 and results:  # the catalogue's page, once
            index = write_catalogue_index(results, out_dir, junit, len(names))
            if echo is not None:
                echo(f"index: {index}")
    if junit is not None and not results:
        write_junit(results, junit)
    return results


def _run_side_by_side(
    names: Sequence[str | Path],
    out_dir: Path,
    pace: float | None,
    report: bool,
    echo: Callable[[str], None] | None,
    jobs: int,
    ended: Callable[[int, ScenarioResult], None],
) -> None:
    """The scenarios on ``jobs`` worker processes; ``ended(index, result)`` as each ends.

    The workers are new interpreters (spawn): this process may hold rclpy's threads, which a
    fork would copy half-way. The longest scenarios are handed out first, so that the last one
    to start is short. Interrupted (Ctrl-C, SIGTERM), the scenarios not started are cancelled
    and the running ones stop their nodes and keep their bags before this returns.
    """
    order = sorted(
        range(len(names)), key=lambda i: -load_scenario(names[i]).duration_s
    )  # already validated by the caller: loading is cheap
    pool = ProcessPoolExecutor(
        max_workers=jobs,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_worker_started,
    )
    try:
        futures = {pool.submit(_run_in_worker, names[i], out_dir, pace, report): i for i in order}
        for n, fut in enumerate(as_completed(futures), 1):
            result, lines = fut.result()
            if echo is not None:
                for line in lines:
                    if line.startswith(("PASS ", "FAIL ")):
                        line = f"[{n}/{len(names)}] {line}"
                    echo(line)
            ended(futures[fut], result)
    except BaseException:
        # interrupted (Ctrl-C, SIGTERM, an error here): the workers are told (a signal sent to
        # this process alone does not reach them), each stops its scenario's nodes in order
        # (run_scenario's finally) and returns
        for proc in list(getattr(pool, "_processes", {}).values()):
            if proc.is_alive() and proc.pid is not None:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(proc.pid, signal.SIGTERM)
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def write_junit(results: list[ScenarioResult], path: Path) -> None:
    """JUnit XML: one testcase per scenario, a failure naming each expectation that failed."""
    suite = ET.Element(
        "testsuite",
        name="seal_rig scenarios",
        tests=str(len(results)),
        failures=str(sum(not r.passed for r in results)),
        time=f"{sum(r.wall_time_s for r in results):.2f}",
    )
    for r in results:
        case = ET.SubElement(
            suite,
            "testcase",
            classname="seal_rig.scenario",
            name=r.name,
            time=f"{r.wall_time_s:.2f}",
        )
        failed = [c for c in r.checks if not c.passed]
        if failed:
            fail = ET.SubElement(
                case, "failure", message="; ".join(f"{c.expectation}: {c.why}" for c in failed)
            )
            fail.text = json.dumps([asdict(c) for c in failed], indent=2, default=str)
        out = ET.SubElement(case, "system-out")
        out.text = json.dumps(
            {
                "detection_latency_revs": r.detection_latency_revs,
                "false_alarms": r.false_alarms,
                "level_changes_per_min": r.level_changes_per_min,
            },
            default=str,
        )
    root = ET.Element("testsuites")
    root.append(suite)
    path.parent.mkdir(parents=True, exist_ok=True)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)


def catalogue_names() -> list[tuple[str, str]]:
    """(name, one-line description) of every scenario in the catalogue."""
    out = []
    for f in catalogue():
        sc = load_scenario(f)
        out.append((sc.name, sc.description.splitlines()[0] if sc.description else ""))
    return out
