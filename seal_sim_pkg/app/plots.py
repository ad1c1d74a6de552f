"""Plots of a run (matplotlib's object API, Agg canvas): the figures of the paper, for any run.

Long runs are drawn from per-bin extremes: a trace of N samples becomes, for each of 2000 bins
along the time axis (twice the pixel columns of the figure), the band between its minimum and
its maximum, which draws the picture a line through every sample draws (it covers exactly the
range of values of each pixel column) at a cost that does not grow with the run; the spectrum
the same way (:func:`envelope_trace`), the orbit over the last 100 revolutions. Figures have
fixed margins (no layout pass, which draws the figure a second time).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import LogFormatter, NullFormatter

from ..core.analysis import order_spectrum, poincare_points
from ..core.model import ModelSetup, pressures
from ..core.params import SealParameters
from ..core.simulation import Series
from .figures import RUN_FIGURES, figure_columns

__all__ = [
    "draw_figure",
    "envelope_trace",
    "plot_meters",
    "plot_pressure_maps",
    "plot_run",
    "warm_up",
]

#: bins of :func:`envelope_trace` (the 9-inch figures are 990 px wide at 110 dpi)
TRACE_BINS = 2000
#: the orbit is drawn over the last this many revolutions of the steady window
ORBIT_REVS = 100
DPI = 110
#: labels in plain Unicode text, never mathtext: building matplotlib's mathtext parser costs
#: about 0.15 s per process, a third of drawing the five figures of a short run; titles at a
#: fixed height (no search for overlapping tick labels: 0.02-0.04 s per figure, 10-30 %)
STYLE = {"text.parse_math": False, "axes.titley": 1.0, "axes.formatter.use_mathtext": False}


def envelope_trace(t: np.ndarray, y: np.ndarray, bins: int = TRACE_BINS) -> tuple[Any, Any]:
    """(t, y) reduced to the minimum and maximum of each of ``bins`` equal bins, in time order.

    Returns the input when it has at most 2 x ``bins`` samples. Each bin contributes its two
    extremes at their own sample times, so the drawn line spans what the full trace spans.
    """
    n = t.size
    if n <= 2 * bins:
        return t, y
    k = n // bins
    m = k * bins
    yy = y[:m].reshape(bins, k)
    lo = np.argmin(yy, axis=1)
    hi = np.argmax(yy, axis=1)
    first = np.minimum(lo, hi)
    second = np.maximum(lo, hi)
    base = np.arange(bins) * k
    idx = np.empty(2 * bins, dtype=np.intp)
    idx[0::2] = base + first
    idx[1::2] = base + second
    if m < n:  # the samples after the last whole bin: their extremes, in time order
        tail = y[m:]
        ends = sorted({m + int(np.argmin(tail)), m + int(np.argmax(tail))})
        idx = np.concatenate([idx, np.array(ends, dtype=np.intp)])
    return t[idx], y[idx]


def _trace(ax: Any, t: np.ndarray, y: np.ndarray, **style: Any) -> None:
    """A long trace as the band between its per-bin extremes, a short one as a line.

    The band covers what a line through every sample covers, rasterised at a cost that does not
    grow with the run.
    """
    if t.size <= 2 * TRACE_BINS:
        ax.plot(t, y, **style)
        return
    k = t.size // TRACE_BINS
    m = k * TRACE_BINS
    tt, yy = t[:m].reshape(TRACE_BINS, k), y[:m].reshape(TRACE_BINS, k)
    label = style.pop("label", None)
    band = ax.fill_between(
        tt[:, 0], yy.min(axis=1), yy.max(axis=1), lw=style.get("lw", 0.7), label=label
    )
    band.set_color(style.get("color", "C0"))
    if m < t.size:
        ax.plot(t[m - 1 :], y[m - 1 :], **style)


def warm_up() -> None:
    """Draw a small figure to memory, as a process's first figure: it loads the fonts.

    What it costs (about 0.1 s) the first real figure of the process would pay.
    """
    with matplotlib.rc_context(STYLE):
        fig = _figure(2, 2)
        ax = fig.subplots()
        ax.plot([0.0, 1.0], [0.0, 1.0])
        ax.set_title("τ σ C₀ γξ")
        fig.canvas.draw()


def _figure(width: float, height: float, **margins: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(**margins)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    # zlib level 1: the PNGs are 10-30 % larger and encode 3-5x faster than at the default 6
    fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": 1})
    return path


def plot_run(
    series: Series,
    params: SealParameters,
    summary: dict[str, Any],
    out_dir: str | Path,
    title: str = "",
) -> list[Path]:
    """Write h_min.png, spectrum.png, orbit.png, contact_force.png, meters.png into ``out_dir``."""
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    return [
        draw_figure(name, figure_columns(series, name), params, summary, out_dir, title)
        for name in RUN_FIGURES
    ]


def plot_meters(series: Series, params: SealParameters, out_dir: Path, title: str = "") -> Path:
    """Write meters.png: friction torque and power, leakage, face temperature and coning.

    Against tau, from the meters' columns of the series (docs/model.md).
    """
    return draw_figure("meters", figure_columns(series, "meters"), params, {}, out_dir, title)


def draw_figure(
    figure: str,
    columns: dict[str, np.ndarray],
    params: SealParameters,
    summary: dict[str, Any],
    out_dir: str | Path,
    title: str = "",
) -> Path:
    """Draw figure ``figure`` of :data:`RUN_FIGURES` from its ``columns``; returns its file.

    The columns are those of :func:`figure_columns`, so the figure can be drawn in another
    process from them alone (``seal-rig simulate`` draws its figures in worker processes).
    """
    with matplotlib.rc_context(STYLE):
        return _DRAW[figure](columns, params, summary, Path(out_dir), title)


def _window(cols: dict[str, np.ndarray], params: SealParameters, summary: dict[str, Any]) -> Any:
    tau = cols["t"] * params.shaft_speed
    lo, hi = summary.get("steady_window_tau", (tau[0], tau[-1]))
    return tau, lo, hi, (tau >= lo) & (tau <= hi)


def _suffix(title: str) -> str:
    return f" - {title}" if title else ""


#: margins of the 9 x 4 inch traces against tau
_TRACE = {"left": 0.08, "right": 0.98, "bottom": 0.13, "top": 0.91}


def _draw_h_min(
    cols: dict[str, np.ndarray],
    params: SealParameters,
    summary: dict[str, Any],
    out: Path,
    title: str,
) -> Path:
    tau, lo, hi, _ = _window(cols, params, summary)
    c0, sig = params.clearance, params.surface_sigma
    fig = _figure(9, 4, **_TRACE)
    ax = fig.subplots()
    _trace(ax, tau, cols["h_min"] / c0, lw=0.7, color="C0", label="min h / C₀")
    for k, ls in ((3, "--"), (4, ":")):
        ax.axhline(k * sig / c0, color="C3", ls=ls, lw=1.0, label=f"{k}σ")
    ax.axvspan(lo, hi, color="0.9", zorder=-1, label="steady window")
    ax.set_xlabel("τ = n t (rad)")
    ax.set_ylabel("h_min / C₀")
    ax.set_title("Minimum film thickness" + _suffix(title))
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, out / "h_min.png")


def _draw_spectrum(
    cols: dict[str, np.ndarray],
    params: SealParameters,
    summary: dict[str, Any],
    out: Path,
    title: str,
) -> Path:
    _, _, _, sel = _window(cols, params, summary)
    fig = _figure(9, 4, left=0.09, right=0.98, bottom=0.13, top=0.91)
    ax = fig.subplots()
    if sel.sum() > 8:
        orders, amp = order_spectrum(cols["gamma_xi"][sel], params.sample_rate, params.shaft_speed)
        keep = orders <= 6.0
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(LogFormatter())  # "1e-05", not mathtext
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.plot(*envelope_trace(orders[keep], np.maximum(amp[keep], 1e-12)), lw=0.8)
        for pk in summary.get("spectrum_peaks", [])[:8]:
            if pk["order"] <= 6.0:
                ax.annotate(
                    f"{pk['order']:.2f}",
                    (pk["order"], pk["amplitude_rad"]),
                    fontsize=7,
                    xytext=(2, 4),
                    textcoords="offset points",
                )
    ax.set_xlabel("shaft order (1 = synchronous)")
    ax.set_ylabel("amplitude of γξ (rad)")
    ax.set_title("Spectrum of γξ, steady window" + _suffix(title))
    ax.grid(True, which="both", alpha=0.3)
    return _save(fig, out / "spectrum.png")


def _draw_orbit(
    cols: dict[str, np.ndarray],
    params: SealParameters,
    summary: dict[str, Any],
    out: Path,
    title: str,
) -> Path:
    tau, lo, hi, sel = _window(cols, params, summary)
    gx, ge = cols["gamma_xi"], cols["gamma_eta"]
    fig = _figure(5.5, 5.5, left=0.15, right=0.97, bottom=0.1, top=0.93)
    ax = fig.subplots()
    # the orbit of the last ORBIT_REVS revolutions of the window (a long window's revolutions
    # overdraw each other, at a cost that grows with the run), the Poincare points of all of it
    last = sel & (tau >= tau[sel][-1] - ORBIT_REVS * 2.0 * np.pi) if sel.any() else sel
    revs = min(ORBIT_REVS, (hi - lo) / (2.0 * np.pi))
    ax.plot(
        gx[last] * 1e3, ge[last] * 1e3, lw=0.4, color="C0", label=f"orbit (last {revs:.0f} rev)"
    )
    pts = poincare_points(cols["shaft_angle"][sel], gx[sel], ge[sel])
    if len(pts):
        ax.plot(pts[:, 0] * 1e3, pts[:, 1] * 1e3, "o", ms=3, color="C3", label="once per rev")
    ax.set_xlabel("γξ (mrad)")
    ax.set_ylabel("γη (mrad)")
    ax.set_title("Tilt orbit and Poincare section" + _suffix(title), fontsize=10)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    return _save(fig, out / "orbit.png")


def _draw_contact_force(
    cols: dict[str, np.ndarray],
    params: SealParameters,
    summary: dict[str, Any],
    out: Path,
    title: str,
) -> Path:
    tau, _, _, _ = _window(cols, params, summary)
    fig = _figure(9, 4, **_TRACE)
    ax = fig.subplots()
    _trace(ax, tau, cols["contact_f_z"], lw=0.7, color="C2")
    ax.set_xlabel("τ = n t (rad)")
    ax.set_ylabel("axial contact force F_zc (N)")
    ax.set_title("Asperity contact force" + _suffix(title))
    ax.grid(True, alpha=0.3)
    return _save(fig, out / "contact_force.png")


def _draw_meters(
    cols: dict[str, np.ndarray],
    params: SealParameters,
    summary: dict[str, Any],
    out: Path,
    title: str,
) -> Path:
    tau = cols["t"] * params.shaft_speed
    fig = _figure(9, 7.5, left=0.09, right=0.89, bottom=0.07, top=0.95, hspace=0.12)
    a1, a2, a3 = fig.subplots(3, 1, sharex=True)
    _trace(a1, tau, cols["friction_torque"], lw=0.8, color="C0", label="total")
    _trace(a1, tau, cols["contact_friction_torque"], lw=0.6, color="C3", label="asperity friction")
    a1.set_ylabel("friction torque (N m)")
    a1.legend(loc="upper left", fontsize=8)
    a1.set_title("Meters: friction, leakage, face temperature" + _suffix(title))
    pw = a1.twinx()
    _trace(pw, tau, cols["friction_power"], lw=0.5, color="0.5")  # P = n T at each sample's speed
    pw.set_ylabel("power (W, grey)")
    _trace(a2, tau, cols["leakage"] * 6.0e7, lw=0.8, color="C2")  # m^3/s -> ml/min
    a2.set_ylabel("leakage (ml/min)")
    _trace(a3, tau, cols["face_temperature"] - params.fluid_temperature, lw=1.0, color="C1")
    a3.set_ylabel("face temperature rise (K)")
    cone = a3.twinx()
    _trace(cone, tau, cols["coning"] * 1e3, lw=0.8, ls="--", color="0.3")
    cone.set_ylabel("coning (mrad, dashed)")
    a3.set_xlabel("τ = n t (rad)")
    for a in (a1, a2, a3):
        a.grid(True, alpha=0.3)
    return _save(fig, out / "meters.png")


_DRAW = {
    "h_min": _draw_h_min,
    "spectrum": _draw_spectrum,
    "orbit": _draw_orbit,
    "contact_force": _draw_contact_force,
    "meters": _draw_meters,
}


def plot_pressure_maps(
    setup: ModelSetup, y: np.ndarray, out_dir: str | Path, t_s: float, title: str = ""
) -> Path:
    """Fig. 6: contact pressure P_c(r, theta) and fluid-film pressure P_f(r, theta) at one state.

    Fields from :func:`seal_sim_pkg.core.model.pressures` on a 360 x 40 cell grid (1 degree,
    1/40 of the dam), drawn over the sealing dam (stator-fixed theta, radius r); writes
    ``pressure.png``.
    """
    with matplotlib.rc_context(STYLE):
        return _plot_pressure_maps(setup, y, out_dir, t_s, title)


def _plot_pressure_maps(
    setup: ModelSetup, y: np.ndarray, out_dir: str | Path, t_s: float, title: str
) -> Path:
    out = Path(out_dir)
    theta = np.linspace(0.0, 2.0 * np.pi, 361)
    s = np.linspace(0.0, 1.0, 41)
    th, r, p_f, p_c = pressures(setup, y, theta, s)
    fig = _figure(11, 4.8, left=0.03, right=0.97, bottom=0.05, top=0.83, wspace=0.3)
    axes = fig.subplots(1, 2, subplot_kw={"projection": "polar"})
    for ax, field, label in (
        (axes[0], p_c, "contact pressure P_c (Pa)"),
        (axes[1], p_f / 1e6, "fluid pressure P_f (MPa)"),
    ):
        mesh = ax.pcolormesh(
            th, r * 1e3, field.T, shading="auto", cmap="inferno" if field is p_c else "viridis"
        )
        ax.set_ylim(0, r[-1] * 1e3)
        ax.set_rorigin(-r[0] * 1e3 * 0.0)
        ax.set_yticks([r[0] * 1e3, r[-1] * 1e3])
        ax.set_title(label, fontsize=10)
        fig.colorbar(mesh, ax=ax, pad=0.1, shrink=0.8)
    fig.suptitle(
        f"Pressure over the sealing dam (r in mm) at t = {t_s:.5f} s"
        + (f" - {title}" if title else ""),
        fontsize=11,
    )
    return _save(fig, out / "pressure.png")
