"""Linear theory of the FMS seal: steady forced response and stability threshold (Fig. 4).

Green & Etsion's steady-state analysis of the flexibly mounted stator, on this package's own
model: the equations of motion (Eqs. 1-3) with the film and contact loads of Eqs. 12-27,
linearised about the seal's static equilibrium without run-out, then forced by the rotor's
run-out.

Derivation (state x = (gamma_xi, gamma_eta, u_z, gamma_xi', gamma_eta', u_z'), SI units):

1. **Equilibrium.** Without run-out (gamma_r = 0) the film depends on the stator's tilt and
   axial position only (Eq. 12 with gamma_r = 0), and the system is autonomous and independent
   of the shaft angle. Its static equilibrium x0 solves Eqs. 1-3 with zero rates,
   K_s (gamma_st - gamma_xi) + M_xi = 0, -K_s gamma_eta + M_eta = 0, F_z - F_cls - K_sz u_z = 0,
   by Newton's method on the compiled right-hand side and its analytic Jacobian
   (:func:`seal_sim_pkg.core.kernels.eval_rhs`). The static misalignment gamma_st tilts the
   stator; the film's tilt stiffness makes it follow the (aligned) rotor, leaving a small static
   relative tilt; the hydrodynamic term n dh/dtheta of Eq. 18 turns it slightly out of plane.
2. **Linear system.** About x0, x' = A (x - x0) with A = d f / d x, the 6 x 6 upper block of the
   model's Jacobian. A = S + Phi: S the support (identity rates, -K_s/I_t, -D_s/I_t,
   -K_sz/m, -D_sz/m), Phi the film and contact loads divided by I_t, I_t, m (rows 4-6), a
   function of the relative kinematics (Eqs. 10, 12-14: a = gamma_xi - gamma_r cos psi_r,
   b = gamma_eta - gamma_r sin psi_r and their rates).
3. **Stability.** The free system (no run-out) is stable when every eigenvalue of A
   (``scipy.linalg.eigvals``) has a negative real part. The hydrodynamic term of Eq. 18,
   n dh/dtheta + 2 dh/dt, is a squeeze of the relative tilt seen from a frame turning at n/2:
   its damping vanishes for a whirl at half the shaft speed, and the tilt mode loses its
   damping as the speed rises. The threshold is the speed at which the largest real part
   crosses zero (:func:`stability_threshold`); the whirl ratio Im(lambda)/n there is near 1/2,
   the half-frequency whirl of the paper's Fig. 5(b).
4. **Forced response to run-out.** The rotor's tilt vector gamma_r (cos nt, sin nt) enters the
   loads only through the relative kinematics, so it forces the linear system by
   -Phi x_r(t), x_r = Re(X_r e^{i n t}), X_r = gamma_r (1, -i, 0, i n, n, 0). The steady
   response x = x0 + Re(X e^{i n t}) has (i n I - A) X = -Phi X_r. The relative tilt (Eq. 10) is
   z* = a + i b = z0 + F e^{i n t} + B e^{-i n t}, z0 the static part, F = (R_xi + i R_eta)/2 the
   forward (synchronous) whirl, B = (conj R_xi + i conj R_eta)/2 the backward part, R the tilt
   components of X - X_r; its magnitude gamma* (Eq. 11) over a revolution gives the min, max and
   mean, and the minimum film thickness follows from docs/model.md,
   h_min = C0 + u_z + min(-r_i gamma*, beta (r_o - r_i) - r_o gamma*).
   Green & Etsion's result is recovered: the stator tracks the run-out with a relative tilt
   |F| / gamma_r that depends on the shaft speed against the tilt mode's natural frequency
   omega_n = sqrt((K_s + K_f) / I_t), K_f the film's direct tilt stiffness; the free seal's
   threshold sits at twice it, n = 2 omega_n (step 3).

Validity: the film is linear in the relative tilt only while r_o gamma* is small against the
gap, i.e. where the film is thick (h_min well above C0 / 2); contact and cavitation are
switched on and off along the orbit in the nonlinear runs. docs/sweeps.md compares this theory
with the nonlinear runs of a map and names where they part ways.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg, optimize

from . import kernels
from .model import ModelConstants, ModelSetup, setup_model
from .params import SealParameters

__all__ = [
    "CONTACT_ONSET_H_OVER_SIGMA",
    "ForcedResponse",
    "LinearChart",
    "LinearModel",
    "Linearizer",
    "chart",
    "forced_response",
    "linearise",
    "stability_threshold",
]

#: Film thickness (in sigma) below which the linear theory counts contact as begun: the paper's
#: contact indicator, "contact results primarily when the minimum film thickness is reduced
#: below 4 sigma" (Fig. 8a).
CONTACT_ONSET_H_OVER_SIGMA = 4.0
#: Newton iterations and tolerance (on the scaled correction) of the static equilibrium
_NEWTON_ITERATIONS = 50
_NEWTON_TOLERANCE = 1.0e-12
#: phases per revolution at which the forced response's magnitude is evaluated
_PHASES = 720


@dataclass(frozen=True)
class LinearModel:
    """The seal linearised about its static equilibrium at one shaft speed (no run-out).

    ``equilibrium``: x0 = (gamma_xi, gamma_eta, u_z, 0, 0, 0) (rad, rad, m);
    ``a``: the 6 x 6 state matrix; ``film``: its load part Phi (rows 3-5 nonzero);
    ``eigenvalues``: of ``a`` (1/s), largest real part first.
    """

    shaft_speed: float
    equilibrium: np.ndarray
    a: np.ndarray
    film: np.ndarray
    eigenvalues: np.ndarray

    @property
    def growth_rate(self) -> float:
        """Largest real part of the eigenvalues (1/s); positive: the free seal is unstable."""
        return float(self.eigenvalues[0].real)

    @property
    def stable(self) -> bool:
        """Whether every eigenvalue has a negative real part."""
        return self.growth_rate < 0.0

    @property
    def whirl_ratio(self) -> float:
        """|Im| / n of the least damped eigenvalue: the whirl frequency in shaft orders."""
        return abs(float(self.eigenvalues[0].imag)) / self.shaft_speed


@dataclass(frozen=True)
class ForcedResponse:
    """Steady response of the linear model to rotor run-out (derivation step 4).

    Relative tilt z* = a + i b = ``static`` + ``forward`` e^{i n t} + ``backward`` e^{-i n t}
    (rad); its magnitude gamma* over one revolution (min, max, mean, rad); the minimum film
    thickness over the face and the revolution (m).
    """

    shaft_speed: float
    rotor_runout: float
    static: complex
    forward: complex
    backward: complex
    relative_tilt_min: float
    relative_tilt_max: float
    relative_tilt_mean: float
    h_min: float

    @property
    def synchronous(self) -> float:
        """|forward|: the synchronous relative tilt amplitude (rad)."""
        return abs(self.forward)


class Linearizer:
    """The linear theory of one parameter set at any shaft speed (one model setup, reused).

    ``model(n)``: the linear model at speed n (steps 1-3); ``response(n, gamma_r)``: its steady
    forced response to run-out gamma_r (step 4). The parameters' own speed and run-out are not
    used; everything else (misalignment, coning, pressures, support) is.
    """

    def __init__(self, p: SealParameters) -> None:
        self.p = p
        self.setup: ModelSetup = setup_model(p)
        self.const = self.setup.const.copy()
        constants = ModelConstants(self.const)
        constants.rotor_runout = 0.0
        constants.static_misalignment = p.static_misalignment
        self._arrays = self.setup.kernel_arrays(self.const)
        d = self.setup.derived
        it, m = d.moment_of_inertia, p.stator_mass
        s = np.zeros((6, 6))
        s[0, 3] = s[1, 4] = s[2, 5] = 1.0
        s[3, 0] = s[4, 1] = -d.angular_stiffness / it
        s[3, 3] = s[4, 4] = -d.angular_damping / it
        s[5, 2] = -p.axial_stiffness / m
        s[5, 5] = -p.axial_damping / m
        self.support = s

    def rhs(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The model's right-hand side and Jacobian at y, without run-out."""
        f, j, _, _ = kernels.eval_rhs(self._arrays, y, True)
        return np.asarray(f), np.asarray(j)

    def equilibrium(self, n: float) -> np.ndarray:
        """Static equilibrium (Eqs. 1-3, zero rates, no run-out) by Newton's method."""
        p = self.p
        y = np.zeros(8)
        y[7] = n
        scale = np.array([p.clearance / p.outer_radius] * 2 + [p.clearance])
        for _ in range(_NEWTON_ITERATIONS):
            f, j = self.rhs(y)
            dx = np.linalg.solve(j[3:6, 0:3], -f[3:6])
            # damped: a step never tilts or moves the face by more than a tenth of C0
            worst = float(np.max(np.abs(dx) / scale))
            if worst > 0.1:
                dx *= 0.1 / worst
            y[0:3] += dx
            if worst < _NEWTON_TOLERANCE:
                return y
        raise ArithmeticError(
            f"no static equilibrium found at shaft_speed = {n:g} rad/s (Newton did not converge)"
        )

    def model(self, n: float) -> LinearModel:
        """The linear model about the static equilibrium at shaft speed ``n`` (rad/s)."""
        y = self.equilibrium(n)
        _, j = self.rhs(y)
        a = j[:6, :6].copy()
        lam = np.asarray(linalg.eigvals(a), dtype=complex)
        lam = lam[np.argsort(-np.real(lam))]
        return LinearModel(float(n), y[:6].copy(), a, a - self.support, lam)

    def response(self, model: LinearModel, gamma_r: float) -> ForcedResponse:
        """The steady response of ``model`` to a rotor run-out ``gamma_r`` (rad)."""
        return _response(self.p, model, gamma_r)


def linearise(p: SealParameters, shaft_speed: float | None = None) -> LinearModel:
    """The linear model of ``p`` at ``shaft_speed`` (default ``p.shaft_speed``), steps 1-3."""
    return Linearizer(p).model(p.shaft_speed if shaft_speed is None else float(shaft_speed))


def _response(p: SealParameters, lm: LinearModel, gamma_r: float) -> ForcedResponse:
    n = lm.shaft_speed
    x_r = gamma_r * np.array([1.0, -1j, 0.0, 1j * n, n, 0.0])
    x = np.linalg.solve(1j * n * np.eye(6) - lm.a, -lm.film @ x_r)
    r_xi, r_eta = x[0] - x_r[0], x[1] - x_r[1]
    fwd = 0.5 * (r_xi + 1j * r_eta)
    bwd = 0.5 * (np.conj(r_xi) + 1j * np.conj(r_eta))
    z0 = complex(lm.equilibrium[0], lm.equilibrium[1])
    phi = 2.0 * math.pi * np.arange(_PHASES) / _PHASES
    e = np.exp(1j * phi)
    g = np.abs(z0 + fwd * e + bwd / e)
    u_z = lm.equilibrium[2] + np.real(x[2] * e)
    dam = p.outer_radius - p.inner_radius
    h = p.clearance + u_z + np.minimum(-p.inner_radius * g, p.coning * dam - p.outer_radius * g)
    return ForcedResponse(
        n,
        gamma_r,
        z0,
        complex(fwd),
        complex(bwd),
        float(g.min()),
        float(g.max()),
        float(g.mean()),
        float(h.min()),
    )


def forced_response(
    p: SealParameters, shaft_speed: float | None = None, rotor_runout: float | None = None
) -> ForcedResponse:
    """Steady linear response of ``p`` to its run-out (default the parameters' own), step 4."""
    lm = linearise(p, shaft_speed)
    return _response(p, lm, p.rotor_runout if rotor_runout is None else float(rotor_runout))


def stability_threshold(
    p: SealParameters, speeds: np.ndarray | None = None, models: list[LinearModel] | None = None
) -> list[float]:
    """Shaft speeds (rad/s) at which the largest real part of the eigenvalues crosses zero.

    Scanned on ``speeds`` (default 100 to 20000 rad/s, 200 points) and refined by Brent's method
    between the scan points that bracket a crossing. Empty when the stability does not change
    over the range (see :attr:`LinearModel.stable` at either end).
    """
    lin = Linearizer(p)
    if speeds is None:
        speeds = np.geomspace(100.0, 2.0e4, 200)
    speeds = np.asarray(speeds, dtype=float)
    growth = np.array(
        [m.growth_rate for m in models] if models else [lin.model(n).growth_rate for n in speeds]
    )
    out = []
    for k in np.nonzero(np.sign(growth[:-1]) != np.sign(growth[1:]))[0]:
        out.append(
            float(optimize.brentq(lambda n: lin.model(n).growth_rate, speeds[k], speeds[k + 1]))
        )
    return out


@dataclass(frozen=True)
class LinearChart:
    """The linear theory over a speed x run-out grid (the sweep's map, the paper's Fig. 4).

    Arrays are indexed [speed, run-out]: relative tilt gamma* max, synchronous part |F|, minimum
    film thickness (m); per speed: growth rate (1/s) and whirl ratio of the least damped mode.
    ``thresholds``: the stability thresholds (rad/s); ``contact_runout``: per speed, the run-out
    at which the linear h_min falls to :data:`CONTACT_ONSET_H_OVER_SIGMA` sigma (NaN if not in
    the run-out range; 0 if already below at the smallest run-out).
    """

    speeds: np.ndarray
    runouts: np.ndarray
    relative_tilt_max: np.ndarray
    synchronous: np.ndarray
    h_min: np.ndarray
    growth_rate: np.ndarray
    whirl_ratio: np.ndarray
    thresholds: list[float]
    contact_runout: np.ndarray
    sigma: float
    clearance: float


def chart(p: SealParameters, speeds: np.ndarray, runouts: np.ndarray) -> LinearChart:
    """The linear theory of ``p`` (its misalignment, coning, pressures), speed x run-out grid."""
    lin = Linearizer(p)
    speeds = np.asarray(speeds, dtype=float)
    runouts = np.asarray(runouts, dtype=float)
    models = [lin.model(n) for n in speeds]
    shape = (speeds.size, runouts.size)
    g_max, sync, h = np.empty(shape), np.empty(shape), np.empty(shape)
    contact = np.full(speeds.size, np.nan)
    limit = CONTACT_ONSET_H_OVER_SIGMA * p.surface_sigma
    for i, lm in enumerate(models):
        for k, gr in enumerate(runouts):
            r = _response(p, lm, float(gr))
            g_max[i, k], sync[i, k], h[i, k] = r.relative_tilt_max, r.synchronous, r.h_min
        below = np.nonzero(h[i] < limit)[0]
        if below.size and below[0] == 0:
            contact[i] = 0.0
        elif below.size:
            k = int(below[0])
            contact[i] = optimize.brentq(
                lambda gr, lm=lm: _response(p, lm, gr).h_min - limit, runouts[k - 1], runouts[k]
            )
    return LinearChart(
        speeds,
        runouts,
        g_max,
        sync,
        h,
        np.array([m.growth_rate for m in models]),
        np.array([m.whirl_ratio for m in models]),
        stability_threshold(p, speeds, models),
        contact,
        p.surface_sigma,
        p.clearance,
    )
