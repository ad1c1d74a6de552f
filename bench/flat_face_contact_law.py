"""Sensitivity of the flat face (Fig. 8) to the contact law: our P_c table against a single exponential.

    .venv/bin/python bench/flat_face_contact_law.py [--tau-end 3000] [--fit-range 0,4] \
        [--fidelity reference]

The paper replaces Eq. 26 by an exponential fit whose coefficients it does not print. This fits
log P_c of our table (Eq. 26 by quadrature) by a straight line in x = h/sigma over --fit-range,
prints the fit's error against Eq. 26, runs the flat face with that law in place of the table
(the compiled kernel's table rebuilt from the fit, the cut-off moved to where the fit falls below
the same 1e-3 Pa floor) and prints the steady-window statistics beside the table's run. A
sensitivity study, not a change of the model (docs/validation.md, Fig. 8).
"""  # noqa: E501  the summary line is the argparse description (__doc__.splitlines()[0]): kept whole

import argparse
import dataclasses
import math
import os
import sys
import time

import numpy as np
from scipy.interpolate import CubicSpline

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from seal_sim_pkg.core.analysis import summarize
from seal_sim_pkg.core.contact import (
    CONTACT_PRESSURE_FLOOR_PA,
    TABLE_LOW_H_OVER_SIGMA,
    TABLE_STEP_H_OVER_SIGMA,
)
from seal_sim_pkg.core.model import ModelConstants
from seal_sim_pkg.core.params import SealParameters, preset_path
from seal_sim_pkg.core.simulation import Simulation


def exponential_setup(sim: Simulation, lo: float, hi: float):
    tab = sim.setup.table
    xs_fit = np.linspace(lo, hi, 201)
    logp = tab.log_pressure(xs_fit * tab.sigma)
    slope, icpt = np.polyfit(xs_fit, logp, 1)
    x_cut = (math.log(CONTACT_PRESSURE_FLOOR_PA) - icpt) / slope
    step = TABLE_STEP_H_OVER_SIGMA
    n = math.ceil((x_cut + 0.5 - TABLE_LOW_H_OVER_SIGMA) / step) + 1
    xs = TABLE_LOW_H_OVER_SIGMA + step * np.arange(n)
    lin = icpt + slope * xs
    p_spline = CubicSpline(xs, np.exp(lin), bc_type="not-a-knot")
    log_c = np.zeros((4, n - 1))
    log_c[2] = slope
    log_c[3] = lin[:-1]
    coeffs = np.ascontiguousarray(np.vstack([p_spline.c, log_c]).T)
    const = sim.setup.const.copy()
    ModelConstants(const).contact_cutoff_gap = x_cut * tab.sigma
    sim.setup = dataclasses.replace(sim.setup, table_coeffs=coeffs, const=const)
    sim.reset()
    # the fit against Eq. 26 (our table) at a few film thicknesses
    check = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    ratio = np.exp(icpt + slope * check) / tab.pressure(check * tab.sigma)
    return slope, icpt, x_cut, dict(zip(check, ratio, strict=True))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tau-end", type=float, default=3000.0)
    ap.add_argument("--fit-range", default="0,4")
    ap.add_argument("--fidelity", default="reference")
    args = ap.parse_args()
    lo, hi = (float(v) for v in args.fit_range.split(","))
    p = SealParameters.from_file(
        preset_path("set1_flat_face"), {"tau_end": args.tau_end, "fidelity": args.fidelity}
    )
    print(
        "| contact law | h_min/C0 min | h_min/C0 max | first tau with h_min < 3 sigma "
        "| F_c max (N) | F_c mean (N) | contact time frac | status |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for label in ("table (Eq. 26)", f"exponential fit on h/sigma in [{lo:g}, {hi:g}]"):
        sim = Simulation(p)
        if label.startswith("exponential"):
            slope, icpt, x_cut, ratio = exponential_setup(sim, lo, hi)
            fit = (
                f"P_c = exp({icpt:.3f} {slope:+.3f} h/sigma) Pa, cut at h/sigma = {x_cut:.2f}; "
                "fit / Eq. 26 at h/sigma 0..5: " + ", ".join(f"{r:.2f}" for r in ratio.values())
            )
        t0 = time.perf_counter()
        s = sim.run()
        d = summarize(s, p, sim.derived, sim.status, time.perf_counter() - t0)
        below = np.nonzero(s.h_min < 3.0 * p.surface_sigma)[0]
        first = f"{s.t[below[0]] * p.shaft_speed:.0f}" if below.size else "never"
        print(
            f"| {label} | {d['h_min_over_C0']['min']:.3f} | {d['h_min_over_C0']['max']:.3f} "
            f"| {first} | "
            f"{d['contact_force_max_N']:.4g} | {d['contact_force_mean_N']:.4g} "
            f"| {d['contact_time_fraction']:.3f} | {sim.status} |",
            flush=True,
        )
    print(f"\n{fit}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
