"""Run report: PNGs and an HTML index (matplotlib's object API: no pyplot state, no backend).

Figures: minimum film thickness with the 3 sigma / 4 sigma lines, order spectrum (one-sided and
full / whirl), waterfall of order spectra against time, tilt orbit with the once-per-revolution
(Poincare) points, axial contact force, the meters (friction torque and power, leakage, face
temperature and coning; when the bag has the meter stream), and the alarm timeline. Drawn
from the bounded digest of the run (:class:`~seal_monitor_pkg.core.bag.RunDigest`: envelopes in
bins of whole revolutions, the last seconds of each stream, the meters decimated), so a long
recording costs what a short one does.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
import signal
from collections.abc import Callable
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import LogFormatter

from seal_sim_pkg.interface.contract import METER_CHANNELS
from seal_sim_pkg.interface.lifetime import die_with_parent

from . import pages
from .bag import BagRun, Envelope, RunDigest
from .reader import fork_is_safe
from .settings import INDICATORS, MonitorSettings

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

__all__ = ["write_report"]

#: labels in plain Unicode text, never mathtext (as ``seal-rig simulate``'s figures): building
#: matplotlib's mathtext parser cost 0.15-0.2 s of the 0.9 s the report's figures took; titles at
#: a fixed height (no search for overlapping tick labels)
STYLE: dict[RcKeyType, Any] = {
    "text.parse_math": False,
    "axes.titley": 1.0,
    "axes.formatter.use_mathtext": False,
}

_LEVEL_COLOUR = {"OK": "tab:green", "WARN": "tab:orange", "ERROR": "tab:red", "STALE": "0.6"}


def _shade_alarms(ax: Axes, events: list[dict[str, Any]], t_end: float) -> None:
    for i, ev in enumerate(events):
        if ev["level"] in ("WARN", "ERROR"):
            t1 = events[i + 1]["data_time_s"] if i + 1 < len(events) else t_end
            ax.axvspan(ev["data_time_s"], t1, color=_LEVEL_COLOUR[ev["level"]], alpha=0.12, lw=0)


def _truth_spans(truth: list[dict[str, str]], key: str) -> list[tuple[float, float]]:
    """Spans of consecutive truth blocks in which ``key`` is set (contact, or any fault)."""
    spans: list[tuple[float, float]] = []
    start: float | None = None
    end = 0.0
    for rec in truth:
        on = rec.get(key, "") not in ("", "false")
        t_a, t_b = float(rec["t_start_s"]), float(rec["t_end_s"])
        if on and start is None:
            start = t_a
        elif not on and start is not None:
            spans.append((start, end))
            start = None
        end = t_b
    if start is not None:
        spans.append((start, end))
    return spans


def _plot_meters(
    fig: Figure,
    rows: np.ndarray,
    channels: tuple[str, ...],
    events: list[dict[str, Any]] | None = None,
    t_end: float | None = None,
) -> None:
    """Three panels of the meter channels against time: torque (and power), leakage, temperature.

    ``rows``: N x C in ``channels`` (``t``, ``friction_torque``, ``friction_power``,
    ``leakage``, ``face_temperature``, ``coning``; a missing one is left out).
    """
    col = {c: rows[:, i] for i, c in enumerate(channels)}
    t = col["t"]
    a1, a2, a3 = fig.subplots(3, 1, sharex=True)
    if "friction_torque" in col:
        a1.plot(t, col["friction_torque"], color="C0", lw=0.8, label="friction torque")
        a1.set_ylabel("torque (N m)")
    if "friction_power" in col:
        p = a1.twinx()
        p.plot(t, col["friction_power"], color="C1", lw=0.6, alpha=0.7)
        p.set_ylabel("power (W)", color="C1")
    if "leakage" in col:
        a2.plot(t, col["leakage"] * 6.0e7, color="C2", lw=0.8)  # m^3/s -> ml/min
        a2.set_ylabel("leakage (ml/min)")
    if "face_temperature" in col:
        a3.plot(t, col["face_temperature"], color="C3", lw=1.0)
        a3.set_ylabel("face temperature (K)")
    if "coning" in col:
        c = a3.twinx()
        c.plot(t, col["coning"] * 1e3, color="0.3", lw=0.8, ls="--")
        c.set_ylabel("coning (mrad, dashed)")
    a3.set_xlabel("rig time t (s)")
    for a in (a1, a2, a3):
        a.grid(alpha=0.3)
        if events:
            _shade_alarms(a, events, float(t[-1]) if t_end is None else t_end)


def _write_page(
    path: Path,
    summary: dict[str, Any],
    figures: list[Path],
    title: str,
    events: list[dict[str, Any]],
    settings: MonitorSettings,
    truth: list[dict[str, str]],
) -> Path:
    """``path`` (report.html): headline figures, alarm events, figures (:func:`pages.run_report`).

    Its Files list links the run's files in its folder.
    """
    setpoints = {
        ind: (
            float(settings.indicator_value(ind, "alert")),
            float(settings.indicator_value(ind, "danger")),
        )
        for ind in INDICATORS
        if settings.enabled(ind)
    }
    change = _operating_change(truth)
    doc = pages.run_report(summary, figures, title, events, setpoints, change, path.parent)
    return pages.write_page(path, doc)


def _operating_change(truth: list[dict[str, str]]) -> str:
    """How the truth's operating point changed over the run ("" if it held), for the page."""
    speeds = [float(r.get("shaft_speed_rad_s", "nan")) for r in truth]
    speeds = [n for n in speeds if math.isfinite(n)]
    steps = {r.get("scenario_step", "") for r in truth} - {""}
    said = []
    if speeds and max(speeds) - min(speeds) > 0.01 * max(abs(max(speeds)), 1.0):
        said.append(f"shaft speed {pages.number(min(speeds))} to {pages.number(max(speeds))} rad/s")
    if len(steps) > 1:
        said.append(f"{len(steps)} operating steps")
    return ", ".join(said)


def write_report(
    run: BagRun,
    settings: MonitorSettings,
    result: dict[str, Any],
    summary: dict[str, Any],
    out_dir: Path,
    title: str = "",
    before_drawing: Callable[[], None] | None = None,
    before_page: Callable[[list[Path]], None] | None = None,
) -> list[Path]:
    """Write the PNGs and report.html into ``out_dir``; returns the files.

    The figures are drawn in two processes where a fork is safe (this process has no other
    thread and no ROS in it): a forked child draws :data:`CHILD_FIGURES`; the files are the same.
    ``before_drawing`` is called once the child is started (what starts a thread, after it).
    ``before_page`` is called with the report's files (the figures, then report.html) once the
    figures are drawn, before report.html is written: the page links the run's files that are in
    ``out_dir`` then (:data:`.pages.RUN_FILES`), so what it should link must be written by then.
    """
    with matplotlib.rc_context(STYLE):
        return _write_report(
            run, settings, result, summary, Path(out_dir), title, before_drawing, before_page
        )


#: the figures a forked child draws (:func:`write_report`): about half of the figures' CPU
#: (h_min 0.13, waterfall 0.16, meters 0.19 s of the 0.9 s of a report's seven figures)
CHILD_FIGURES = frozenset({"h_min.png", "waterfall.png", "meters.png"})

_Jobs = list[tuple[str, Callable[[], None]]]


def _write_report(
    run: BagRun,
    settings: MonitorSettings,
    result: dict[str, Any],
    summary: dict[str, Any],
    out_dir: Path,
    title: str,
    before_drawing: Callable[[], None] | None,
    before_page: Callable[[list[Path]], None] | None,
) -> list[Path]:
    dg: RunDigest = result["digest"]
    figures = _Figures(run, settings, result, summary, out_dir, title)
    if dg.samples["tilt"] == 0:  # no figures; the page says so
        if before_drawing is not None:
            before_drawing()
        figures.index(before_page)
        return figures.files
    sig, c0 = settings.surface_sigma, settings.clearance
    jobs: _Jobs = [
        (
            "h_min.png",
            lambda: figures.envelope_and_zoom(
                dg.h_envelope,
                dg.film_tail.rows(),
                1.0 / c0,
                "h_min / C₀",
                "h_min.png",
                "Minimum film thickness",
                ((3 * sig / c0, "--", "3σ"), (4 * sig / c0, ":", "4σ")),
            ),
        ),
        ("spectrum.png", figures.spectrum),
        ("waterfall.png", figures.waterfall),
        ("orbit.png", figures.orbit),
    ]
    if dg.samples["contact"]:
        jobs.append(
            (
                "contact_force.png",
                lambda: figures.envelope_and_zoom(
                    dg.f_envelope,
                    dg.contact_tail.rows(),
                    1.0,
                    "axial contact force (N)",
                    "contact_force.png",
                    "Asperity contact force",
                    worst="max",
                ),
            )
        )
    jobs += [("meters.png", figures.meters), ("alarms.png", figures.alarms)]
    drawn = _draw_split(figures, jobs, before_drawing)
    figures.files = [p for name, _ in jobs for p in drawn.get(name, [])]
    figures.index(before_page)
    return figures.files


def _draw(figures: _Figures, jobs: _Jobs) -> dict[str, list[Path]]:
    """Run ``jobs``; the files each one wrote (none where it had nothing to draw)."""
    out: dict[str, list[Path]] = {}
    for name, job in jobs:
        n = len(figures.files)
        job()
        out[name] = figures.files[n:]
    return out


def _draw_split(
    figures: _Figures, jobs: _Jobs, before_drawing: Callable[[], None] | None
) -> dict[str, list[Path]]:
    """:func:`_draw` of ``jobs``, the :data:`CHILD_FIGURES` in a forked child where that is safe.

    A child that fails (or cannot be started) leaves its figures to this process, which then
    raises what drawing them raises.
    """
    theirs = [j for j in jobs if j[0] in CHILD_FIGURES]
    child = None
    if fork_is_safe():
        with contextlib.suppress(OSError):  # no process to be had: all drawn here
            child = _FigureChild(figures, theirs)
    try:
        if before_drawing is not None:
            before_drawing()
        drawn = _draw(figures, [j for j in jobs if child is None or j[0] not in CHILD_FIGURES])
    except BaseException:  # a Ctrl-C, a figure that failed: the child goes with it
        if child is not None:
            child.kill()
        raise
    if child is not None:
        got = child.result()
        drawn.update(got if got is not None else _draw(figures, theirs))
    return drawn


class _FigureChild:
    """A forked child that draws ``jobs`` (:func:`_draw`) and hands over the files' names.

    It holds what the parent had open at the fork, such as the recording process's stdin: that
    process sees the end of its levels once this child has ended too (after its figures).
    """

    def __init__(self, figures: _Figures, jobs: _Jobs) -> None:
        ctx = multiprocessing.get_context("fork")
        self._conn, child_end = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(
            target=_child_draws, args=(figures, jobs, child_end, os.getpid()), daemon=True
        )
        self._proc.start()
        child_end.close()

    def kill(self) -> None:
        """End the child at once (what it has not drawn is not drawn)."""
        self._conn.close()
        self._proc.kill()
        self._proc.join()

    def result(self, timeout_s: float = 600.0) -> dict[str, list[Path]] | None:
        """The files of each job, or None when the child failed (or took ``timeout_s``)."""
        msg: Any = None
        try:
            if self._conn.poll(timeout_s):
                msg = self._conn.recv()
        except (EOFError, OSError):  # the child is gone
            msg = None
        finally:
            self._conn.close()
            self._proc.join(5.0)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join()
        return msg if isinstance(msg, dict) else None


def _child_draws(figures: _Figures, jobs: _Jobs, conn: Connection, parent_pid: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to take
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the command line's handler
    die_with_parent(parent_pid)
    try:
        drawn: dict[str, list[Path]] | str = _draw(figures, jobs)
    except Exception as exc:  # the parent draws them and raises it
        drawn = f"{type(exc).__name__}: {exc}"
    conn.send(drawn)
    conn.close()


class _Figures:
    """The report's figures of one run, drawn one by one into ``out``; ``files`` as written."""

    def __init__(
        self,
        run: BagRun,
        settings: MonitorSettings,
        result: dict[str, Any],
        summary: dict[str, Any],
        out: Path,
        title: str,
    ) -> None:
        out.mkdir(parents=True, exist_ok=True)
        self.run, self.settings, self.result, self.summary = run, settings, result, summary
        self.out, self.title = out, title
        self.an = result["analyser"]
        self.dg: RunDigest = result["digest"]
        events = summary.get("alarm_events", [])
        if summary.get("timeline") == "live":
            events = summary.get("live_alarm_events_with_stalls", events)
        self.events = events
        self.suffix = f" - {title}" if title else ""
        self.files: list[Path] = []
        self.t_end = self.dg.t_last.get("tilt", math.nan)  # none: a bag without tilt blocks
        an = self.an
        self.speed = (
            abs(an.shaft_speed) if math.isfinite(an.shaft_speed) and an.shaft_speed > 0 else 1000.0
        )
        self.rev_s = 2.0 * math.pi / self.speed

    def save(self, fig: Figure, name: str, **margins: float) -> None:
        p = self.out / name
        # fixed margins, no layout pass (it draws the figure once more); zlib level 1
        fig.subplots_adjust(**margins)
        fig.savefig(p, dpi=110, pil_kwargs={"compress_level": 1})
        self.files.append(p)

    def envelope_and_zoom(
        self,
        envelope: Envelope,
        tail: np.ndarray,
        scale: float,
        ylabel: str,
        name: str,
        title_text: str,
        lines: tuple[tuple[float, str, str], ...] = (),
        worst: str = "min",
    ) -> None:
        """Top: min/max envelope per revolution over the run; bottom: the last 10 revolutions."""
        fig = Figure(figsize=(10, 6.2))
        top, bot = fig.subplots(2, 1, gridspec_kw={"height_ratios": [1.3, 1]})
        t, y = tail[:, 0], tail[:, 1] * scale
        tw, lo, hi = envelope.bins()
        if tw.size >= 2:
            dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
            revs = max(1, round(envelope.bin_samples * dt / self.rev_s))
            per = "revolution" if revs == 1 else f"{revs} revolutions"
            top.fill_between(
                tw, lo * scale, hi * scale, color="C0", alpha=0.35, lw=0, label=f"range per {per}"
            )
            ext = lo if worst == "min" else hi
            top.plot(
                tw,
                ext * scale,
                color="C0",
                lw=0.7,
                label=f"{'minimum' if worst == 'min' else 'maximum'} per {per}",
            )
        else:
            top.plot(t, y, lw=0.6, color="C0")
        zoom = t >= t[-1] - 10 * self.rev_s
        bot.plot(t[zoom], y[zoom], lw=0.8, color="C0")
        for value, ls, label in lines:
            for a in (top, bot):
                a.axhline(value, color="C3", ls=ls, lw=1.0, label=label if a is top else None)
        _shade_alarms(top, self.events, self.t_end)
        top.set_ylabel(ylabel)
        top.set_title(title_text + " (shaded: alarm WARN / ERROR)" + self.suffix)
        top.legend(loc="upper right", fontsize=8)
        bot.set_xlabel("rig time t (s)")
        bot.set_ylabel(ylabel)
        bot.set_title("last 10 revolutions", fontsize=9)
        self.save(fig, name, left=0.08, right=0.98, bottom=0.08, top=0.94, hspace=0.3)

    def spectrum(self) -> None:
        """The order spectrum (the analyser's last)."""
        sp, settings = self.an.spectrum, self.settings
        if sp is None:
            return
        fig = Figure(figsize=(11, 4))
        a1, a2 = fig.subplots(1, 2)
        sel = sp.orders <= settings.max_order
        a1.semilogy(sp.orders[sel], np.maximum(sp.gamma_xi[sel], 1e-12), label="γξ")
        a1.semilogy(sp.orders[sel], np.maximum(sp.gamma_eta[sel], 1e-12), label="γη", alpha=0.8)
        a1.set_xlabel("shaft order")
        a1.set_ylabel("amplitude (rad)")
        a1.set_title(f"Order spectrum at t = {sp.t:.2f} s" + self.suffix)
        a1.legend(fontsize=8)
        fsel = np.abs(sp.full_orders) <= settings.max_order
        a2.semilogy(sp.full_orders[fsel], np.maximum(sp.full[fsel], 1e-12), color="C2")
        a2.set_xlabel("shaft order (> 0 forward, < 0 reverse whirl)")
        a2.set_ylabel("amplitude (rad)")
        a2.set_title("Full spectrum of γξ + i γη")
        for a in (a1, a2):
            a.yaxis.set_major_formatter(LogFormatter())  # "1e-05", not mathtext
        self.save(fig, "spectrum.png", left=0.07, right=0.98, bottom=0.13, top=0.9, wspace=0.25)

    def waterfall(self) -> None:
        """The spectra over time."""
        result = self.result
        wf = result["waterfall"]
        if not wf.size:
            return
        fig = Figure(figsize=(10, 4.5))
        ax = fig.subplots()
        mesh = ax.pcolormesh(
            result["waterfall_orders"],
            result["waterfall_t"],
            np.log10(np.maximum(wf, 1e-12)),
            shading="nearest",
            cmap="viridis",
        )
        fig.colorbar(mesh, ax=ax, label="log₁₀ amplitude (rad)")
        ax.set_xlabel("shaft order")
        ax.set_ylabel("rig time t (s)")
        ax.set_title("Waterfall of tilt order spectra" + self.suffix)
        self.save(fig, "waterfall.png", left=0.08, right=1.0, bottom=0.12, top=0.92)

    def orbit(self) -> None:
        """The orbit with the Poincare points (last ~50 revolutions of the orbit)."""
        fig = Figure(figsize=(5.5, 5.5))
        ax = fig.subplots()
        tilt = self.dg.tilt_tail.rows()
        gx, ge = tilt[:, 1], tilt[:, 2]
        dt = float(np.median(np.diff(tilt[:, 0]))) if tilt.shape[0] > 1 else 1.0
        keep = int(min(tilt.shape[0], 50 * 2 * math.pi / self.speed / dt))
        ax.plot(
            gx[-keep:] * 1e3, ge[-keep:] * 1e3, lw=0.4, color="0.5", label="orbit (last 50 rev)"
        )
        pts = self.an.poincare_points()
        if len(pts):
            ax.plot(
                pts[:, 0] * 1e3, pts[:, 1] * 1e3, "o", ms=4, color="C3", label="once per revolution"
            )
        ax.set_xlabel("γξ (mrad)")
        ax.set_ylabel("γη (mrad)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("Tilt orbit and Poincare points" + self.suffix, fontsize=10)
        ax.legend(fontsize=8)
        self.save(fig, "orbit.png", left=0.15, right=0.97, bottom=0.1, top=0.93)

    def meters(self) -> None:
        """The meters (a bag recorded before the meter stream has none: no figure)."""
        meters = self.dg.meters.rows()
        if meters.shape[0] < 2:
            return
        fig = Figure(figsize=(10, 7.2))
        _plot_meters(fig, meters, METER_CHANNELS, self.events, self.t_end)
        fig.axes[0].set_title(
            "Meters: friction, leakage, face temperature" + self.suffix, loc="left"
        )
        self.save(fig, "meters.png", left=0.09, right=0.9, bottom=0.07, top=0.95, hspace=0.12)

    def alarms(self) -> None:
        """The alarm timeline (with the ground truth beside it when the bag holds it)."""
        run, dg, t_end = self.run, self.dg, self.t_end
        if run.truth:  # the operating point above the timeline: the truth's shaft speed
            fig = Figure(figsize=(10, 5.2))
            ax_n, ax = fig.subplots(2, 1, sharex=True, height_ratios=(1.0, 3.2))
            # each truth span (blocks in one state: bag._add_truth) from its start to its end
            t_truth = [float(r[k]) for r in run.truth for k in ("t_start_s", "t_end_s")]
            speed = [float(r.get("shaft_speed_rad_s", "nan")) for r in run.truth for _ in "se"]
            ax_n.plot(t_truth, speed, color="0.2", lw=1.0)
            ax_n.set_ylabel("n (rad/s)")
            ax_n.grid(alpha=0.3)
        else:
            fig = Figure(figsize=(10, 3.2))
            ax = fig.subplots()
            ax_n = ax
        names = ["overall", *INDICATORS]
        per: dict[str, list[tuple[float, str]]] = {n: [] for n in names}
        for ev in self.events:
            per["overall"].append((ev["data_time_s"], ev["level"]))
        for ev in self.summary.get("indicator_events", []):
            per[ev["indicator"]].append((ev["data_time_s"], ev["level"]))
        t0 = dg.t_first["tilt"]
        for row, n in enumerate(names):
            seq = per[n] or [(t0, "OK")]
            if seq[0][0] > t0:
                seq = [(t0, "OK" if n != "overall" else "STALE"), *seq]
            for i, (ts, lvl) in enumerate(seq):
                te = seq[i + 1][0] if i + 1 < len(seq) else t_end
                ax.barh(
                    row,
                    max(te - ts, 1e-9),
                    left=ts,
                    color=_LEVEL_COLOUR.get(lvl, "0.6"),
                    height=0.7,
                )
        labels = list(names)
        if run.truth:
            truth_rows = {"truth: contact": "tab:purple", "truth: fault": "tab:brown"}
            for row, (label, colour) in enumerate(truth_rows.items(), start=len(names)):
                key = "contact" if label.endswith("contact") else "faults"
                for t_a, t_b in _truth_spans(run.truth, key):
                    ax.barh(row, max(t_b - t_a, 1e-9), left=t_a, color=colour, height=0.7)
                labels.append(label)
        ax.set_yticks(range(len(labels)), labels)
        ax.invert_yaxis()
        ax.set_xlabel("rig time t (s)")
        handles = [Rectangle((0, 0), 1, 1, color=c) for c in _LEVEL_COLOUR.values()]
        ax_n.legend(
            handles,
            list(_LEVEL_COLOUR),
            ncol=4,
            fontsize=8,
            loc="upper right",
            bbox_to_anchor=(1.0, 1.25 if ax_n is ax else 1.45),
        )
        ax_n.set_title("Alarm timeline" + self.suffix, loc="left")
        # room on the left for the indicator names, above for the legend
        self.save(
            fig,
            "alarms.png",
            left=0.16,
            right=0.98,
            bottom=0.16 if ax_n is ax else 0.1,
            top=0.8 if ax_n is ax else 0.86,
        )

    def index(self, before_page: Callable[[list[Path]], None] | None = None) -> None:
        """report.html: headline figures, alarm events, figures (:func:`pages.run_report`).

        ``before_page``: as :func:`write_report`'s.
        """
        path = self.out / "report.html"
        if before_page is not None:
            before_page([*self.files, path])
        self.files.append(
            _write_page(
                path,
                self.summary,
                self.files,
                self.title,
                self.events,
                self.settings,
                self.run.truth,
            )
        )
