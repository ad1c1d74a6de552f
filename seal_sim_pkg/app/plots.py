"""Plots of a run (matplotlib's object API, Agg canvas): the figures of the paper, for any run.

The run's figures are drawn from :func:`seal_sim_pkg.app.figures.figure_data`, which reduces a
long run to what the figures show (per-bin extremes of the traces, the last 100 revolutions of
the orbit), so their cost does not grow with the run. Figures have fixed margins (no layout
pass, which draws the figure a second time).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import LogFormatter, NullFormatter

from .figures import RUN_FIGURES, envelope_trace, figure_data, pressure_fields

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

    from ..core.model import ModelSetup
    from ..core.params import SealParameters
    from ..core.simulation import Series

__all__ = [
    "draw_figure",
    "draw_pressure_maps",
    "envelope_trace",
    "plot_meters",
    "plot_pressure_maps",
    "plot_run",
    "warm_up",
]

DPI = 110
#: labels in plain Unicode text, never mathtext: building matplotlib's mathtext parser costs
#: about 0.15 s per process, a third of drawing the five figures of a short run; titles at a
#: fixed height (no search for overlapping tick labels: 0.02-0.04 s per figure, 10-30 %)
STYLE: dict[RcKeyType, Any] = {
    "text.parse_math": False,
    "axes.titley": 1.0,
    "axes.formatter.use_mathtext": False,
}


def _trace(ax: Any, trace: dict[str, np.ndarray], **style: Any) -> None:
    """Draw a trace of :func:`figures.trace_data`.

    A long one as the band between its per-bin extremes (and the line through the samples after
    the last bin), a short one as a line.
    """
    if "band_t" in trace:
        label = style.pop("label", None)
        band = ax.fill_between(
            trace["band_t"],
            trace["band_lo"],
            trace["band_hi"],
            lw=style.get("lw", 0.7),
            label=label,
        )
        band.set_color(style.get("color", "C0"))
    if "t" in trace:
        ax.plot(trace["t"], trace["y"], **style)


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
        draw_figure(name, figure_data(name, series, params, summary), out_dir, title)
        for name in RUN_FIGURES
    ]


def plot_meters(series: Series, params: SealParameters, out_dir: Path, title: str = "") -> Path:
    """Write meters.png: friction torque and power, leakage, face temperature and coning.

    Against tau, from the meters' columns of the series (docs/model.md).
    """
    return draw_figure("meters", figure_data("meters", series, params, {}), out_dir, title)


def draw_figure(figure: str, data: dict[str, Any], out_dir: str | Path, title: str = "") -> Path:
    """Draw figure ``figure`` of :data:`figures.RUN_FIGURES` from its data; returns its file.

    ``data`` is :func:`figures.figure_data` of the run, so the figure can be drawn in another
    process from it alone (``seal-rig simulate`` draws its figures in worker processes).
    """
    if figure not in _DRAW:
        raise KeyError(f"no figure {figure!r}; figures: {', '.join(RUN_FIGURES)}")
    with matplotlib.rc_context(STYLE):
        return _DRAW[figure](data, Path(out_dir), f" - {title}" if title else "")


#: margins of the 9 x 4 inch traces against tau
_TRACE = {"left": 0.08, "right": 0.98, "bottom": 0.13, "top": 0.91}


def _draw_h_min(data: dict[str, Any], out: Path, suffix: str) -> Path:
    fig = _figure(9, 4, **_TRACE)
    ax = fig.subplots()
    _trace(ax, data["trace"], lw=0.7, color="C0", label="min h / C₀")
    for k, ls in ((3, "--"), (4, ":")):
        ax.axhline(data["sigma_lines"][k], color="C3", ls=ls, lw=1.0, label=f"{k}σ")
    ax.axvspan(*data["window"], color="0.9", zorder=-1, label="steady window")
    ax.set_xlabel("τ = n t (rad)")
    ax.set_ylabel("h_min / C₀")
    ax.set_title("Minimum film thickness" + suffix)
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, out / "h_min.png")


def _draw_spectrum(data: dict[str, Any], out: Path, suffix: str) -> Path:
    fig = _figure(9, 4, left=0.09, right=0.98, bottom=0.13, top=0.91)
    ax = fig.subplots()
    if data["spectrum"] is not None:
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(LogFormatter())  # "1e-05", not mathtext
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.plot(*data["spectrum"], lw=0.8)
        for pk in data["peaks"]:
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
    ax.set_title("Spectrum of γξ, steady window" + suffix)
    ax.grid(True, which="both", alpha=0.3)
    return _save(fig, out / "spectrum.png")


def _draw_orbit(data: dict[str, Any], out: Path, suffix: str) -> Path:
    fig = _figure(5.5, 5.5, left=0.15, right=0.97, bottom=0.1, top=0.93)
    ax = fig.subplots()
    ax.plot(*data["orbit"], lw=0.4, color="C0", label=f"orbit (last {data['revs']:.0f} rev)")
    pts = data["points"]
    if pts is not None:
        ax.plot(pts[:, 0], pts[:, 1], "o", ms=3, color="C3", label="once per rev")
    ax.set_xlabel("γξ (mrad)")
    ax.set_ylabel("γη (mrad)")
    ax.set_title("Tilt orbit and Poincare section" + suffix, fontsize=10)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    return _save(fig, out / "orbit.png")


def _draw_contact_force(data: dict[str, Any], out: Path, suffix: str) -> Path:
    fig = _figure(9, 4, **_TRACE)
    ax = fig.subplots()
    _trace(ax, data["trace"], lw=0.7, color="C2")
    ax.set_xlabel("τ = n t (rad)")
    ax.set_ylabel("axial contact force F_zc (N)")
    ax.set_title("Asperity contact force" + suffix)
    ax.grid(True, alpha=0.3)
    return _save(fig, out / "contact_force.png")


def _draw_meters(data: dict[str, Any], out: Path, suffix: str) -> Path:
    fig = _figure(9, 7.5, left=0.09, right=0.89, bottom=0.07, top=0.95, hspace=0.12)
    a1, a2, a3 = fig.subplots(3, 1, sharex=True)
    _trace(a1, data["friction_torque"], lw=0.8, color="C0", label="total")
    _trace(a1, data["contact_friction_torque"], lw=0.6, color="C3", label="asperity friction")
    a1.set_ylabel("friction torque (N m)")
    a1.legend(loc="upper left", fontsize=8)
    a1.set_title("Meters: friction, leakage, face temperature" + suffix)
    pw = a1.twinx()
    _trace(pw, data["friction_power"], lw=0.5, color="0.5")  # P = n T at each sample's speed
    pw.set_ylabel("power (W, grey)")
    _trace(a2, data["leakage_ml_min"], lw=0.8, color="C2")
    a2.set_ylabel("leakage (ml/min)")
    _trace(a3, data["temperature_rise"], lw=1.0, color="C1")
    a3.set_ylabel("face temperature rise (K)")
    cone = a3.twinx()
    _trace(cone, data["coning_mrad"], lw=0.8, ls="--", color="0.3")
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

    Fields from :func:`pressure_fields`, drawn by :func:`draw_pressure_maps`; writes
    ``pressure.png``.
    """
    return draw_pressure_maps(pressure_fields(setup, y), out_dir, t_s, title)


def draw_pressure_maps(
    fields: tuple[np.ndarray, ...], out_dir: str | Path, t_s: float, title: str = ""
) -> Path:
    """The pressure maps of ``fields`` (theta, r, P_f, P_c) at rig time ``t_s``.

    Drawn over the sealing dam (stator-fixed theta, radius r); writes ``pressure.png``.
    """
    with matplotlib.rc_context(STYLE):
        return _draw_pressure_maps(fields, out_dir, t_s, title)


def _draw_pressure_maps(
    fields: tuple[np.ndarray, ...], out_dir: str | Path, t_s: float, title: str
) -> Path:
    out = Path(out_dir)
    th, r, p_f, p_c = fields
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
        ax.set_title(label, fontsize=10, y=1.1)  # above the theta labels
        fig.colorbar(mesh, ax=ax, pad=0.1, shrink=0.8)
    fig.suptitle(
        f"Pressure over the sealing dam (r in mm) at t = {t_s:.5f} s"
        + (f" - {title}" if title else ""),
        fontsize=11,
    )
    return _save(fig, out / "pressure.png")
