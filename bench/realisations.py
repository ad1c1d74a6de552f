"""Spread of the statistics between independent realisations of the aperiodic regimes.

    .venv/bin/python bench/realisations.py [--tau 3000] [--count 6] [--fidelity reference]

Aperiodic trajectories diverge by nature, so their statistics, not their samples, are what a
grid or tolerance study can compare; this measures how much those statistics vary between
realisations that differ only by a relative perturbation of p * k of the rotor run-out
(k = 0..count-1; p = --perturbation, default 1e-3: the same seal within any tolerance).
Steady window: the second half of the run. See docs/validation.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from seal_sim_pkg.core.analysis import summarize
from seal_sim_pkg.core.params import SealParameters, preset_path
from seal_sim_pkg.core.simulation import Simulation

STATS = (
    ("h_min/C0 min", lambda s: s["h_min_over_C0"]["min"]),
    ("h_min/C0 max", lambda s: s["h_min_over_C0"]["max"]),
    ("F_c max (N)", lambda s: s["contact_force_max_N"]),
    ("F_c mean (N)", lambda s: s["contact_force_mean_N"]),
    ("contact time frac", lambda s: s["contact_time_fraction"]),
    ("Poincare return err", lambda s: s["poincare"]["return_error_rel"]),
)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tau", type=float, default=3000.0)
    ap.add_argument("--count", type=int, default=6)
    ap.add_argument("--fidelity", default="reference")
    ap.add_argument("--cases", default="set2_heavy_contact,set1_flat_face")
    ap.add_argument(
        "--perturbation",
        type=float,
        default=1e-3,
        help="relative run-out step between realisations",
    )
    args = ap.parse_args()
    for case in args.cases.split(","):
        base = SealParameters.from_file(preset_path(case))
        rows = []
        t0 = time.perf_counter()
        for k in range(args.count):
            p = base.replace(
                tau_end=args.tau,
                fidelity=args.fidelity,
                rotor_runout=base.rotor_runout * (1 + args.perturbation * k),
            )
            sim = Simulation(p)
            s = summarize(sim.run(), p, sim.derived, sim.status, sim.wall_time_s)
            rows.append([f(s) for _, f in STATS])
        a = np.array(rows)
        print(
            f"\n### {case}, {args.fidelity}, tau_end = {args.tau:g}, {args.count} realisations, "
            f"run-out steps of {args.perturbation:g} "
            f"({time.perf_counter() - t0:.0f} s)\n"
        )
        print("| statistic | mean | min | max | spread (max - min) / mean |")
        print("|---|---|---|---|---|")
        for j, (name, _) in enumerate(STATS):
            col = a[:, j]
            spread = (col.max() - col.min()) / abs(col.mean()) if col.mean() else float("nan")
            print(
                f"| {name} | {col.mean():.4g} | {col.min():.4g} | {col.max():.4g} "
                f"| {100 * spread:.1f} % |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
