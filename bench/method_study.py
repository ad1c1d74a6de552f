"""Integrator study: Shampine (1982) order-4 Rosenbrock against ROS34PW2.

    .venv/bin/python bench/method_study.py CASE[,CASE...]

Runs each variant in V for tau_end 1500 and prints the steady-window statistics, RTF, steps per
revolution, rejections and work (trial steps x right-hand sides + 2 per Jacobian). See
docs/performance.md and docs/validation.md.
"""

import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from seal_sim_pkg.core.analysis import summarize
from seal_sim_pkg.core.params import SealParameters, preset_path
from seal_sim_pkg.core.simulation import Simulation


def cu(nt, nr, nc, tol):
    return {
        "fidelity": "custom",
        "n_theta": nt,
        "n_radial": nr,
        "n_radial_contact": nc,
        "rtol": tol,
        "atol": tol,
    }


V = [
    ("shampine 2e-3 PI", 1, cu(32, 5, 6, 2e-3), 4.0, 1.0),
    ("shampine 2.5e-3 PI", 1, cu(32, 5, 6, 2.5e-3), 4.0, 1.0),
    ("shampine 2.5e-3 PI 32x4x6", 1, cu(32, 4, 6, 2.5e-3), 4.0, 1.0),
]
for case in sys.argv[1].split(","):
    for label, m, over, gr, pi in V:
        p = SealParameters.from_file(preset_path(case), {"tau_end": 1500.0, **over})
        sim = Simulation(p)
        sim.method = m
        sim.max_growth = gr
        sim.pi_control = pi
        sim.reset()
        sim.advance(1e-4)
        sim.reset()
        t0 = time.perf_counter()
        s = sim.run()
        wall = time.perf_counter() - t0
        d = summarize(s, p, sim.derived, sim.status, wall)
        c = sim.counters
        print(
            f"{case} {label} | {sim.status} | "
            f"hmin {d['h_min_over_C0']['min']:.5f} {d['h_min_over_C0']['max']:.5f} | "
            f"Fmax {d['contact_force_max_N']:.4g} Fmean {d['contact_force_mean_N']:.4g} "
            f"frac {d['contact_time_fraction']:.3f} | RTF {d['real_time_factor']:.2f} | "
            f"steps/rev {c['steps'] / (1500 / 2 / math.pi):.1f} rej {c['rejected']} | "
            f"work {(3 if m == 0 else 2) * (c['steps'] + c['rejected']) + 2 * c['jacobians']}",
            flush=True,
        )
