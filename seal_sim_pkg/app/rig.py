"""``seal-rig run``: the whole rig from one command (the job a launch file does).

Starts the rig's nodes as separate processes on a private ROS domain (localhost-only
discovery), shows a live status line (rig time, achieved real-time factor, h_min,
contact force, alarm level when a monitor runs), and stops everything cleanly after
the requested rig time or on Ctrl-C. Node logs go to ``DIR/logs/``.
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

from ..core.params import PARAMETER_SPECS, SIMULATOR_NODE_SPECS, SealParameters, load_parameter_file
from ..interface.contract import LEVEL_NAMES, SHARED_SEAL_PARAMETERS
from ..interface.files import config_dir, preset_path
from ..interface.paramspec import ParameterError
from .report_process import ReportProcess, ReportProcessError
from .session import RigSession

__all__ = ["REPEATED_CTRL_C_S", "run_rig"]

#: Ctrl-C pressed again within this many seconds of the first is the same request (stop the
#: rig, then write its report); a later one, while the report is written, ends the report
REPEATED_CTRL_C_S = 2.0


def _ros_overrides(overrides: dict[str, str]) -> list[str]:
    out: list[str] = []
    for name, value in overrides.items():
        if name not in PARAMETER_SPECS and name not in SIMULATOR_NODE_SPECS:
            raise ParameterError(f"unknown parameter '{name}' in --set; see docs/parameters.md")
        spec = PARAMETER_SPECS[name] if name in PARAMETER_SPECS else SIMULATOR_NODE_SPECS[name][0]
        value = str(value).strip()
        if spec.choices is None and not spec.integer and not spec.boolean:
            # ROS types "-p x:=0" (and "[0, 90]") as integers and refuses them for a double
            # parameter
            if _is_integer_literal(value):
                value += ".0"
            elif value.startswith("[") and value.endswith("]"):
                items = [v.strip() for v in value[1:-1].split(",") if v.strip()]
                value = (
                    "[" + ", ".join(v + ".0" if _is_integer_literal(v) else v for v in items) + "]"
                )
        out += ["-p", f"{name}:={value}"]
    return out


def _is_integer_literal(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


def _validate_before_start(cfg: Path, overrides: dict[str, str]) -> SealParameters:
    """Refuse bad model parameters here, before any process starts."""
    values = load_parameter_file(cfg)
    values.update({k: v for k, v in overrides.items() if k in PARAMETER_SPECS})
    return SealParameters.from_mapping(values)


class _Status:
    def __init__(self, stream: TextIO = sys.stderr) -> None:
        self.stream = stream
        self.tty = stream.isatty()
        self.last = 0.0

    def show(self, line: str, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self.last < (0.25 if self.tty else 5.0):
            return
        self.last = now
        if self.tty:
            self.stream.write("\r" + line[:150].ljust(150))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def run_rig(
    config: str,
    duration_s: float,
    out_dir: Path,
    overrides: dict[str, str] | None = None,
    domain_id: int | None = None,
    monitor_config: Path | None = None,
) -> dict[str, Any]:
    """Run the rig for ``duration_s`` seconds of rig time; returns the run's summary dict.

    Ctrl-C stops the rig in order and the bag's report is written; presses while the nodes
    stop, or within :data:`REPEATED_CTRL_C_S` of the first, are the same request. A Ctrl-C
    while the report is written (after that) ends the report: summary.json is still written,
    with the live figures, ``report_error`` and ``report_interrupted``; the bag is complete,
    and ``seal-rig analyze`` writes its report.
    """
    overrides = dict(overrides or {})
    cfg = preset_path(config)
    params = _validate_before_start(cfg, overrides)
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise ParameterError(
            f"--duration = {duration_s!r} is out of range: must be > 0 s (rig time)"
        )
    sim_args, mon_args = _node_arguments(cfg, overrides, monitor_config)
    interrupted = False
    first_ctrl_c = -math.inf  # monotonic s

    def _sigint(signum: int, frame: FrameType | None) -> None:
        nonlocal interrupted, first_ctrl_c  # Ctrl-C: stop cleanly, keep what was recorded
        if not interrupted:
            first_ctrl_c = time.monotonic()
        interrupted = True

    def _sigint_in_report(signum: int, frame: FrameType | None) -> None:
        if time.monotonic() - first_ctrl_c >= REPEATED_CTRL_C_S:
            raise KeyboardInterrupt  # not a repeat of the Ctrl-C that stopped the rig

    old = signal.signal(signal.SIGINT, _sigint)
    rig = RigSession(
        out_dir, sim_args, mon_args, domain_id=domain_id, interrupted=lambda: interrupted
    )
    codes: dict[str, int | None] = {}
    reports: list[ReportProcess] = []  # the report's process, started once the stream runs

    def start_report_process() -> None:
        # no process to be had (EAGAIN, ENOMEM): the report is written here
        with contextlib.suppress(OSError):
            reports.append(ReportProcess())

    try:
        try:
            rig.start()
            print(
                f"seal-rig run: ROS domain {rig.domain_id}: {cfg.stem} for {duration_s:g} s of "
                f"rig time; logs in {out_dir / 'logs'}",
                file=sys.stderr,
            )
            sim_t, stop_reason = _stream(
                rig, params, duration_s, out_dir, lambda: interrupted, start_report_process
            )
        finally:
            codes = rig.stop()
        # the stream ended by its duration or a Ctrl-C: the report's Ctrl-C from here on (a
        # SIGTERM's SystemExit, or an error, ends the run above with no report; the command
        # line's SIGTERM handler has set SIGINT and SIGTERM aside as the same request)
        signal.signal(signal.SIGINT, _sigint_in_report)
        return _finish_run(
            rig,
            cfg.stem,
            params,
            duration_s,
            sim_t,
            stop_reason,
            codes,
            out_dir,
            monitor_config,
            reports[0] if reports else None,
        )
    finally:
        if signal.getsignal(signal.SIGINT) in (_sigint, _sigint_in_report):
            signal.signal(signal.SIGINT, old)  # (not once a SIGTERM has set it aside)
        for report in reports:
            report.close()


def _finish_run(
    rig: RigSession,
    title: str,
    params: SealParameters,
    duration_s: float,
    sim_t: float,
    stop_reason: str,
    codes: dict[str, int | None],
    out_dir: Path,
    monitor_config: Path | None,
    report_process: ReportProcess | None,
) -> dict[str, Any]:
    """The run's summary from the stopped rig, its report, and summary.json.

    ``report_process``: the process that writes the report (None: this one does).
    """
    summary = _live_summary(rig, title, params, duration_s, sim_t, stop_reason, codes)
    if summary["record_incomplete"]:
        print(
            f"seal-rig run: the record is incomplete: {summary['record_incomplete']}",
            file=sys.stderr,
        )
    elif rig.recorder_problems:  # a disk full for a while: held in memory, written when it could
        summary["recorder_problems"] = rig.recorder_problems
        print(
            f"seal-rig run: the recorder could not write for a while ({rig.recorder_problems[0]}); "
            "it wrote everything once it could: the record is complete",
            file=sys.stderr,
        )
    if (rig.bag_dir / "metadata.yaml").is_file():
        try:
            _add_report(
                summary, rig.bag_dir, out_dir, monitor_config, params, title, sim_t, report_process
            )
        except KeyboardInterrupt:  # a Ctrl-C of its own, not a repeat of the rig's
            summary["report_interrupted"] = True
            summary["report_error"] = "interrupted (Ctrl-C) while the report was written"
            summary["bag_path"] = str(rig.bag_dir)
            print(
                f"\nseal-rig run: report interrupted (Ctrl-C); the bag is complete: "
                f"seal-rig analyze {rig.bag_dir} --out DIR writes it",
                file=sys.stderr,
            )
    try:
        (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    except OSError as exc:
        summary["report_error"] = summary.get("report_error") or str(exc)
        print(f"seal-rig run: summary.json could not be written: {exc}", file=sys.stderr)
    return summary


def _node_arguments(
    cfg: Path, overrides: dict[str, str], monitor_config: Path | None
) -> tuple[list[str], list[str]]:
    """The simulator's and the monitor's command-line arguments (after ``--ros-args``)."""
    # the stream starts once the monitor and the recorder are matched on every block topic:
    # both see the run from t = 0
    sim_args = [
        "--params-file",
        str(cfg),
        "-p",
        "wait_for_subscribers:=2",
        *_ros_overrides(overrides),
    ]
    # the monitor reads the preset too: its '/**' section holds the seal's sigma and C0
    mon_args = [
        "--params-file",
        str(monitor_config or (config_dir() / "monitor.yaml")),
        "--params-file",
        str(cfg),
        *_ros_overrides({k: v for k, v in overrides.items() if k in SHARED_SEAL_PARAMETERS}),
    ]
    return sim_args, mon_args


def _stream(
    rig: RigSession,
    params: SealParameters,
    duration_s: float,
    out_dir: Path,
    interrupted: Callable[[], bool],
    on_streaming: Callable[[], None],
) -> tuple[float, str]:
    """Follow the running rig with a status line until ``duration_s`` of rig time or Ctrl-C.

    Returns the rig time reached and why it stopped; ``on_streaming`` is called once the
    stream has begun.
    """
    status = _Status()
    stop_reason = "duration reached"
    sim_t = 0.0
    t_start = time.monotonic()
    first = None
    seen = 0
    while True:
        time.sleep(0.05)
        rig.wait(lambda: True, 1.0, "")  # take what arrived; nodes watched
        if first is None and rig.truth:
            first = time.monotonic()
            print(f"streaming after {first - t_start:.1f} s start-up", file=sys.stderr)
            on_streaming()
        if rig.truth:
            sim_t = rig.data_time()
        last = rig.truth[seen:] or rig.truth[-1:]
        seen = len(rig.truth)
        h_sigma = min((r.h_min_over_sigma for r in last), default=math.nan)
        f_max = max((r.f_z_max_N for r in last), default=math.nan)
        vals = rig.sim_status
        rtf = float(vals.get("achieved_real_time_factor", "nan"))
        level = LEVEL_NAMES.get(rig.level, "-") if rig.level is not None else "-"
        status.show(
            f"rig time {sim_t:8.3f} / {duration_s:g} s  x{rtf:5.2f} real time  "
            f"h_min {h_sigma * params.surface_sigma / params.clearance:6.3f} C0 "
            f"({h_sigma:5.2f} sigma)  contact force {f_max:8.3f} N  alarm {level}"
        )
        if sim_t >= duration_s:
            break
        if interrupted():
            stop_reason = "interrupted (Ctrl-C)"
            break
        if first is None and time.monotonic() - t_start > 120:
            raise RuntimeError(
                "the simulator published nothing within 120 s; see "
                + str(out_dir / "logs" / "simulator.log")
            )
    status.show(f"rig time {sim_t:8.3f} s: {stop_reason}", force=True)
    status.done()
    return sim_t, stop_reason


def _live_summary(
    rig: RigSession,
    config_name: str,
    params: SealParameters,
    duration_s: float,
    sim_t: float,
    stop_reason: str,
    codes: dict[str, int | None],
) -> dict[str, Any]:
    """The run's summary as this process saw it live (the report adds the bag's figures)."""
    h_min_sigma = min((r.h_min_over_sigma for r in rig.truth), default=math.nan)
    return {
        "config": config_name,
        "duration_s": duration_s,
        "rig_time_s": sim_t,
        "stop_reason": stop_reason,
        "ros_domain_id": rig.domain_id,
        "h_min_over_C0_min": (
            h_min_sigma * params.surface_sigma / params.clearance
            if math.isfinite(h_min_sigma)
            else None
        ),
        "h_min_over_sigma_min": h_min_sigma if math.isfinite(h_min_sigma) else None,
        "contact_force_max_N": max((r.f_z_max_N for r in rig.truth), default=0.0),
        "exit_codes": codes,
        # the data time the live monitor had analysed when it was stopped: the end of the last
        # block streamed, unless it fell more than a second behind (RigSession.stop)
        "monitor_data_time_s": (seen if math.isfinite(seen := rig.monitor_data_time()) else None),
        # as seen by this process; replaced by the bag's when recorded
        "live_alarm_events": [
            {"level": a.level_name, "data_time_s": a.t, "message": a.message} for a in rig.alarms
        ],
        "alarm_changes_missed": rig.alarms_missed(),
        # the recorder could not write everything (a full disk): the bag holds less than the run
        "record_incomplete": rig.record_incomplete(),
    }


def _add_report(
    summary: dict[str, Any],
    bag_dir: Path,
    out_dir: Path,
    monitor_config: Path | None,
    params: SealParameters,
    title: str,
    sim_t: float,
    report_process: ReportProcess | None,
) -> None:
    """Analyse the recorded bag into ``out_dir`` (the report) and add its figures to ``summary``.

    In ``report_process`` when there is one (it forks its bag reader, which this process, with
    ROS in it, does not), else here; a report process that fails writes it here once more.
    """
    print("writing the report ...", file=sys.stderr)
    status = _Status()

    def progress(fraction: float, data_s: float) -> None:
        status.show(
            f"report: {100 * fraction:5.1f} % of the bag, t = {data_s:.1f} s", fraction >= 1
        )

    seal = {"surface_sigma": params.surface_sigma, "clearance": params.clearance}
    try:
        offline: dict[str, Any] | None = None
        if report_process is not None:
            try:
                offline = report_process.analyze(
                    bag_dir, out_dir, monitor_config, seal, title, progress
                )
            except ReportProcessError as exc:
                if exc.reported:  # the analysis itself failed: once is enough
                    raise
                print(
                    f"seal-rig run: the report process failed ({exc}); writing it here",
                    file=sys.stderr,
                )
        if offline is None:
            from seal_monitor_pkg.core.offline import analyze_to_dir

            offline = analyze_to_dir(
                bag_dir, out_dir, monitor_config, seal, title=title, progress=progress
            )
    except (OSError, ReportProcessError) as exc:  # a full disk, an analysis that failed
        summary["report_error"] = str(exc)
        print(f"seal-rig run: the report could not be written: {exc}", file=sys.stderr)
        offline = {}
    status.done()
    summary.update(offline)  # offline figures, offline alarm_events and the bag's live_alarm_events
    summary["bag_path"] = str(bag_dir)
    # the rig time the bag holds, when this process's listener saw less of the ground truth
    # (its subscription matched after the stream began, on a loaded machine)
    span = offline.get("data_time_span_s")
    if span is not None and math.isfinite(span[1]):
        summary["rig_time_s"] = max(sim_t, float(span[1]))
