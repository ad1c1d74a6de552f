"""Plots of a run (matplotlib, Agg backend): the figures of the paper, for any run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..core.analysis import order_spectrum, poincare_points
from ..core.model import ModelSetup, pressures
from ..core.params import SealParameters
from ..core.simulation import Series

__all__ = ["plot_pressure_maps", "plot_run"]


def plot_run(
    series: Series,
    params: SealParameters,
    summary: dict[str, Any],
    out_dir: str | Path,
    title: str = "",
) -> list[Path]:
    """Write h_min.png, spectrum.png, orbit.png, contact_force.png into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n = params.shaft_speed
    tau = series.t * n
    c0, sig = params.clearance, params.surface_sigma
    lo, hi = summary.get("steady_window_tau", (tau[0], tau[-1]))
    sel = (tau >= lo) & (tau <= hi)
    files = []
    suffix = f" - {title}" if title else ""

    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(tau, series.h_min / c0, lw=0.7, color="C0", label=r"$\min h / C_0$")
    for k, ls in ((3, "--"), (4, ":")):
        ax.axhline(k * sig / c0, color="C3", ls=ls, lw=1.0, label=rf"${k}\sigma$")
    ax.axvspan(lo, hi, color="0.9", zorder=-1, label="steady window")
    ax.set_xlabel(r"$\tau = n t$ (rad)")
    ax.set_ylabel(r"$h_{min} / C_0$")
    ax.set_title("Minimum film thickness" + suffix)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    files.append(out / "h_min.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 4))
    if sel.sum() > 8:
        orders, amp = order_spectrum(series.gamma_xi[sel], params.sample_rate, n)
        keep = orders <= 6.0
        ax.semilogy(orders[keep], np.maximum(amp[keep], 1e-12), lw=0.8)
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
    fig.tight_layout()
    files.append(out / "spectrum.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    ax.plot(
        series.gamma_xi[sel] * 1e3, series.gamma_eta[sel] * 1e3, lw=0.4, color="C0", label="orbit"
    )
    pts = poincare_points(series.shaft_angle[sel], series.gamma_xi[sel], series.gamma_eta[sel])
    if len(pts):
        ax.plot(pts[:, 0] * 1e3, pts[:, 1] * 1e3, "o", ms=3, color="C3", label="once per rev")
    ax.set_xlabel(r"$\gamma_\xi$ (mrad)")
    ax.set_ylabel(r"$\gamma_\eta$ (mrad)")
    ax.set_title("Tilt orbit and Poincare section" + suffix, fontsize=10)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    fig.tight_layout()
    files.append(out / "orbit.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(tau, series.contact_f_z, lw=0.7, color="C2")
    ax.set_xlabel(r"$\tau = n t$ (rad)")
    ax.set_ylabel(r"axial contact force $F_{zc}$ (N)")
    ax.set_title("Asperity contact force" + suffix)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    files.append(out / "contact_force.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files


def plot_pressure_maps(
    setup: ModelSetup, y: np.ndarray, out_dir: str | Path, t_s: float, title: str = ""
) -> Path:
    """Fig. 6: contact pressure P_c(r, theta) and fluid-film pressure P_f(r, theta) at one state.

    Fields from :func:`seal_sim_pkg.core.model.pressures` on a fine (360 x 41) grid, drawn over the
    sealing dam (stator-fixed theta, radius r); writes ``pressure.png``.
    """
    out = Path(out_dir)
    theta = np.linspace(0.0, 2.0 * np.pi, 361)
    s = np.linspace(0.0, 1.0, 41)
    th, r, p_f, p_c = pressures(setup, y, theta, s)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8), subplot_kw={"projection": "polar"})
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
    fig.tight_layout()
    path = out / "pressure.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
