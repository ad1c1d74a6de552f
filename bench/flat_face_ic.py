"""Fig. 8 candidate cause (2): does the paper's initial condition make the flat face collapse early?

    .venv/bin/python bench/flat_face_ic.py

Flat face (set 1, coning 0), reference fidelity, from the paper's initial condition
(gamma_xi = gamma_r, all rates 0: a relative tilt rate of -gamma_r n at t = 0) and from
gentler starts where the stator already follows the rotor's tilt (gamma_eta' = gamma_r n,
or half of it). Prints the minimum film thickness (/C0) and the peak contact force up to
several tau.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from seal_sim_pkg.core.params import SealParameters, preset_path
from seal_sim_pkg.core.simulation import Simulation

p = SealParameters.from_file(preset_path("set1_flat_face"), {"fidelity": "reference"})
for label, rate in (
    ("paper IC: gamma_xi = gamma_r, rates 0", None),
    ("tracking IC: gamma_eta' = gamma_r n", p.rotor_runout * p.shaft_speed),
    ("half tracking", 0.5 * p.rotor_runout * p.shaft_speed),
):
    sim = Simulation(p)
    if rate is not None:
        sim.y1[4] = rate
        sim.y0[:] = sim.y1
        sim._eval_at_y1()
        sim.f1[:] = sim.fn
        sim.f0[:] = sim.fn
    n = p.shaft_speed
    out = []
    for tau in (25, 50, 100, 200, 400, 800, 1200):
        s = sim.advance(tau / n)
        out.append(
            f"tau<={tau}: hmin {s.h_min.min() / p.clearance:.3f} F {s.contact_f_z.max():.3g}"
        )
    print(label, "|", "; ".join(out), sim.status)
