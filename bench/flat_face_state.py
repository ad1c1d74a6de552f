"""What the flat face (set 1, beta = 0) turns into: axial lift, relative tilt and contact over time.

    .venv/bin/python bench/flat_face_state.py [--tau-end 400] [--fidelity reference]

Prints, per 5 rad window of tau, the mean axial position u_z/C0, the relative tilt gamma* (mean
and max), the minimum film h_min/C0, the peak contact force and the stator tilt magnitude
(docs/validation.md, Fig. 8).
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from seal_sim_pkg.core.params import SealParameters, preset_path
from seal_sim_pkg.core.simulation import Simulation


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tau-end", type=float, default=400.0)
    ap.add_argument("--fidelity", default="reference")
    args = ap.parse_args()
    p = SealParameters.from_file(
        preset_path("set1_flat_face"), {"fidelity": args.fidelity, "sample_rate": 2048.0}
    )
    s = Simulation(p).run(tau_end=args.tau_end)
    tau = s.t * p.shaft_speed
    a = s.gamma_xi - p.rotor_runout * np.cos(s.shaft_angle)
    b = s.gamma_eta - p.rotor_runout * np.sin(s.shaft_angle)
    rel = np.hypot(a, b)
    print(
        "| tau | u_z/C0 | gamma* mean (mrad) | gamma* max (mrad) | h_min/C0 min | F_c max (N) "
        "| stator tilt (mrad) |"
    )
    print("|---|---|---|---|---|---|---|")
    for t0 in (0, 5, 10, 20, 30, 40, 50, 60, 80, 100, 150, 200, 300, args.tau_end - 10):
        m = (tau >= t0) & (tau < t0 + 5)
        if not m.any():
            continue
        print(
            f"| {t0:g} | {s.u_z[m].mean() / p.clearance:+.2f} | {rel[m].mean() * 1e3:.3f} "
            f"| {rel[m].max() * 1e3:.3f} | "
            f"{s.h_min[m].min() / p.clearance:.3f} | {s.contact_f_z[m].max():.3g} | "
            f"{np.hypot(s.gamma_xi[m], s.gamma_eta[m]).mean() * 1e3:.2f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
