"""Start-up of a flat face with thermal coning: contact, heating, coning, and whether the film
recovers (docs/validation.md, "Beyond the paper").

    .venv/bin/python bench/thermal_startup.py [--seconds 20] [--ramp 500] [--out docs/img]
        [--coning0 0,0.02,0.04,0.06,0.1] [--k-beta 0,0.5,1,2,4] [--capacity 50] [--workers 2]

Set 1 (``set1_flat_face``: the paper's set 1, ``hydrostatic_model: narrow_seal``) with an
initial coning beta_0 (0: the flat face of Fig. 8) and ``thermal_coning: true``: the shaft at
rest at t = 0, then run up to 1000 rad/s at ``--ramp`` rad/s^2. For each beta_0 (mrad), thermal
coning coefficient (multiples of the default 1.4e-5 rad/K) and face heat capacity (J/K;
tau_th = C / 15 W/K) the run is integrated offline (``Simulation``) for ``--seconds`` of rig
time. Recorded per case: the first contact (axial asperity force > 1 mN),
the face temperature rise and coning over time, the recovery time (the start of the last
stretch of at least 0.5 s, reaching the end of the run, in which the monitor's alert lines are
clear: contact force below 1 N, h_min above 4 sigma), or a failure (no such stretch: the faces
stay in contact). Writes
``thermal_startup.png`` (h_min, contact force, temperature and coning of the default case and of
the default capacity's k_beta cases) and ``thermal_startup_map.png`` (recovery time over the
k_beta x capacity grid), and prints the table of the study.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from seal_sim_pkg.core.params import SealParameters, preset_path
from seal_sim_pkg.core.simulation import Simulation
from seal_sim_pkg.interface.contract import CONTACT_FORCE_THRESHOLD_N

K_BETA_DEFAULT = 1.4e-5
RECOVERED_FOR_S = 0.5
RECOVERED_H_OVER_SIGMA = 4.0
RECOVERED_FORCE_N = 1.0
DECIMATE = 64  # keep every 64th sample (320 Hz) of the traces for the figures


def run_case(
    k_factor: float, capacity: float, seconds: float, ramp: float, coning0: float = 0.0
) -> dict:
    p = SealParameters.from_file(
        preset_path("set1_flat_face"),
        {
            "coning": coning0,
            "thermal_coning": True,
            "thermal_coning_coefficient": k_factor * K_BETA_DEFAULT,
            "face_heat_capacity": capacity,
        },
    )
    sim = Simulation(p)
    sim.set_controls(shaft_speed=0.0)  # at rest at t = 0
    sim.set_controls(shaft_speed=p.shaft_speed, speed_ramp_rate=ramp)
    c0 = time.process_time()
    parts = []
    t = 0.0
    while t < seconds - 1e-9 and not sim.failed:
        t = min(seconds, t + 0.05)
        s = sim.advance(t)
        if len(s):
            parts.append(
                np.column_stack(
                    (
                        s.t,
                        s.h_min,
                        s.contact_f_z,
                        s.face_temperature - p.fluid_temperature,
                        s.coning,
                        s.shaft_speed,
                        s.friction_torque,
                    )
                )
            )
    cpu = time.process_time() - c0
    data = np.concatenate(parts)
    tt, h, fz = data[:, 0], data[:, 1], data[:, 2]
    # recovered: the monitor's alert lines clear (h_min above 4 sigma, contact below 1 N)
    ok = (fz < RECOVERED_FORCE_N) & (h > RECOVERED_H_OVER_SIGMA * p.surface_sigma)
    contact = fz > CONTACT_FORCE_THRESHOLD_N
    first_contact = float(tt[np.argmax(contact)]) if contact.any() else None
    recovery = None
    if not sim.failed and ok[-1]:
        bad = np.nonzero(~ok)[0]
        start = float(tt[bad[-1] + 1]) if bad.size else float(tt[0])
        if tt[-1] - start >= RECOVERED_FOR_S and bad.size:
            recovery = start
    # summaries per case
    last_contact = float(tt[np.nonzero(contact)[0][-1]]) if contact.any() else None
    return {
        "k_factor": k_factor,
        "capacity": capacity,
        "coning0": coning0,
        "status": sim.status,
        "first_contact_s": first_contact,
        "last_contact_s": last_contact,
        "recovery_s": recovery,
        "rise_at_recovery_K": float(np.interp(recovery, tt, data[:, 3])) if recovery else None,
        "coning_at_recovery_rad": float(np.interp(recovery, tt, data[:, 4])) if recovery else None,
        "max_contact_N": float(fz.max()),
        "min_h_over_sigma": float(h.min() / p.surface_sigma),
        "end_rise_K": float(data[-1, 3]),
        "end_coning_rad": float(data[-1, 4]),
        "end_h_over_sigma": float(h[tt >= tt[-1] - 2.0].min() / p.surface_sigma),
        "end_contact_N": float(fz[tt >= tt[-1] - 2.0].max()),
        "sim_s": float(tt[-1]),
        "cpu_s": cpu,
        "trace": data[::DECIMATE],
        "sigma": p.surface_sigma,
        "c0": p.clearance,
    }


def _fmt(x: float | None, f: str) -> str:
    return "-" if x is None else format(x, f)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--ramp", type=float, default=500.0)
    ap.add_argument("--k-beta", default="0,0.5,1,2,4", help="multiples of 1.4e-5 rad/K")
    ap.add_argument("--capacity", default="50", help="face heat capacity (J/K), list")
    ap.add_argument("--coning0", default="0,0.02,0.04,0.06,0.1", help="beta_0 (mrad), list")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="docs/img")
    args = ap.parse_args()
    ks = [float(x) for x in args.k_beta.split(",")]
    caps = [float(x) for x in args.capacity.split(",")]
    cones = [1e-3 * float(x) for x in args.coning0.split(",")]
    cases = [(k, c, b) for b in cones for c in caps for k in ks]
    Simulation(SealParameters(tau_end=1.0)).run()  # compile once before the workers start
    with ProcessPoolExecutor(max_workers=args.workers) as ex:
        futs = [ex.submit(run_case, k, c, args.seconds, args.ramp, b) for k, c, b in cases]
        results = [f.result() for f in futs]
    print(
        "| beta_0 (mrad) | k_beta (rad/K) | C_th (J/K), tau_th (s) | first contact (s) | "
        "recovered at (s) | dT, beta then (K, mrad) | last contact (s) | peak contact (N) | "
        "min h/sigma | last 2 s: dT (K), beta (mrad), min h/sigma, peak contact (N) | status | "
        "CPU s (rig s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        then = (
            f"{r['rise_at_recovery_K']:.2f}, {1e3 * r['coning_at_recovery_rad']:.3f}"
            if r["recovery_s"] is not None
            else "-"
        )
        print(
            f"| {1e3 * r['coning0']:g} | {r['k_factor'] * K_BETA_DEFAULT:.2g} | {r['capacity']:g}, "
            f"{r['capacity'] / 15.0:.2g} | {_fmt(r['first_contact_s'], '.3f')} | "
            f"{_fmt(r['recovery_s'], '.2f') if r['recovery_s'] is not None else 'not'} | "
            f"{then} | {_fmt(r['last_contact_s'], '.2f')} | {r['max_contact_N']:.3g} | "
            f"{r['min_h_over_sigma']:.2f} | {r['end_rise_K']:.2f}, "
            f"{1e3 * r['end_coning_rad']:.3f}, {r['end_h_over_sigma']:.2f}, "
            f"{r['end_contact_N']:.3g} | {r['status']} | "
            f"{r['cpu_s']:.0f} ({r['sim_s']:.1f}) |"
        )
    plot(results, ks, caps, cones, Path(args.out))
    return 0


def plot(
    results: list[dict], ks: list[float], caps: list[float], cones: list[float], out: Path
) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out.mkdir(parents=True, exist_ok=True)
    cap = 50.0 if 50.0 in caps else caps[-1]
    k_show = 1.0 if 1.0 in ks else ks[0]
    fig = Figure(figsize=(10, 9))
    FigureCanvasAgg(fig)
    axes = fig.subplots(4, 1, sharex=True)
    shown = [
        x
        for x in results
        if x["capacity"] == cap
        and (x["coning0"] == 0.0 or x["k_factor"] == k_show)
        and not (x["coning0"] == 0.0 and x["k_factor"] not in (0.0, k_show, ks[-1]))
    ]
    for i, r in enumerate(shown):
        d = r["trace"]
        label = (
            f"beta_0 = {1e3 * r['coning0']:g} mrad, k_beta = {r['k_factor'] * K_BETA_DEFAULT:.2g}"
        )
        col = f"C{i}"
        axes[0].plot(d[:, 0], d[:, 1] / r["sigma"], color=col, lw=0.6, label=label)
        axes[1].plot(d[:, 0], d[:, 2], color=col, lw=0.6)
        axes[2].plot(d[:, 0], d[:, 3], color=col, lw=1.0)
        axes[3].plot(d[:, 0], d[:, 4] * 1e3, color=col, lw=1.0)
    axes[0].axhline(3.0, color="k", ls="--", lw=0.8)
    axes[0].set_ylim(0, 12)
    axes[0].set_ylabel(r"$h_{min}/\sigma$")
    axes[0].legend(fontsize=7, ncol=2, loc="upper right")
    axes[1].set_yscale("symlog", linthresh=1.0)
    axes[1].set_ylim(bottom=0.0)
    axes[1].set_ylabel("contact force (N)")
    axes[2].set_ylabel("face temperature rise (K)")
    axes[3].set_ylabel("coning (mrad)")
    axes[3].set_xlabel("rig time t (s): shaft at rest at 0, ramped to 1000 rad/s at 500 rad/s^2")
    axes[0].set_title(
        f"Set 1 started from rest with thermal coning, C_th = {cap:g} J/K (k_beta in rad/K)",
        loc="left",
    )
    for a in axes:
        a.grid(alpha=0.3)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.06, top=0.96, hspace=0.12)
    fig.savefig(out / "thermal_startup.png", dpi=100)

    rows = [(b, c) for b in cones for c in caps]
    fig = Figure(figsize=(7.5, 1.2 + 0.45 * len(rows)))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for j, (b, c) in enumerate(rows):
        for i, k in enumerate(ks):
            r = next(
                x
                for x in results
                if x["k_factor"] == k and x["capacity"] == c and x["coning0"] == b
            )
            rec = r["recovery_s"]
            if r["status"] != "ok":
                text, colour = "solver stopped", "tab:gray"
            elif rec is not None:
                text, colour = f"{rec:.1f} s", "tab:green"
            elif r["first_contact_s"] is None:
                text, colour = "no contact", "tab:green"
            else:
                f_end = r["end_contact_N"]
                text = f"{f_end:.0f} N" if f_end >= 10.0 else f"{f_end:.2g} N"
                colour = "tab:red"
            ax.scatter(i, j, s=420, color=colour, alpha=0.55)
            ax.annotate(text, (i, j), ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(ks)), [f"{k * K_BETA_DEFAULT:.2g}" for k in ks])
    ax.set_yticks(
        range(len(rows)), [f"beta_0 {1e3 * b:g} mrad, tau_th {c / 15.0:.2g} s" for b, c in rows]
    )
    ax.set_xlabel("thermal coning coefficient k_beta (rad/K)")
    ax.set_xlim(-0.6, len(ks) - 0.4)
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ax.set_title(
        "Recovered at (s), or peak contact force of the last 2 s: start-up from rest",
        fontsize=10,
    )
    fig.subplots_adjust(left=0.33, right=0.97, bottom=0.5 / (1.2 + 0.45 * len(rows)) + 0.05)
    fig.savefig(out / "thermal_startup_map.png", dpi=100)


if __name__ == "__main__":
    raise SystemExit(main())
