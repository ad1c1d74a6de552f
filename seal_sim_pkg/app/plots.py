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

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..core.analysis import order_spectrum, poincare_points
from ..core.model import ModelSetup, pressures
from ..core.params import SealParameters
from ..core.simulation import Series

__all__ = ["envelope_trace", "plot_meters", "plot_pressure_maps", "plot_run"]

#: bins of :func:`envelope_trace` (the 9-inch figures are 990 px wide at 110 dpi)
TRACE_BINS = 2000
#: the orbit is drawn over the last this many revolutions of the steady window
ORBIT_REVS = 100
DPI = 110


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
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n = params.shaft_speed
    tau = series.t * n
    c0, sig = params.clearance, params.surface_sigma
    lo, hi = summary.get("steady_window_tau", (tau[0], tau[-1]))
    sel = (tau >= lo) & (tau <= hi)
    files = []
    suffix = f" - {title}" if title else ""
    trace = {"left": 0.08, "right": 0.98, "bottom": 0.13, "top": 0.91}

    fig = _figure(9, 4, **trace)
    ax = fig.subplots()
    _trace(ax, tau, series.h_min / c0, lw=0.7, color="C0", label=r"$\min h / C_0$")
    for k, ls in ((3, "--"), (4, ":")):
        ax.axhline(k * sig / c0, color="C3", ls=ls, lw=1.0, label=rf"${k}\sigma$")
    ax.axvspan(lo, hi, color="0.9", zorder=-1, label="steady window")
    ax.set_xlabel(r"$\tau = n t$ (rad)")
    ax.set_ylabel(r"$h_{min} / C_0$")
    ax.set_title("Minimum film thickness" + suffix)
    ax.legend(loc="upper right", fontsize=8)
    files.append(_save(fig, out / "h_min.png"))

    fig = _figure(9, 4, left=0.09, right=0.98, bottom=0.13, top=0.91)
    ax = fig.subplots()
    if sel.sum() > 8:
        orders, amp = order_spectrum(series.gamma_xi[sel], params.sample_rate, n)
        keep = orders <= 6.0
        ax.set_yscale("log")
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
    ax.set_ylabel(r"amplitude of $\gamma_\xi$ (rad)")
    ax.set_title(r"Spectrum of $\gamma_\xi$, steady window" + suffix)
    ax.grid(True, which="both", alpha=0.3)
    files.append(_save(fig, out / "spectrum.png"))

    fig = _figure(5.5, 5.5, left=0.15, right=0.97, bottom=0.1, top=0.93)
    ax = fig.subplots()
    # the orbit of the last ORBIT_REVS revolutions of the window (a long window's revolutions
    # overdraw each other, at a cost that grows with the run), the Poincare points of all of it
    last = sel & (tau >= tau[sel][-1] - ORBIT_REVS * 2.0 * np.pi) if sel.any() else sel
    revs = min(ORBIT_REVS, (hi - lo) / (2.0 * np.pi))
    ax.plot(
        series.gamma_xi[last] * 1e3,
        series.gamma_eta[last] * 1e3,
        lw=0.4,
        color="C0",
        label=f"orbit (last {revs:.0f} rev)",
    )
    pts = poincare_points(series.shaft_angle[sel], series.gamma_xi[sel], series.gamma_eta[sel])
    if len(pts):
        ax.plot(pts[:, 0] * 1e3, pts[:, 1] * 1e3, "o", ms=3, color="C3", label="once per rev")
    ax.set_xlabel(r"$\gamma_\xi$ (mrad)")
    ax.set_ylabel(r"$\gamma_\eta$ (mrad)")
    ax.set_title("Tilt orbit and Poincare section" + suffix, fontsize=10)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    files.append(_save(fig, out / "orbit.png"))

    fig = _figure(9, 4, **trace)
    ax = fig.subplots()
    _trace(ax, tau, series.contact_f_z, lw=0.7, color="C2")
    ax.set_xlabel(r"$\tau = n t$ (rad)")
    ax.set_ylabel(r"axial contact force $F_{zc}$ (N)")
    ax.set_title("Asperity contact force" + suffix)
    ax.grid(True, alpha=0.3)
    files.append(_save(fig, out / "contact_force.png"))
    files.append(plot_meters(series, params, out, title))
    return files


def plot_meters(series: Series, params: SealParameters, out_dir: Path, title: str = "") -> Path:
    """Write meters.png: friction torque and power, leakage, face temperature and coning.

    Against tau, from the meters' columns of the series (docs/model.md).
    """
    n = params.shaft_speed
    tau = series.t * n
    fig = _figure(9, 7.5, left=0.09, right=0.89, bottom=0.07, top=0.95, hspace=0.12)
    a1, a2, a3 = fig.subplots(3, 1, sharex=True)
    _trace(a1, tau, series.friction_torque, lw=0.8, color="C0", label="total")
    _trace(a1, tau, series.contact_friction_torque, lw=0.6, color="C3", label="asperity friction")
    a1.set_ylabel("friction torque (N m)")
    a1.legend(loc="upper left", fontsize=8)
    a1.set_title("Meters: friction, leakage, face temperature" + (f" - {title}" if title else ""))
    pw = a1.twinx()
    _trace(pw, tau, series.friction_power, lw=0.5, color="0.5")  # P = n T at each sample's speed
    pw.set_ylabel("power (W, grey)")
    _trace(a2, tau, series.leakage * 6.0e7, lw=0.8, color="C2")  # m^3/s -> ml/min
    a2.set_ylabel("leakage (ml/min)")
    _trace(a3, tau, series.face_temperature - params.fluid_temperature, lw=1.0, color="C1")
    a3.set_ylabel("face temperature rise (K)")
    cone = a3.twinx()
    _trace(cone, tau, series.coning * 1e3, lw=0.8, ls="--", color="0.3")
    cone.set_ylabel("coning (mrad, dashed)")
    a3.set_xlabel(r"$\tau = n t$ (rad)")
    for a in (a1, a2, a3):
        a.grid(True, alpha=0.3)
    return _save(fig, Path(out_dir) / "meters.png")


def plot_pressure_maps(
    setup: ModelSetup, y: np.ndarray, out_dir: str | Path, t_s: float, title: str = ""
) -> Path:
    """Fig. 6: contact pressure P_c(r, theta) and fluid-film pressure P_f(r, theta) at one state.

    Fields from :func:`seal_sim_pkg.core.model.pressures` on a 360 x 40 cell grid (1 degree,
    1/40 of the dam), drawn over the sealing dam (stator-fixed theta, radius r); writes
    ``pressure.png``.
    """
    out = Path(out_dir)
    theta = np.linspace(0.0, 2.0 * np.pi, 361)
    s = np.linspace(0.0, 1.0, 41)
    th, r, p_f, p_c = pressures(setup, y, theta, s)
    fig = _figure(11, 4.8, left=0.03, right=0.97, bottom=0.05, top=0.83, wspace=0.3)
    axes = fig.subplots(1, 2, subplot_kw={"projection": "polar"})
    for ax, field, label in (
        (axes[0], p_c, "contact pressure $P_c$ (Pa)"),
        (axes[1], p_f / 1e6, "fluid pressure $P_f$ (MPa)"),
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
