"""``seal-rig`` command line: offline simulation without ROS, and the rig on ROS 2.

seal-rig simulate CONFIG [--set NAME=VALUE]... [--tau-end TAU] [--output-rate HZ]
                  [--series-precision float64|float32] [--no-plots] --out DIR
seal-rig run CONFIG [--duration SECONDS] [--out DIR] [--set NAME=VALUE]...
seal-rig analyze BAG [--out DIR] [--quiet]
seal-rig play BAG [--rate R]
seal-rig scenario list | check NAME|FILE... | run NAME|FILE...|--all [--jobs N] [--junit FILE]
    --out DIR
seal-rig sweep SPEC.yaml --out DIR [--workers N | --scheduler ADDRESS]
seal-rig sweep plot DIR --x NAME --y NAME [--z FIGURE]... [--where NAME=VALUE]...
seal-rig chart SPEC [--out DIR]
seal-rig view [--domain N] [--namespace NS] [--web-port P] [--no-browser] | --bag DIR [--rate R]
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import json
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

from ..core.params import PARAMETER_SPECS, SealParameters, load_parameter_file
from ..interface.contract import TOPIC_CLOCK
from ..interface.files import load_yaml, output_dir, parse_value, preset_path
from ..interface.lifetime import die_with_parent
from ..interface.paramspec import ParameterError
from .figures import RUN_FIGURES, figure_data, pressure_fields
from .paths import check_out_dir, check_output_file, check_run_folders

# The monitor core (scipy.signal, rosbags), matplotlib and the bag reader load with the commands
# that use them: `seal-rig simulate --no-plots` imports none of them (docs/performance.md).

if TYPE_CHECKING:
    from ..core.simulation import Series

__all__ = [
    "SERIES_PRECISIONS",
    "FigureWorkers",
    "console_main",
    "main",
    "simulate_to_dir",
    "write_series",
]

#: ``--series-precision``: the dtype of the sampled channels in series.npz (t, tau and the
#: unwrapped shaft angle stay float64: float32 cannot resolve one sample of them in long runs)
SERIES_PRECISIONS = ("float64", "float32")
_FLOAT64_CHANNELS = ("t", "tau", "shaft_angle")


def _parse_set(items: list[str]) -> dict[str, object]:
    out: dict[str, object] = {}
    for item in items:
        if "=" not in item:
            raise ParameterError(f"--set expects NAME=VALUE, got {item!r}")
        name, value = item.split("=", 1)
        name = name.strip()
        if name not in PARAMETER_SPECS:
            raise ParameterError(f"unknown parameter '{name}' in --set; see docs/parameters.md")
        out[name] = value.strip()  # SealParameters coerces and validates
    return out


class _Progress:
    """One-line progress display on stderr (rig time, fraction, achieved real-time factor)."""

    def __init__(self, total_s: float, stream: TextIO = sys.stderr) -> None:
        self.total = total_s
        self.start = time.perf_counter()
        self.stream = stream
        self.last = 0.0
        self.tty = stream.isatty()

    def __call__(self, fraction: float, sim_t: float) -> None:
        now = time.perf_counter()
        if now - self.last < (0.2 if self.tty else 5.0) and fraction < 1.0:
            return
        self.last = now
        wall = now - self.start
        rtf = sim_t / wall if wall > 0 else 0.0
        bar = "#" * int(30 * fraction)
        line = f"[{bar:<30}] {100 * fraction:5.1f}%  t = {sim_t:8.4f} s  x{rtf:5.2f} real time"
        self.stream.write(("\r" if self.tty else "") + line + ("" if self.tty else "\n"))
        if fraction >= 1.0 and self.tty:
            self.stream.write("\n")
        self.stream.flush()


def write_series(
    path: Path,
    series: Series,
    params: SealParameters,
    output_rate: float | None = None,
    precision: str = "float64",
) -> None:
    """Write the time series as series.npz: one array per channel (SI units), uncompressed.

    ``output_rate`` (Hz) keeps every k-th sample, k = round(sample_rate / output_rate) (default:
    every sample); ``precision`` ("float64" or "float32") is the dtype of the channels other than
    t, tau and shaft_angle. Besides the channels the file holds ``sample_rate_hz`` (the rate of
    the written samples) and ``stride`` (k). An uncompressed npz (zip of .npy files) writes at
    disk speed and loads with ``np.load(path)[name]``; zlib compression saved 6 % of the size of
    float64 samples and cost 1.5 s per 20 MB (docs/performance.md).
    """
    if precision not in SERIES_PRECISIONS:
        raise ParameterError(
            f"series precision {precision!r} is not allowed: must be one of "
            + ", ".join(repr(x) for x in SERIES_PRECISIONS)
        )
    from ..core.kernels import METER_COLUMNS, SAMPLE_COLUMNS

    stride = _output_stride(params, output_rate)
    data = series.data[::stride]
    dtype = np.dtype(precision)

    def channel(name: str, values: np.ndarray) -> np.ndarray:
        return np.asarray(values, dtype=np.float64 if name in _FLOAT64_CHANNELS else dtype)

    arrays: dict[str, Any] = {
        name: channel(name, data[:, i]) for i, name in enumerate(SAMPLE_COLUMNS)
    }
    arrays["tau"] = channel("tau", data[:, 0] * params.shaft_speed)
    arrays["shaft_angle_wrapped"] = channel(
        "shaft_angle_wrapped", np.mod(data[:, SAMPLE_COLUMNS.index("shaft_angle")], 2.0 * math.pi)
    )
    meters = series.meters[::stride]
    for i, name in enumerate(METER_COLUMNS):
        arrays[name] = channel(name, meters[:, i])
    arrays["probes"] = np.asarray(series.probes[::stride], dtype=dtype)
    arrays["probe_angles_rad"] = series.probe_angles_rad
    arrays["probe_radius_m"] = np.array(series.probe_radius_m)
    arrays["sample_rate_hz"] = np.array(params.sample_rate / stride)
    arrays["stride"] = np.array(stride)
    np.savez(path, **arrays)


def _output_stride(params: SealParameters, output_rate: float | None) -> int:
    """The sample stride of ``--output-rate`` (refused outside (0, sample_rate])."""
    if output_rate is None:
        return 1
    rate = float(output_rate)
    if not (math.isfinite(rate) and 0.0 < rate <= params.sample_rate):
        raise ParameterError(
            f"--output-rate = {output_rate!r} is out of range: must be in "
            f"(0, {params.sample_rate:g}] Hz (the sample_rate)"
        )
    return max(1, round(params.sample_rate / rate))


class FigureWorkers:
    """Draws a run's figures in worker processes beside the run.

    Started before the run, the workers import matplotlib and draw a warm-up figure (fonts,
    tick machinery: 0.3-0.4 s of CPU a process pays once) while this process integrates, then
    each draws the figures it is sent, one at a time, from their data
    (:func:`figures.figure_data`: what the figure shows, a few hundred kB however long the run;
    :func:`plots.draw_figure`): a 3-revolution run with its six figures ends sooner than drawn
    in one process (docs/performance.md). The workers are forked, so they start at once and need
    not import the package again; where ``fork`` is not available (or there is one CPU),
    ``simulate_to_dir`` draws in its own process.

    Each worker has its own job queue and result pipe (nothing shared between workers: a pool's
    common task queue is guarded by a lock that a worker killed while waiting on it never
    releases, and the pool's own shutdown then waits on it for ever). :meth:`files` raises the
    error of a figure that failed, and ``ChildProcessError`` as soon as a worker dies.
    """

    def __init__(self, workers: int) -> None:
        ctx = multiprocessing.get_context("fork")
        self._workers: list[tuple[Any, Any, Any]] = []  # (process, job queue, result pipe)
        try:
            for _ in range(workers):
                jobs = ctx.Queue()
                results, child_end = ctx.Pipe(duplex=False)
                proc = ctx.Process(
                    target=_figure_worker, args=(jobs, child_end, os.getpid()), daemon=True
                )
                proc.start()
                child_end.close()
                self._workers.append((proc, jobs, results))
        except BaseException:
            self.close()
            raise
        self._names: list[str] = []
        self._owner: list[int] = []

    @staticmethod
    def available(workers: int) -> int:
        """How many workers to start: ``workers``, or 0 where fork or a second CPU is missing."""
        if workers < 1 or "fork" not in multiprocessing.get_all_start_methods():
            return 0
        cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
        return min(workers, cpus or 1) if (cpus or 1) > 1 else 0

    def submit(self, kind: str, *args: Any) -> None:
        """Queue figure ``kind`` (a name of ``figures.RUN_FIGURES`` or "pressure") with its data.

        The figures go to the workers in turn; the queue's feeder thread sends them, so this
        does not wait for a busy worker.
        """
        k = len(self._names) % len(self._workers)
        self._workers[k][1].put((len(self._names), kind, args))
        self._names.append(kind)
        self._owner.append(k)

    def files(self, timeout_s: float = 600.0) -> list[str]:
        """The files of the figures submitted, in order, once all are drawn; stops the workers."""
        from multiprocessing.connection import wait

        try:
            out: list[str | None] = [None] * len(self._names)
            deadline = time.monotonic() + timeout_s
            live = set(range(len(self._workers)))
            while any(f is None for f in out):
                watch = [self._workers[k][2] for k in live] + [
                    self._workers[k][0].sentinel for k in live
                ]
                if not watch or not wait(watch, max(deadline - time.monotonic(), 0.0)):
                    raise TimeoutError(f"figures not drawn within {timeout_s:g} s")
                for k in sorted(live):
                    proc, _, pipe = self._workers[k]
                    try:
                        while pipe.poll():
                            index, ok, value = pipe.recv()
                            if not ok:
                                raise value
                            out[index] = value
                    except EOFError:  # the worker is gone (its results so far are read)
                        live.discard(k)
                    if not proc.is_alive():
                        live.discard(k)
                    waiting = [
                        self._names[i]
                        for i, f in enumerate(out)
                        if f is None and self._owner[i] == k
                    ]
                    if waiting and k not in live:
                        raise ChildProcessError(
                            f"figure worker {proc.pid} exited (code {proc.exitcode}) before "
                            f"drawing {', '.join(waiting)}"
                        )
            return [str(f) for f in out]
        finally:
            self.close()

    def close(self) -> None:
        """Stop the workers (what they have not drawn is lost)."""
        for proc, jobs, _ in self._workers:
            if proc.is_alive():
                jobs.put(None)
        for proc, jobs, results in self._workers:
            proc.join(2.0)
            if proc.is_alive():
                proc.kill()
                proc.join()
            jobs.close()
            jobs.cancel_join_thread()  # a dead worker's unread jobs must not hold up the exit
            results.close()
        self._workers = []


def _figure_worker(jobs: Any, results: Any, parent_pid: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the command line's handler
    # a parent killed outright leaves the job queue open (this process holds both its ends):
    # without this the worker would wait for jobs for ever
    die_with_parent(parent_pid)
    failed: BaseException | None = None
    try:
        from .plots import warm_up

        warm_up()
    except Exception as exc:  # reported with every figure asked for
        failed = exc
    while (job := jobs.get()) is not None:
        index, kind, args = job
        try:
            if failed is not None:
                raise failed
            reply: tuple[int, bool, str | Exception] = (index, True, str(_draw_figure(kind, *args)))
        except Exception as exc:
            reply = (index, False, exc)
        try:
            results.send(reply)
        except Exception:  # the error itself does not pickle: its text does
            results.send((index, False, RuntimeError(f"{kind}: {reply[2]!r}")))


def _draw_figure(kind: str, *args: Any) -> Any:
    from . import plots

    if kind == "pressure":
        return plots.draw_pressure_maps(*args)
    return plots.draw_figure(kind, *args)


def simulate_to_dir(
    params: SealParameters,
    out_dir: Path,
    title: str = "",
    progress: bool = True,
    *,
    output_rate: float | None = None,
    precision: str = "float64",
    plots: bool = True,
    figure_workers: int = 0,
    figures: FigureWorkers | _FiguresHere | None = None,
) -> dict[str, Any]:
    """Run ``params`` and write summary.json, series.npz and (unless ``plots`` is False) the plots.

    ``output_rate`` and ``precision`` apply to series.npz only (:func:`write_series`); the summary
    and the plots always use every sample. ``figure_workers`` > 0 draws the figures in that many
    worker processes started before the run (:class:`FigureWorkers`; the command line uses 2);
    ``figures``: a drawer started by the caller (:func:`figure_drawer`), closed here.
    """
    try:
        _output_stride(params, output_rate)  # refuse a bad rate before running
        output_dir(out_dir)
        if figures is None and plots:
            figures = figure_drawer(figure_workers)
        return _simulate_to_dir(params, out_dir, title, progress, output_rate, precision, figures)
    finally:
        if figures is not None:
            figures.close()


def _simulate_to_dir(
    params: SealParameters,
    out_dir: Path,
    title: str,
    progress: bool,
    output_rate: float | None,
    precision: str,
    figures: FigureWorkers | _FiguresHere | None,
) -> dict[str, Any]:
    """:func:`simulate_to_dir`'s run, files and figures (``figures`` closed by the caller)."""
    from .runs import summary_of_run  # numba and the kernels: after the figure workers' fork

    t_end = params.tau_end / params.shaft_speed
    summary, series, sim = summary_of_run(
        params, title, progress=_Progress(t_end) if progress else None
    )
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    # the series before the figures: a failure in drawing must not cost the samples
    write_series(out_dir / "series.npz", series, params, output_rate, precision)
    summary["plots"] = []
    if figures is not None:
        for name in RUN_FIGURES:
            figures.submit(name, figure_data(name, series, params, summary), out_dir, title)
        if not sim.failed:
            # Fig. 6: the pressure fields at the instant of largest contact force in one more
            # revolution
            rev = 2.0 * math.pi / params.shaft_speed
            best_f, best_y, best_t = -1.0, sim.state, sim.time
            t_next = sim.time
            for _ in range(64):
                t_next += rev / 64
                s = sim.advance(t_next)
                if len(s) and s.contact_f_z[-1] > best_f:
                    best_f, best_y = float(s.contact_f_z[-1]), sim.state
                    best_t = float(s.t[-1])
            fields = pressure_fields(sim.setup, best_y)
            figures.submit("pressure", fields, out_dir, best_t, title)
        summary["plots"] = figures.files()
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


class _FiguresHere:
    """:class:`FigureWorkers`' interface, drawing each figure in this process as it comes."""

    def __init__(self) -> None:
        self._files: list[str] = []

    def submit(self, kind: str, *args: Any) -> None:
        self._files.append(str(_draw_figure(kind, *args)))

    def files(self) -> list[str]:
        return self._files

    def close(self) -> None:
        pass


def figure_drawer(figure_workers: int) -> FigureWorkers | _FiguresHere:
    """``figure_workers`` workers where they can be had, else this process.

    Started before the run's numba and kernels are imported (:func:`simulate_to_dir`), the
    workers import matplotlib meanwhile and carry neither.
    """
    workers = FigureWorkers.available(figure_workers)
    if workers:
        try:
            return FigureWorkers(workers)
        except OSError:  # no processes to be had (EAGAIN, ENOMEM): draw here
            pass
    return _FiguresHere()


def check_series_fits(params: SealParameters, fraction: float = 0.5) -> None:
    """Refuse a run whose series would not fit in ``fraction`` of the memory available now.

    The series is held in memory for the summary and the plots (8 bytes per value, the
    sample columns, the meters and three probes).
    """
    from ..core.kernels import METER_COLUMNS, SAMPLE_COLUMNS

    per_s = params.sample_rate * (len(SAMPLE_COLUMNS) + len(METER_COLUMNS) + 3) * 8.0
    need = per_s * params.tau_end / params.shaft_speed
    avail = _available_memory_bytes()
    if avail is not None and need > fraction * avail:
        fits_tau = fraction * avail / per_s * params.shaft_speed
        raise ParameterError(
            f"parameter 'tau_end' = {params.tau_end:g} needs {need / 1e9:.1f} GB for the series "
            f"at sample_rate {params.sample_rate:g} Hz; {avail / 1e9:.1f} GB are available: at "
            f"most tau_end = {fits_tau:.3g} fits (or lower sample_rate)"
        )


def _available_memory_bytes() -> float | None:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def _cmd_simulate(args: argparse.Namespace) -> int:
    path = preset_path(args.config)
    overrides = _parse_set(args.set or [])
    if args.tau_end is not None:
        overrides["tau_end"] = args.tau_end
    values = load_parameter_file(path)
    values.update(overrides)
    params = SealParameters.from_mapping(values)
    check_out_dir(args.out)
    if args.check_convergence:  # refuse a bad check before the run
        from .convergence import finer_level

        finer_level(params.fidelity)
        if not args.check_window > 0.0:
            raise ParameterError(
                f"--check-window = {args.check_window:g} is out of range: must be > 0 rad"
            )
    # the figure workers first: they import matplotlib while this process imports numba and the
    # kernels (from check_series_fits on); a refusal below stops them, with nothing written
    figures = None if args.no_plots else figure_drawer(2)
    try:
        check_series_fits(params)
        out = output_dir(args.out)
        print(
            f"simulating {path.name} ({params.fidelity} fidelity, "
            f"tau_end = {params.tau_end:g}) -> {out}",
            file=sys.stderr,
        )
        summary = simulate_to_dir(
            params,
            out,
            title=path.stem,
            progress=not args.quiet,
            output_rate=args.output_rate,
            precision=args.series_precision,
            plots=not args.no_plots,
            figures=figures,
        )
    finally:
        if figures is not None:
            figures.close()
    print(f"status: {summary['status']}; real-time factor {summary['real_time_factor']:.2f}")
    if "h_min_over_C0" in summary:
        print(
            f"h_min/C0 in [{summary['h_min_over_C0']['min']:.3f}, "
            f"{summary['h_min_over_C0']['max']:.3f}], "
            f"h_min/sigma >= {summary['h_min_over_sigma_min']:.2f}, "
            f"contact force max {summary['contact_force_max_N']:.3g} N, "
            f"contact time fraction {summary['contact_time_fraction']:.3f}"
        )
    print(f"summary: {out / 'summary.json'}; series: {out / 'series.npz'}")
    if summary["plots"]:
        print("plots:   " + "  ".join(summary["plots"]))
    if args.check_convergence:
        _check_convergence(args, params, summary, out)
    return 0 if summary["status"] == "ok" else 3


def _check_convergence(
    args: argparse.Namespace, params: SealParameters, summary: dict[str, Any], out: Path
) -> None:
    """``--check-convergence``: the case against the next finer level, into summary.json."""
    from .convergence import check_convergence, check_lines

    show = None
    if not args.quiet:

        def show(what: str, fraction: float) -> None:
            bar = "#" * int(30 * fraction)
            end = "\n" if fraction >= 1.0 or not sys.stderr.isatty() else ""
            sys.stderr.write(f"\rcheck: [{bar:<30}] {100 * fraction:5.1f}%  {what}{end}")
            sys.stderr.flush()

    report = check_convergence(
        params, summary, args.check_window, args.check_realisations, progress=show
    )
    summary["convergence_check"] = report
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    lines = check_lines(report)
    for line in lines:
        print(line, file=sys.stderr if line.startswith("warning") else sys.stdout)


def _cmd_run(args: argparse.Namespace) -> int:
    overrides = _parse_overrides(args.set)
    stem = preset_path(args.config).stem
    out = Path(args.out) if args.out else Path("runs") / f"{stem}-{time.strftime('%Y%m%d-%H%M%S')}"
    check_out_dir(out)
    bag = out / "bag"
    if bag.is_dir() and any(bag.iterdir()):  # the recorder would refuse it once the nodes are up
        raise ParameterError(f"--out '{out}' holds a previous run's bag; choose another --out")
    from .rig import run_rig  # needs ROS: imported only by the commands that use it

    try:
        summary = run_rig(args.config, args.duration, out, overrides, domain_id=args.domain)
    except KeyboardInterrupt:
        print("seal-rig run: interrupted; nodes stopped", file=sys.stderr)
        return 130
    print(f"run: {summary['stop_reason']} at rig time {summary['rig_time_s']:.3f} s")
    if summary["h_min_over_C0_min"] is not None:
        print(
            f"h_min >= {summary['h_min_over_C0_min']:.3f} C0 "
            f"({summary['h_min_over_sigma_min']:.2f} sigma), "
            f"contact force max {summary['contact_force_max_N']:.3g} N"
        )
    for ev in summary.get("alarm_events", []):
        print(f"  alarm {ev['level']:5s} at t = {ev['data_time_s']:.4f} s: {ev['message']}")
    if summary.get("report"):
        print(f"report:  {out / 'report.html'} (PNGs alongside); bag: {summary.get('bag_path')}")
    print(f"summary: {out / 'summary.json'}; node logs: {out / 'logs'}")
    if summary.get("record_incomplete"):
        print(f"record:  INCOMPLETE: {summary['record_incomplete']}")
    if summary.get("report_interrupted"):  # the user's Ctrl-C while the report was written
        return 130
    # a record that lost data, or a report that could not be written, is not a finished run
    return 1 if summary.get("record_incomplete") or summary.get("report_error") else 0


def _parse_overrides(items: list[str] | None) -> dict[str, str]:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ParameterError(f"--set expects NAME=VALUE, got {item!r}")
        name, value = item.split("=", 1)
        out[name.strip()] = value.strip()
    return out


def _cmd_analyze(args: argparse.Namespace) -> int:
    from seal_monitor_pkg.core.offline import analyze_to_dir  # the monitor core: analyze only

    bag = Path(args.bag)
    if not (bag / "metadata.yaml").is_file():
        raise ParameterError(f"'{bag}' is not a rosbag2 bag folder (no metadata.yaml)")
    check_out_dir(args.out if args.out else bag.parent / "analysis")
    out = output_dir(args.out if args.out else bag.parent / "analysis")
    overrides = {k: parse_value(v) for k, v in _parse_overrides(args.set).items()}
    summary = analyze_to_dir(
        bag,
        out,
        Path(args.monitor_config) if args.monitor_config else None,
        overrides,
        title=bag.parent.name,
        # the data time analysed and how many times faster than the rig recorded it
        progress=None if args.quiet else _Progress(0.0),
    )
    for damaged in summary.get("bag_damaged", []):
        print(f"seal-rig analyze: warning: damaged split skipped: {damaged}", file=sys.stderr)
    for ev in summary.get("alarm_events", []):
        print(f"  {ev['data_time_s']:10.4f} s  {ev['level']:5s}  {ev['message']}")
    print(f"report: {out / 'report.html'}; summary: {out / 'summary.json'}")
    return 0


def _cmd_play(args: argparse.Namespace) -> int:
    from ..ros.player import play_bag  # needs ROS: imported only by the commands that use it

    bag = Path(args.bag)
    if not (args.rate >= 0 and math.isfinite(args.rate)):
        raise ParameterError(
            f"--rate = {args.rate!r} is out of range: must be >= 0 (0 = as fast as possible)"
        )
    if args.wait_for_subscribers < 0:
        raise ParameterError(
            f"--wait-for-subscribers = {args.wait_for_subscribers} is out of range: must be >= 0"
        )

    def progress(done: int, total: int) -> None:
        sys.stderr.write(f"\rplayed {done} / {total} messages")
        sys.stderr.flush()

    try:
        counts = play_bag(
            bag,
            rate=args.rate,
            topics=args.topics.split(",") if args.topics else None,
            wait_for_subscribers=args.wait_for_subscribers,
            progress=progress,
            warn=lambda text: print(f"seal-rig play: warning: {text}", file=sys.stderr),
        )
    except TimeoutError as exc:
        print(
            f"seal-rig play: {exc} (is the consumer running on this ROS_DOMAIN_ID? "
            "--wait-for-subscribers 0 starts at once)",
            file=sys.stderr,
        )
        return 3
    sys.stderr.write("\n")
    for topic, n in counts.items():
        print(f"  {topic}: {n} messages")
    return 0


def _scenario_jobs(args: argparse.Namespace, n_scenarios: int) -> int | None:
    """``--jobs`` checked, importing nothing (before anything runs); None: the default.

    The default is the cores this process may use (``run_catalogue``), 1 with ``--domain``: one
    domain holds one rig.
    """
    if args.jobs is None:
        return 1 if args.domain is not None else None
    if args.jobs < 1:
        raise ParameterError(f"--jobs = {args.jobs} is out of range: must be >= 1")
    if args.domain is not None and args.jobs > 1 and n_scenarios > 1:
        raise ParameterError(
            f"--domain = {args.domain} with --jobs = {args.jobs}: one domain holds one rig at a "
            "time; give --jobs 1 or no --domain"
        )
    return int(args.jobs)


def _cmd_scenario(args: argparse.Namespace) -> int:
    from ..core.scenario import catalogue, load_scenario

    if args.action == "list":
        from .scenario import catalogue_names

        for name, description in catalogue_names():
            print(f"{name}\t{description}")
        return 0
    names: list[str] = [str(p) for p in catalogue()] if args.all else list(args.scenarios)
    if not names:
        raise ParameterError("name one or more scenarios (seal-rig scenario list) or give --all")
    scenarios = [load_scenario(n) for n in names]  # every file validated before anything runs
    seen: set[str] = set()
    for sc in scenarios:
        if sc.name in seen:
            raise ParameterError(f"scenario name '{sc.name}' is given twice ({sc.path})")
        seen.add(sc.name)
    if args.action == "check":
        for sc in scenarios:
            print(f"ok {sc.name}: {len(sc.expect)} expectations, {sc.duration_s:g} s rig time")
        return 0
    if args.out is None:
        raise ParameterError("scenario run needs --out DIR (results, bags and reports go there)")
    if args.pace is not None and not 0.0 <= args.pace <= 100.0:
        raise ParameterError(f"--pace = {args.pace!r} is out of range: must be in [0, 100]")
    jobs = _scenario_jobs(args, len(scenarios))
    # every output checked before anything runs: inside --out, unused, not inside a bag; the
    # JUnit file writable now, not found unwritable after every scenario ran
    check_out_dir(args.out)
    check_run_folders(args.out, [sc.name for sc in scenarios])
    if args.junit:
        check_output_file(args.junit, "--junit")
    out = output_dir(args.out)
    from .scenario import run_catalogue  # needs ROS: imported only by the commands that use it

    tty = sys.stderr.isatty()

    def progress(name: str, t: float, duration: float) -> None:
        if tty:
            sys.stderr.write(f"\r  {name}: rig time {t:6.2f} / {duration:g} s")
            sys.stderr.flush()

    try:
        results = run_catalogue(
            [sc.path for sc in scenarios],
            out,
            pace=args.pace,
            junit=Path(args.junit) if args.junit else None,
            report=not args.no_report,
            echo=lambda line: print(("\r" if tty else "") + line, flush=True),
            progress=progress,
            domain_id=args.domain,
            jobs=jobs,
        )
    except KeyboardInterrupt:  # Ctrl-C: the running scenarios' nodes are stopped, bags kept
        print("seal-rig scenario run: interrupted; nodes stopped, bags kept", file=sys.stderr)
        return 130
    failed = [r.name for r in results if not r.passed]
    print(
        f"{len(results) - len(failed)} of {len(results)} scenarios passed"
        + (f"; failed: {', '.join(failed)}" if failed else "")
        + f"; results in {out}"
        + (f", JUnit XML {args.junit}" if args.junit else "")
    )
    return 1 if failed else 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    # needs dask/distributed/pyarrow (extra "sweep")
    from .sweep import estimate_cost, load_spec, run_sweep

    if args.workers is not None and args.scheduler is not None:
        raise ParameterError("give --workers (a local cluster) or --scheduler, not both")
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers = {args.workers} is out of range: must be >= 1")
    if args.max_cases < 1:
        raise ParameterError(f"--max-cases = {args.max_cases} is out of range: must be >= 1")
    check_out_dir(args.out)
    spec = load_spec(args.spec, max_cases=args.max_cases)  # the case limit before any value
    workers = None if args.scheduler else (args.workers or os.cpu_count() or 1)
    where = args.scheduler or f"a local cluster of {workers} workers"
    # the size and the cost first: validating 100,000 cases takes a minute or more
    print(f"sweep {args.spec}: {estimate_cost(spec).describe(workers)}", file=sys.stderr)
    cases = spec.cases()  # every case validated before anything starts
    print(f"sweep {args.spec}: {len(cases)} cases on {where} -> {args.out}", file=sys.stderr)
    try:
        rep = run_sweep(
            spec,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            check_convergence=args.check_convergence,
        )
    except KeyboardInterrupt:
        print("seal-rig sweep: interrupted; finished cases are recorded", file=sys.stderr)
        return 130
    except (OSError, TimeoutError) as exc:  # no scheduler at that address, ...
        print(f"seal-rig sweep: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    print(
        f"{rep.ran} cases run ({rep.failed} failed), {rep.skipped} recorded before, "
        f"on {rep.workers} workers in {rep.wall_time_s:.1f} s (start-up {rep.startup_s:.1f} s)"
    )
    print(f"records: {Path(args.out) / 'parts'}; maps: seal-rig sweep plot {args.out} --x X --y Y")
    return 0 if rep.failed == 0 else 3


def _parse_where(items: list[str] | None) -> dict[str, float]:
    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        try:
            if not sep:
                raise ValueError
            out[name.strip()] = float(value)
        except ValueError:
            raise ParameterError(f"--where expects NAME=NUMBER, got {item!r}") from None
    return out


def _cmd_sweep_plot(args: argparse.Namespace) -> int:
    from .sweep import SweepPartWarning
    from .sweep_plots import plot_sweep

    out = Path(args.dir)
    if not (out / "parts").is_dir():
        raise ParameterError(f"'{out}' holds no sweep records (no parts/ folder)")
    for name in (args.x, args.y):
        if name not in PARAMETER_SPECS:
            raise ParameterError(f"unknown parameter '{name}' for --x/--y; see docs/parameters.md")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SweepPartWarning)
        try:
            files = plot_sweep(
                out, args.x, args.y, args.z, _parse_where(args.where), not args.no_linear
            )
        finally:  # a damaged part: named, its cases left out (a re-run records them)
            for w in caught:
                if issubclass(w.category, SweepPartWarning):
                    print(f"seal-rig sweep plot: warning: {w.message}", file=sys.stderr)
                else:
                    warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    print("maps: " + "  ".join(str(f) for f in files))
    return 0


def _chart_inputs(source: str) -> tuple[SealParameters, np.ndarray, np.ndarray]:
    """Parameters, speeds and run-outs of a chart: from a sweep spec or a parameter file."""
    from .sweep import load_spec

    path = Path(source)
    doc = load_yaml(path, "chart spec") if path.is_file() else None  # keys once, one-line errors
    if isinstance(doc, dict) and "base" in doc:
        spec = load_spec(path)
        p = spec.base_parameters()
        if spec.sample is not None:
            rng = {k: np.linspace(lo, hi, 5) for k, (lo, hi) in spec.sample["bounds"].items()}
        else:
            rng = {k: np.asarray(v, dtype=float) for k, v in spec.axes.items()}
    else:
        p = SealParameters.from_file(preset_path(source))
        rng = {}
    sp = rng.get("shaft_speed")
    speeds = (
        np.linspace(float(sp.min()), float(sp.max()), 81)
        if sp is not None and sp.size > 1
        else np.linspace(0.25, 2.5, 81) * p.shaft_speed
    )
    runouts = rng.get("rotor_runout")
    if runouts is None or runouts.size < 2:
        runouts = np.array([0.5, 1.0, 2.0]) * p.rotor_runout
    return p, speeds, runouts


def _cmd_chart(args: argparse.Namespace) -> int:
    from .sweep_plots import plot_chart

    p, speeds, runouts = _chart_inputs(args.spec)
    out = Path(args.out)
    files, doc = plot_chart(p, speeds, runouts, out)
    th = doc["stability_thresholds_rad_s"]
    g = doc["growth_rate_per_s"]
    print(
        "linear stability threshold: "
        + (", ".join(f"{n:.1f} rad/s" for n in th) if th else "none in range")
        + f" (largest Re(eigenvalue) {min(g):.3g} to {max(g):.3g} 1/s over "
        f"{speeds[0]:g}-{speeds[-1]:g} rad/s)"
    )
    print("chart: " + "  ".join(str(f) for f in files))
    return 0


def _input_errors() -> tuple[type[Exception], ...]:
    """The errors that mean bad input: ParameterError, and BagError once bags are read.

    BagError can only be raised once the bag reader is loaded; ``simulate`` never loads it.
    """
    bags = sys.modules.get("seal_sim_pkg.interface.bags")
    return (ParameterError,) if bags is None else (ParameterError, bags.BagError)


def _add_simulate(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    sp = sub.add_parser("simulate", help="run one case offline and write summary, series and plots")
    sp.add_argument(
        "config", help="parameter file (ROS 2 params YAML) or preset name, e.g. set2_heavy_contact"
    )
    sp.add_argument(
        "--set", action="append", metavar="NAME=VALUE", help="override a parameter (repeatable)"
    )
    sp.add_argument("--tau-end", type=float, default=None, help="run length in tau = n t (rad)")
    sp.add_argument("--out", required=True, help="output folder")
    sp.add_argument(
        "--output-rate",
        type=float,
        default=None,
        metavar="HZ",
        help="write series.npz at this rate (every k-th sample; default: every sample). "
        "The summary and the plots use every sample",
    )
    sp.add_argument(
        "--series-precision",
        choices=SERIES_PRECISIONS,
        default="float64",
        help="dtype of the sampled channels in series.npz (default float64; t, tau and "
        "shaft_angle stay float64)",
    )
    sp.add_argument(
        "--no-plots", action="store_true", help="write summary.json and series.npz only"
    )
    sp.add_argument("--quiet", action="store_true", help="no progress display")
    sp.add_argument(
        "--check-convergence",
        action="store_true",
        help="rerun a window of the case at the next finer fidelity level and report the "
        "differences (h_min, contact force, orbit class), warning where not converged",
    )
    sp.add_argument(
        "--check-window",
        type=float,
        default=3000.0,
        metavar="TAU",
        help="run length of the check in tau = n t (rad, default 3000; statistics over its "
        "second half)",
    )
    sp.add_argument(
        "--check-realisations",
        type=int,
        choices=(1, 3),
        default=3,
        help="finer runs of the check: 3 (default; also with the run-out changed by +-0.1 %%) or 1",
    )
    sp.set_defaults(func=_cmd_simulate)


def _add_run(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    rp = sub.add_parser(
        "run",
        help="run the rig (simulator node and its consumers as processes) on a private ROS domain",
    )
    rp.add_argument("config", help="parameter file (ROS 2 params YAML) or preset name")
    rp.add_argument("--duration", type=float, default=20.0, help="rig time to run (s, default 20)")
    rp.add_argument(
        "--out", default=None, help="output folder (default runs/<config>-<timestamp>/)"
    )
    rp.add_argument(
        "--domain",
        type=int,
        default=None,
        help="ROS_DOMAIN_ID to run on (default: a free one, never your own ROS_DOMAIN_ID)",
    )
    rp.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override a node parameter (repeatable)",
    )
    rp.set_defaults(func=_cmd_run)


def _add_analyze(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    ap_ = sub.add_parser(
        "analyze", help="run the monitor core offline on a bag; write the report and alarm events"
    )
    ap_.add_argument("bag", help="rosbag2 bag folder (e.g. runs/<run>/bag)")
    ap_.add_argument(
        "--out", default=None, help="output folder (default: next to the bag, analysis/)"
    )
    ap_.add_argument(
        "--monitor-config", default=None, help="monitor params file (default config/monitor.yaml)"
    )
    ap_.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override a monitor setting, e.g. film_margin.alert=3.5",
    )
    ap_.add_argument("--quiet", action="store_true", help="no progress display")
    ap_.set_defaults(func=_cmd_analyze)


def _add_play(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    pp = sub.add_parser(
        "play", help=f"republish a recorded bag (with {TOPIC_CLOCK}) on the current ROS domain"
    )
    pp.add_argument("bag", help="rosbag2 bag folder")
    pp.add_argument(
        "--rate", type=float, default=1.0, help="playback speed factor (0 = as fast as possible)"
    )
    pp.add_argument(
        "--topics",
        default=None,
        help=f"comma-separated topics (default: all but the monitor outputs and {TOPIC_CLOCK})",
    )
    pp.add_argument(
        "--wait-for-subscribers",
        type=int,
        default=1,
        help="start once this many subscribers are on each block topic",
    )
    pp.set_defaults(func=_cmd_play)


def _add_scenario(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    scp = sub.add_parser(
        "scenario",
        help="alarm integration tests: play scenarios on the rig, score the monitor's alarms",
    )
    scp.add_argument(
        "action",
        choices=("list", "check", "run"),
        help="list the catalogue, check scenario files, or run scenarios",
    )
    scp.add_argument("scenarios", nargs="*", help="scenario names (catalogue) or files")
    scp.add_argument("--all", action="store_true", help="the whole catalogue")
    scp.add_argument("--out", default=None, help="results folder (DIR/NAME/ per scenario)")
    scp.add_argument("--junit", default=None, help="write JUnit XML here (one testcase each)")
    scp.add_argument(
        "--pace",
        type=float,
        default=None,
        help="real-time factor for every scenario (default: each scenario's own; 0 = fastest)",
    )
    scp.add_argument("--no-report", action="store_true", help="skip the reports (faster)")
    scp.add_argument(
        "--domain", type=int, default=None, help="ROS_DOMAIN_ID to run on (default: a free one)"
    )
    scp.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="scenarios played side by side, each on its own ROS domain "
        "(default: the number of cores; 1 with --domain)",
    )
    scp.set_defaults(func=_cmd_scenario)


def _add_sweep(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    swp = sub.add_parser(
        "sweep",
        help="run a design sweep on Dask (local cluster or scheduler); "
        "'seal-rig sweep plot DIR' draws its maps",
    )
    swp.add_argument("spec", help="sweep spec (YAML, docs/sweeps.md)")
    swp.add_argument("--out", required=True, help="output folder (records, re-run to resume)")
    swp.add_argument(
        "--workers", type=int, default=None, help="local cluster size (default: the cores)"
    )
    swp.add_argument(
        "--scheduler", default=None, help="address of a running Dask scheduler, tcp://HOST:PORT"
    )
    swp.add_argument(
        "--max-cases",
        type=int,
        default=100_000,
        metavar="N",
        help="refuse a spec of more cases than this (default 100,000), before anything runs",
    )
    swp.add_argument(
        "--check-convergence",
        action="store_true",
        help="also run every case at the next finer fidelity level (convergence_check.* "
        "columns: differences, orbit classes, converged)",
    )
    swp.set_defaults(func=_cmd_sweep)


def _add_sweep_plot(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    spl = sub.add_parser("sweep-plot", help="maps of a sweep (also: seal-rig sweep plot DIR)")
    spl.add_argument("dir", help="the sweep's output folder")
    spl.add_argument("--x", required=True, help="parameter on the x axis, e.g. shaft_speed")
    spl.add_argument("--y", required=True, help="parameter on the y axis, e.g. rotor_runout")
    spl.add_argument(
        "--z",
        action="append",
        default=None,
        help="record figure to map, e.g. h_min_over_sigma_min (repeatable; default: a set)",
    )
    spl.add_argument(
        "--where",
        action="append",
        metavar="NAME=VALUE",
        help="slice of a sweep that varies more parameters (repeatable)",
    )
    spl.add_argument("--no-linear", action="store_true", help="leave the linear theory out")
    spl.set_defaults(func=_cmd_sweep_plot)


def _add_chart(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    chp = sub.add_parser(
        "chart", help="linear theory: forced relative tilt and stability threshold (Fig. 4)"
    )
    chp.add_argument("spec", help="sweep spec, parameter file or preset name")
    chp.add_argument("--out", default="runs/chart", help="output folder (default runs/chart)")
    chp.set_defaults(func=_cmd_chart)


def main(argv: list[str] | None = None) -> int:
    """Parse the ``seal-rig`` command line and run the chosen subcommand; returns its exit code."""
    parser = argparse.ArgumentParser(
        prog="seal-rig",
        description="seal_rig: offline simulation (no ROS needed) and the rig on ROS 2",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (
        _add_simulate,
        _add_run,
        _add_analyze,
        _add_play,
        _add_scenario,
        _add_sweep,
        _add_sweep_plot,
        _add_chart,
    ):
        add(sub)
    from .view import add_view_command  # seal-rig view: the live view (rerun-sdk, optional)

    add_view_command(sub)
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) >= 2 and argv[0] == "sweep" and argv[1] == "plot":
        argv = ["sweep-plot", *argv[2:]]
    args = parser.parse_args(argv)

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, terminated)
        sys.unraisablehook = _unraisable
    try:
        return int(args.func(args))
    except _input_errors() as exc:  # bad input, named: before anything runs
        print(f"seal-rig {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the outputs cannot be written (disk full, folder gone, ...)
        print(f"seal-rig {args.command}: error: {exc}", file=sys.stderr)
        return 2


class Terminated(SystemExit):
    """The SystemExit of a stop signal: code ``128 + signum``."""

    def __init__(self, signum: int) -> None:
        super().__init__(128 + signum)
        self.signum = signum


def terminated(signum: int, frame: Any) -> None:
    """The command line's SIGTERM handler: the command ends with ``128 + signum``.

    The SystemExit unwinds the command, its ``finally`` blocks stop the nodes in order. A Ctrl-C
    or a SIGTERM from then on is the same request: ignored, so that it neither interrupts those
    blocks nor changes the exit code.
    """
    for stop in (signal.SIGINT, signal.SIGTERM):
        signal.signal(stop, signal.SIG_IGN)
    raise Terminated(signum)


def _unraisable(hook: Any) -> None:
    """``sys.unraisablehook``: a stop signal's SystemExit that C code swallowed comes again.

    Python runs a signal handler at the next bytecode, which may be in a callback from C: numba's
    compiler calls llvmlite's object-cache callback through ctypes, and an exception raised there
    is "ignored". The SIGTERM would be lost (and set aside by then) and the command run on; it is
    sent again a moment later, once the C code has returned (from a thread: delivered at once,
    it could be handled in this hook, which swallows too).
    """
    if isinstance(hook.exc_value, Terminated):
        signal.signal(hook.exc_value.signum, terminated)
        again = threading.Timer(0.01, os.kill, (os.getpid(), hook.exc_value.signum))
        again.daemon = True
        again.start()
        return
    sys.__unraisablehook__(hook)


#: commands whose process ends without the interpreter's teardown (``os._exit`` once every output
#: is written, the exit functions have run and the streams are flushed): clearing the modules and
#: objects of numba, matplotlib, rclpy and the run took 0.2-0.35 s here (a fifth of a short
#: ``seal-rig simulate``; 0.3-0.4 s after the report of ``analyze`` and ``run``), and nothing of
#: theirs needs it: the figure workers, reader and recording processes are joined, the nodes
#: stopped, the files closed by then
FAST_EXIT_COMMANDS = ("simulate", "analyze", "run")


def _exit_without_teardown(code: int) -> None:
    """End the process with ``code``: the exit functions, the streams flushed, no teardown.

    Falls back to the interpreter's own exit while a thread that is not a daemon still runs
    (the interpreter would wait for it).
    """
    main = threading.main_thread()
    if any(t is not main and not t.daemon and t.is_alive() for t in threading.enumerate()):
        sys.exit(code)
    # the command is done: a late stop signal must not end it on the way out with another code
    # (at its own exit Python gives the signals back their default action, which is to die)
    for stop in (signal.SIGINT, signal.SIGTERM):
        signal.signal(stop, signal.SIG_IGN)
    # what was registered to run at exit (logging's flush, multiprocessing's joins, weakref
    # finalizers such as temporary folders' removal) runs as at a normal exit; CPython has no
    # public call for it
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        # a closed pipe (`| head`) or stream: nothing reaches it
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    os._exit(code)


def console_main() -> None:
    """The ``seal-rig`` executable: :func:`main` on ``sys.argv``, then exit with its code."""
    fast = bool(sys.argv[1:2]) and sys.argv[1] in FAST_EXIT_COMMANDS
    try:
        code = main()
    except SystemExit as exc:  # a SIGTERM's 128 + 15, once the nodes have stopped
        if not (fast and isinstance(exc.code, int)):
            raise
        code = exc.code
    if fast:
        _exit_without_teardown(code)
    sys.exit(code)


if __name__ == "__main__":
    console_main()
