"""Fig. 8 with the tilt-free hydrostatic film: phases, grid check and sensitivity of the onset.

    .venv/bin/python bench/flat_face_paper.py [--part phases,grid,sensitivity] [--tau-end 3000]

``phases``: the preset ``set1_flat_face_paper`` (``hydrostatic_model: tilt_free``) at reference
fidelity, next to the default reading (``set1_flat_face``), phase by phase: the quiet phase (up to
the first contact above 1 N), the onset (first impact above 1 kN), and over the impact-rebound
cycle (from 200 tau after the onset to the end) the impact interval, peak forces, h_min, the time
spent far above C0, and the largest lines of the order spectrum of gamma_xi with the share of its
energy away from integer orders.
``grid``: the same figures for live, reference and a finer grid at a tighter tolerance.
``sensitivity``: onset against small changes of the closing force F_cls (written into the
constant vector, as bench/flat_face_closing_force.py does) and against the initial condition
(bench/flat_face_ic.py's starts).
``coning``: the narrow-seal reading with a tiny coning (each with its own balance radius), to show
that it is continuous at beta = 0 (the tilt-free reading is defined at beta = 0 only).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from seal_sim_pkg.core.analysis import order_spectrum, poincare_points, return_error, spectrum_peaks
from seal_sim_pkg.core.model import ModelConstants
from seal_sim_pkg.core.params import SealParameters, preset_path
from seal_sim_pkg.core.simulation import Series, Simulation

IMPACT_N = 1.0e3  #: an impact: axial contact force above 1 kN
CONTACT_N = 1.0  #: "no contact": below 1 N (the monitor's contact_force alert)
SETTLE_TAU = 200.0  #: the cycle's statistics start this long after the onset

FINE = {
    "fidelity": "custom",
    "n_theta": 128,
    "n_radial": 8,
    "n_radial_contact": 16,
    "rtol": 1e-6,
    "atol": 1e-6,
    "integrator": "ros34pw2",
}


def params(name: str, tau_end: float, **over: object) -> SealParameters:
    """A preset with the run length and overrides (sample rate 20480 Hz, as streamed)."""
    return SealParameters.from_file(preset_path(name), {"tau_end": tau_end, **over})


def run(p: SealParameters, d_fcls: float = 0.0, rate_eta: float | None = None) -> Series:
    """The run, with the closing force shifted by ``d_fcls`` (N) and/or gamma_eta'(0) set."""
    sim = Simulation(p)
    if d_fcls or rate_eta is not None:
        if d_fcls:
            sim.constants.closing_force += d_fcls
            ModelConstants(sim.setup.const).closing_force += d_fcls
        if rate_eta is not None:
            sim.y1[4] = rate_eta
            sim.y0[:] = sim.y1
        sim._eval_at_y1()
        sim.f1[:] = sim.fn
        sim.f0[:] = sim.fn
    s = sim.run()
    if sim.failed:
        print(f"  (run failed: {sim.status})")
    return s


def first_tau(tau: np.ndarray, mask: np.ndarray) -> float:
    """First tau where ``mask`` holds (inf if never)."""
    i = np.flatnonzero(mask)
    return float(tau[i[0]]) if i.size else math.inf


def phases(p: SealParameters, s: Series) -> dict[str, float | str]:
    """The figures of docs/validation.md, Fig. 8, from one run."""
    n, c0, sigma = p.shaft_speed, p.clearance, p.surface_sigma
    tau = s.t * n
    h, f = s.h_min, s.contact_f_z
    out: dict[str, float | str] = {}
    t_contact = first_tau(tau, f > CONTACT_N)
    t_onset = first_tau(tau, f > IMPACT_N)
    quiet = tau < t_contact
    g = np.hypot(s.gamma_xi - p.rotor_runout * np.cos(s.shaft_angle),
                 s.gamma_eta - p.rotor_runout * np.sin(s.shaft_angle))  # fmt: skip
    out["first F > 1 N (tau)"] = t_contact
    out["first F > 1 kN (tau)"] = t_onset
    early = tau < min(150.0, t_contact)
    out["quiet: h_min/C0 (tau < 150)"] = f"{h[early].min() / c0:.2f} - {h[early].max() / c0:.2f}"
    out["quiet: h_min/C0 (to first F > 1 N)"] = (
        f"{h[quiet].min() / c0:.2f} - {h[quiet].max() / c0:.2f}"
    )
    out["quiet: u_z/C0 range"] = f"{s.u_z[quiet].min() / c0:.2f} - {s.u_z[quiet].max() / c0:.2f}"
    if t_contact > 100.0:
        pk = spectrum_peaks(*order_spectrum(s.gamma_xi[quiet], p.sample_rate, n), count=3)
        out["quiet: gamma_xi peaks (order: urad)"] = ", ".join(
            f"{q['order']:.2f}: {1e6 * q['amplitude_rad']:.0f}" for q in pk
        )
    out["quiet: relative tilt max / gamma_r"] = float(g[quiet].max() / p.rotor_runout)
    out["quiet: F max (N)"] = float(f[quiet].max())
    out["first h_min < 4 sigma (tau)"] = first_tau(tau, h < 4 * sigma)
    out["first h_min < 3 sigma (tau)"] = first_tau(tau, h < 3 * sigma)
    if not math.isfinite(t_onset):
        w = tau > tau[-1] / 2
        out["late: h_min/C0"] = f"{h[w].min() / c0:.2f} - {h[w].max() / c0:.2f}"
        out["late: F max / mean (N)"] = f"{f[w].max():.0f} / {f[w].mean():.1f}"
        return out
    on = (tau >= t_onset) & (tau < t_onset + SETTLE_TAU)
    out["onset window: gamma_xi energy away from integer orders"] = off_integer(
        s.gamma_xi[on], p.sample_rate, n
    )
    out["onset window: Poincare best period (revs) / return error"] = poincare(s, on)
    w = tau > t_onset + SETTLE_TAU
    if np.count_nonzero(w) < 100:
        return out
    tw = tau[w]
    above = f[w] > IMPACT_N
    starts = np.flatnonzero(np.diff(above.astype(int)) == 1) + 1
    peaks = [f[w][a : a + np.argmax(~above[a:])].max() for a in starts if not above[a:].all()]
    out["cycle: impacts"] = float(starts.size)
    out["cycle: impact interval median (tau)"] = (
        float(np.median(np.diff(tw[starts]))) if starts.size > 2 else math.nan
    )
    out["cycle: peak force median / max (N)"] = f"{np.median(peaks):.0f} / {f[w].max():.0f}"
    out["cycle: h_min/C0 min / median / max"] = (
        f"{h[w].min() / c0:.2f} / {np.median(h[w]) / c0:.2f} / {h[w].max() / c0:.1f}"
    )
    out["cycle: time with h_min > C0 / > 2 C0"] = (
        f"{np.mean(h[w] > c0):.2f} / {np.mean(h[w] > 2 * c0):.2f}"
    )
    out["cycle: contact time fraction (> 1 mN)"] = float(np.mean(f[w] > 1e-3))
    out["cycle: u_z/C0 range"] = f"{s.u_z[w].min() / c0:.1f} - {s.u_z[w].max() / c0:.1f}"
    orders, amp = order_spectrum(s.gamma_xi[w], p.sample_rate, n)
    pk = spectrum_peaks(orders, amp, count=6)
    out["cycle: gamma_xi peaks (order: urad)"] = ", ".join(
        f"{q['order']:.2f}: {1e6 * q['amplitude_rad']:.0f}" for q in pk
    )
    out["cycle: gamma_xi energy away from integer orders"] = off_integer(
        s.gamma_xi[w], p.sample_rate, n
    )
    out["cycle: Poincare best period (revs) / return error"] = poincare(s, w)
    return out


def off_integer(x: np.ndarray, rate: float, n: float) -> float:
    """Share of the spectral energy at orders 0.25-20 farther than 0.05 from an integer order."""
    orders, amp = order_spectrum(x, rate, n)
    band = (orders > 0.25) & (orders < 20.0)
    near = np.abs(orders - np.round(orders)) < 0.05
    e = amp[band] ** 2
    return float(e[~near[band]].sum() / e.sum())


def poincare(s: Series, sel: np.ndarray) -> str:
    """Best period (1-8 revolutions) of the once-per-revolution tilt samples, and its error."""
    pts = poincare_points(s.shaft_angle[sel], s.gamma_xi[sel], s.gamma_eta[sel])
    size = float(max(np.ptp(s.gamma_xi[sel]), np.ptp(s.gamma_eta[sel])))
    k, err = return_error(pts, size)
    return f"{k} / {err:.3f}"


def print_table(rows: list[tuple[str, dict[str, float | str]]]) -> None:
    """Markdown table, one column per run."""
    keys = list(dict.fromkeys(k for _, r in rows for k in r))
    print("| quantity | " + " | ".join(label for label, _ in rows) + " |")
    print("|---|" + "---|" * len(rows))
    for k in keys:
        cells = []
        for _, r in rows:
            v = r.get(k, "-")
            cells.append(f"{v:.4g}" if isinstance(v, float) else str(v))
        print(f"| {k} | " + " | ".join(cells) + " |")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--part", default="phases,grid,sensitivity,coning")
    ap.add_argument("--tau-end", type=float, default=3000.0)
    args = ap.parse_args()
    parts = args.part.split(",")
    te = args.tau_end
    if "phases" in parts:
        p0 = params("set1_flat_face", te, fidelity="reference")
        axial = 2 * math.pi * math.sqrt(p0.stator_mass / p0.axial_stiffness) * p0.shaft_speed
        print(f"axial natural period 2 pi sqrt(m / K_sz) = {axial:.1f} tau")
        rows = []
        for name in ("set1_flat_face_paper", "set1_flat_face"):
            p = params(name, te, fidelity="reference")
            w0 = time.perf_counter()
            s = run(p)
            print(f"  {name}: wall {time.perf_counter() - w0:.1f} s", flush=True)
            rows.append((f"{name} ({p.hydrostatic_model})", phases(p, s)))
        print_table(rows)
    if "grid" in parts:
        rows = []
        for label, over in (
            ("live", {"fidelity": "live"}),
            ("reference", {"fidelity": "reference"}),
            ("128 x 8 x 16, ros34pw2 1e-6", FINE),
        ):
            p = params("set1_flat_face_paper", te, **over)
            w0 = time.perf_counter()
            s = run(p)
            print(f"  {label}: wall {time.perf_counter() - w0:.1f} s", flush=True)
            rows.append((label, phases(p, s)))
        print_table(rows)
    if "sensitivity" in parts:
        p = params("set1_flat_face_paper", te, fidelity="reference")
        rate = p.rotor_runout * p.shaft_speed
        print("| start | F_cls change (N) | first F > 1 N (tau) | first F > 1 kN (tau) |")
        print("|---|---|---|---|")
        cases: list[tuple[str, float, float | None]] = [
            ("paper IC", d, None)
            for d in (
                -2.0,
                -1.0,
                -0.5,
                -0.25,
                -0.1,
                0.0,
                0.1,
                0.25,
                0.35,
                0.4,
                0.45,
                0.47,
                0.48,
                0.49,
                0.5,
                1.0,
            )
        ]
        cases += [("tracking IC: gamma_eta'(0) = gamma_r n", 0.0, rate)]
        cases += [("half tracking IC", 0.0, 0.5 * rate)]
        for label, d, r in cases:
            s = run(p, d_fcls=d, rate_eta=r)
            tau = s.t * p.shaft_speed
            a = first_tau(tau, s.contact_f_z > CONTACT_N)
            b = first_tau(tau, s.contact_f_z > IMPACT_N)
            print(f"| {label} | {d:+.2f} | {a:.0f} | {b:.0f} |", flush=True)
    if "coning" in parts:
        print(
            "| coning (rad), narrow_seal | first F > 1 N (tau) | second half: h_min/C0 "
            "| F max (N) |"
        )
        print("|---|---|---|---|")
        for beta in (0.0, 1e-7, 1e-6, 1e-5):
            p = params("set1_flat_face", te, fidelity="reference", coning=beta)
            s = run(p)
            tau = s.t * p.shaft_speed
            w = tau > tau[-1] / 2
            print(
                f"| {beta:g} | {first_tau(tau, s.contact_f_z > CONTACT_N):.1f} | "
                f"{s.h_min[w].min() / p.clearance:.3f} - {s.h_min[w].max() / p.clearance:.3f} | "
                f"{s.contact_f_z[w].max():.0f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
