"""Grid and tolerance convergence of the seal core (docs/validation.md tables).

    .venv/bin/python bench/convergence.py [--tau 1500] [--cases set1_light_contact,...]

For each case, runs `live`, `reference` and a much finer, much tighter run
(128 x 8 nodes, 16 contact nodes, rtol = atol = 1e-7) plus grid/tolerance
variations, and prints the steady-window statistics (second half of the run):
h_min envelope (/C0), peak and mean axial contact force, contact time fraction,
Poincare return error, real-time factor.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from seal_sim_pkg.core.analysis import summarize
from seal_sim_pkg.core.params import SealParameters, preset_path
from seal_sim_pkg.core.simulation import Simulation

FINE = {
    "fidelity": "custom",
    "n_theta": 128,
    "n_radial": 8,
    "n_radial_contact": 16,
    "rtol": 1e-7,
    "atol": 1e-7,
}
VARIANTS = {
    "live": {"fidelity": "live"},
    "reference": {"fidelity": "reference"},
    "ref grid, rtol 1e-4": {
        "fidelity": "custom",
        "n_theta": 32,
        "n_radial": 6,
        "n_radial_contact": 6,
        "rtol": 1e-4,
        "atol": 1e-4,
    },
    "ref tol, 64x6x12": {
        "fidelity": "custom",
        "n_theta": 64,
        "n_radial": 6,
        "n_radial_contact": 12,
        "rtol": 3e-5,
        "atol": 3e-5,
    },
    "ref tol, 32x4x4": {
        "fidelity": "custom",
        "n_theta": 32,
        "n_radial": 4,
        "n_radial_contact": 4,
        "rtol": 3e-5,
        "atol": 3e-5,
    },
    "fine (128x8x16, 1e-7)": FINE,
}


def run(name: str, tau: float, over: dict) -> dict:
    p = SealParameters.from_file(preset_path(name), {"tau_end": tau, **over})
    sim = Simulation(p)
    sim.advance(1e-4)
    sim.reset()
    t0 = time.perf_counter()
    s = sim.run()
    wall = time.perf_counter() - t0
    return summarize(s, p, sim.derived, sim.status, wall)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tau", type=float, default=1500.0)
    ap.add_argument("--cases", default="set1_light_contact,set2_heavy_contact,set1_flat_face")
    ap.add_argument("--variants", default=";".join(VARIANTS), help="labels separated by ;")
    args = ap.parse_args()
    for case in args.cases.split(","):
        print(f"\n### {case}, tau_end = {args.tau:g}, window = second half\n")
        print(
            "| run | h_min/C0 min | h_min/C0 max | F_c max (N) | F_c mean (N) | contact time frac "
            "| Poincare return err | RTF |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for label in args.variants.split(";"):
            s = run(case, args.tau, VARIANTS[label])
            print(
                f"| {label} | {s['h_min_over_C0']['min']:.5f} | {s['h_min_over_C0']['max']:.5f} | "
                f"{s['contact_force_max_N']:.4g} | {s['contact_force_mean_N']:.4g} | "
                f"{s['contact_time_fraction']:.3f} | "
                f"{s['poincare']['return_error_rel']:.3g} "
                f"(k={s['poincare']['best_period_revs']}) | "
                f"{s['real_time_factor']:.2f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
