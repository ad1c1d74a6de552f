"""Fig. 8: linear stability of the flat face's tilt at zero relative tilt, both readings of Eq. 15.

    .venv/bin/python bench/flat_face_stability.py [--gaps 0.5,1,1.5,2,3]

Everything is taken from the numpy model (core/model.py) by central differences at zero relative
tilt, zero rates and a uniform gap h = C0 + u_z (flat face, set 1, parameter hydrostatic_model
narrow_seal or tilt_free):

* the hydrostatic tilt stiffness k_h = -d M_xi / d a at shaft speed 0 (then the hydrodynamic
  pressure of Eq. 18 vanishes), a the relative tilt about xi; k_h < 0 is destabilising
  (Eq. 1: I gamma'' = K_s (gamma_st - gamma) + M_xi - D_s gamma'), against the narrow-seal
  closed form k_h = -pi/4 dP (r_o - r_i)^2 r_m^2 / h (first order of the regular form of Eq. 15
  in the tilt, r^2 ~ r_m^2 across the narrow dam);
* the film's tilt damping D_f = -d M_xi / d a' and cross-coupled stiffness K_c = d M_eta / d a at
  the shaft speed (Eq. 18; K_c = D_f n / 2 in the narrow-seal wedge term);
* the eigenvalues of the linear tilt dynamics in the relative tilt w = (a, b):
  I w'' + D_s w' + K_s w = (d M / d w) w + (d M / d w') w': the half-frequency whirl's frequency
  (shaft orders) and growth rate, as an e-folding time in tau = n t. The one-line estimate
  sigma ~ (-k_h - K_s + I n^2 / 4) / (D_s + D_f) is printed alongside.

The axial motion decouples from the tilt at zero tilt (the flat face is symmetric), so it is left
out. Grid: 64 theta lines, 16 radial nodes (the film integrands are smooth at zero tilt).
"""

from __future__ import annotations

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from seal_sim_pkg.core import model
from seal_sim_pkg.core.params import HYDROSTATIC_MODELS, SealParameters, preset_path


def flat_face(hydrostatic_model: str) -> SealParameters:
    """Set 1 with beta = 0 in the given reading of Eq. 15, on a fine film grid."""
    return SealParameters.from_file(
        preset_path("set1_flat_face"),
        {
            "hydrostatic_model": hydrostatic_model,
            "fidelity": "custom",
            "n_theta": 64,
            "n_radial": 16,
            "n_radial_contact": 8,
        },
    )


def state(p: SealParameters, u_z: float, n: float, dw: np.ndarray) -> np.ndarray:
    """State at shaft angle 0 with relative tilt (a, b) and rates (a', b') = dw, speed n."""
    y = model.initial_state(p)
    y[6] = 0.0
    y[7] = n
    y[2] = u_z
    # a = gamma_xi - gamma_r cos psi, b = gamma_eta - gamma_r sin psi; at psi = 0:
    # a' = gamma_xi', b' = gamma_eta' - gamma_r n
    y[0] = p.rotor_runout + dw[0]
    y[1] = dw[1]
    y[3] = dw[2]
    y[4] = p.rotor_runout * n + dw[3]
    y[5] = 0.0
    return y


def moment_jacobian(setup: model.ModelSetup, u_z: float, n: float) -> np.ndarray:
    """d (M_xi, M_eta) / d (a, b, a', b') of the film alone at zero relative tilt (2 x 4).

    Central differences of model.forces, total minus contact (at h = 0.5 C0 asperities touch).
    """
    p = setup.params
    steps = np.array([1e-7, 1e-7, 1e-4, 1e-4])  # rad, rad, rad/s, rad/s
    jac = np.zeros((2, 4))
    for k in range(4):
        e = np.zeros(4)
        e[k] = steps[k]
        tot, con = model.forces(setup, state(p, u_z, n, e))
        plus = tot - con
        tot, con = model.forces(setup, state(p, u_z, n, -e))
        minus = tot - con
        jac[:, k] = (plus[:2] - minus[:2]) / (2.0 * steps[k])
    return jac


def closed_form_tilt_stiffness(p: SealParameters, h: float, exact: bool = False) -> float:
    """k_h = -pi/4 dP (r_o - r_i)^2 r_m^2 / h, the narrow-seal form of Eq. 15 to first order.

    To first order in the tilt the regular form gives dP_s = 3/2 dP s (1 - s) (h_o - h_i) / h on
    each line, h_o - h_i = (r_o - r_i) a sin(theta); M_xi = int int dP_s r^2 sin(theta) dr dtheta
    then needs int s (1 - s) r^2 dr = (r_o - r_i) (r_m^2 / 6 + (r_o - r_i)^2 / 120): with
    r^2 ~ r_m^2 the closed form above, ``exact`` keeps the second term.
    """
    dr = p.outer_radius - p.inner_radius
    r_m = 0.5 * (p.inner_radius + p.outer_radius)
    r2 = r_m**2 + (dr**2 / 20.0 if exact else 0.0)
    return -0.25 * math.pi * (p.outer_pressure - p.inner_pressure) * dr**2 * r2 / h


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gaps", default="0.5,1,1.5,2,3", help="h / C0 at which to linearise")
    args = ap.parse_args()
    gaps = [float(g) for g in args.gaps.split(",")]
    print(
        "| hydrostatic_model | h/C0 | k_h model (N m/rad) | k_h closed form (exact) | "
        "D_f (N m s/rad) | K_c / (D_f n/2) | whirl order | e-folding (tau) | estimate (tau) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for hs in HYDROSTATIC_MODELS:
        p = flat_face(hs)
        setup = model.setup_model(p)
        d = setup.derived
        i_t, k_s, d_s = d.moment_of_inertia, d.angular_stiffness, d.angular_damping
        n = p.shaft_speed
        for g in gaps:
            u_z = (g - 1.0) * p.clearance
            h = g * p.clearance
            k_h = -moment_jacobian(setup, u_z, 0.0)[0, 0] + 0.0  # no "-0.0"
            jm = moment_jacobian(setup, u_z, n)
            d_f = -jm[0, 2]
            k_c = jm[1, 0]
            a = np.zeros((4, 4))
            a[0, 2] = a[1, 3] = 1.0
            a[2:, :2] = (-k_s * np.eye(2) + jm[:, :2]) / i_t
            a[2:, 2:] = (-d_s * np.eye(2) + jm[:, 2:]) / i_t
            ev = np.linalg.eigvals(a)
            lead = ev[np.argmax(ev.real)]
            estimate = (-k_h - k_s + i_t * n**2 / 4.0) / (d_s + d_f)
            if hs == "narrow_seal":
                closed = (
                    f"{closed_form_tilt_stiffness(p, h):.1f} "
                    f"({closed_form_tilt_stiffness(p, h, exact=True):.1f})"
                )
            else:
                closed = "0 (P_s does not depend on h)"
            print(
                f"| {hs} | {g:g} | {k_h:.1f} | {closed} | {d_f:.2f} | "
                f"{k_c / (0.5 * d_f * n):.4f} | {abs(lead.imag) / n:.3f} | "
                f"{n / lead.real if lead.real > 0 else math.inf:.1f} | "
                f"{n / estimate if estimate > 0 else math.inf:.1f} |",
                flush=True,
            )
        print(
            f"({hs}: K_s = {k_s:.2f} N m/rad, D_s = {d_s:.4f} N m s/rad, I_t n^2/4 = "
            f"{i_t * n**2 / 4:.1f} N m/rad)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
