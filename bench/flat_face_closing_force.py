"""Fig. 8 candidate cause (3): how sensitive is the flat face to its closing force?

    .venv/bin/python bench/flat_face_closing_force.py

The model notes (docs/model.md) give the flat face its own balance radius
(r_b = 0.035345 m, F_cls = 680.68 N), which is what seal_rig uses. For comparison this runs
the flat face with the closing force of the coned design's balance radius (F_cls = 720.5 N;
support stiffness and damping left at the flat face's own values). Reference fidelity;
minimum film thickness range (/C0) and peak contact force up to several tau.
"""

import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from seal_sim_pkg.core.model import ModelConstants
from seal_sim_pkg.core.params import SealParameters, derive, preset_path
from seal_sim_pkg.core.simulation import Simulation

pf = SealParameters.from_file(preset_path("set1_flat_face"), {"fidelity": "reference"})
pc = SealParameters.from_file(preset_path("set1_light_contact"))
df, dc = derive(pf), derive(pc)
print(
    "r_b flat",
    df.balance_radius,
    "r_b coned",
    dc.balance_radius,
    "F_cls flat",
    df.closing_force,
    "F_cls coned",
    dc.closing_force,
)
rb2 = dc.balance_radius**2
fcls = pf.spring_force + math.pi * (
    pf.outer_pressure * (pf.outer_radius**2 - rb2) + pf.inner_pressure * (rb2 - pf.inner_radius**2)
)
print("F_cls for flat with the coned design r_b:", fcls)
for label, F in (("own r_b", None), ("coned design r_b", fcls)):
    sim = Simulation(pf)
    if F is not None:
        sim.constants.closing_force = F
        ModelConstants(sim.setup.const).closing_force = F
        sim._eval_at_y1()
        sim.f1[:] = sim.fn
        sim.f0[:] = sim.fn
    n = pf.shaft_speed
    out = []
    for tau in (50, 200, 400, 850, 1200, 2000):
        s = sim.advance(tau / n)
        if len(s) == 0:
            break
        out.append(
            f"tau<={tau}: hmin {s.h_min.min() / pf.clearance:.3f}.."
            f"{s.h_min.max() / pf.clearance:.2f} F {s.contact_f_z.max():.3g}"
        )
    print(label, "|", "; ".join(out), sim.status)
