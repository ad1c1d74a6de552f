"""The FMS face seal model in plain numpy: readable next to the paper.

State vector (SI), written in the inertial frame (docs/model.md, "Kinematics"):

====  ===============  ==========================================
index  name            meaning
====  ===============  ==========================================
0      gamma_xi         stator tilt about xi (rad)
1      gamma_eta        stator tilt about eta (rad)
2      u_z              axial stator displacement from the set point (m)
3      gamma_xi_dot     (rad/s)
4      gamma_eta_dot    (rad/s)
5      u_z_dot          (m/s)
6      shaft_angle      rotor angle psi_r = integral of n dt (rad)
7      shaft_speed      n (rad/s); d n/dt = the commanded ramp acceleration
====  ===============  ==========================================

Carrying psi_r and n as states makes the system autonomous, so speed ramps are
exact and the implicit integrator needs no d f/d t term.

Quadrature (see docs/validation.md): periodic rectangle rule in theta on a grid
whose node 0 sits on the line of thinnest film (theta = delta - pi/2, where the
relative tilt vector points at delta), so the contact peak is sampled at the
same place whatever the whirl phase and the grid adds no ripple at N_theta
orders. The grid is graded (:func:`theta_quadrature`): uniform in a variable u,
mapped by tan((theta - theta_0)/2) = epsilon tan(u/2), so the nodes crowd onto
the thinnest line, where contact and the steepest film pressure are, with the
quadrature weights of the mapping; epsilon follows the relative tilt
(:func:`grid_grading`): graded where the tilt makes the band of thin film narrow,
uniform as the tilt vanishes. Gauss-Legendre in r for the fluid film; for
contact, Gauss-Legendre over the part of each radial line where h < h_cut (h is
linear in r), lines that cannot touch skipped. :mod:`seal_sim_pkg.kernels` is the compiled twin of
this module; tests check they agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, overload

import numpy as np

from .contact import ContactTable, contact_table
from .params import HYDROSTATIC_MODELS, Derived, SealParameters, derive

__all__ = [
    "FLUID_GAP_FLOOR_FRACTION",
    "HS_NARROW_SEAL",
    "HS_TILT_FREE",
    "SHEAR_NODES",
    "STATE_NAMES",
    "KernelArrays",
    "ModelConstants",
    "ModelSetup",
    "band_refinement_tilt",
    "film_geometry",
    "film_losses",
    "forces",
    "graded_nodes",
    "grid_grading",
    "initial_state",
    "minimum_film_thickness",
    "pressures",
    "radial_rule",
    "refinable_theta_table",
    "refine_grid",
    "rhs",
    "setup_model",
    "shear_rule",
    "theta_grid",
    "theta_quadrature",
    "theta_table",
]

STATE_NAMES = (
    "gamma_xi",
    "gamma_eta",
    "u_z",
    "gamma_xi_dot",
    "gamma_eta_dot",
    "u_z_dot",
    "shaft_angle",
    "shaft_speed",
)

#: The fluid-film formulas divide by h^2; below this fraction of C0 the gap used
#: for the *fluid* pressure is held at the floor (contact pressure, which is then
#: > 1e9 Pa, still uses the true h). Never reached in the presets.
FLUID_GAP_FLOOR_FRACTION = 1.0e-3


# Indices into the constant vector shared with the compiled kernel.
(
    C_RI,
    C_RO,
    C_C0,
    C_BETA,
    C_PI,
    C_PO,
    C_MU,
    C_IT,
    C_KS,
    C_DS,
    C_M,
    C_KSZ,
    C_DSZ,
    C_FCLS,
    C_GST,
    C_GR,
    C_SIGMA,
    C_HCUT,
    C_TX0,
    C_TDX,
    C_ACCEL,
    C_HFLOOR,
    C_HSMODEL,
    C_TGRADE,
    C_TGAIN,
    C_TQ0,
    C_TQN,
    C_TLEFT,
    C_TREFINE,
    C_RQ0,
    C_RQN,
    C_RQREF,
) = range(32)
N_CONST = 32

#: values of c[C_HSMODEL]: the hydrostatic film of Eq. 15 (parameter ``hydrostatic_model``)
HS_NARROW_SEAL = float(HYDROSTATIC_MODELS.index("narrow_seal"))
HS_TILT_FREE = float(HYDROSTATIC_MODELS.index("tilt_free"))


class _Constant:
    """One named slot of the packed constant vector: a descriptor of :class:`ModelConstants`."""

    def __init__(self, index: int, unit: str) -> None:
        self.index = index
        self.unit = unit
        self.name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, objtype: type | None = None) -> _Constant: ...
    @overload
    def __get__(self, obj: ModelConstants, objtype: type | None = None) -> float: ...
    def __get__(self, obj: ModelConstants | None, objtype: type | None = None) -> float | _Constant:
        if obj is None:
            return self
        return float(obj.array[self.index])

    def __set__(self, obj: ModelConstants, value: float) -> None:
        obj.array[self.index] = value


class ModelConstants:
    """Named access to the packed constant vector ``c`` that the compiled kernels read by index.

    The one way code outside this module and the kernels reads or writes a constant: the
    vector's layout (``C_*``) stays an implementation detail of the model and its twin.
    Writes go into the wrapped array itself (``sim.constants.viscosity = nan`` changes what
    the kernels read from the next step on). SI units, as named.
    """

    inner_radius = _Constant(C_RI, "m")
    outer_radius = _Constant(C_RO, "m")
    clearance = _Constant(C_C0, "m")
    #: the face's coning in force (rad): the preset's, or the thermally coned one
    coning = _Constant(C_BETA, "rad")
    inner_pressure = _Constant(C_PI, "Pa")
    outer_pressure = _Constant(C_PO, "Pa")
    viscosity = _Constant(C_MU, "Pa s")
    moment_of_inertia = _Constant(C_IT, "kg m^2")
    angular_stiffness = _Constant(C_KS, "N m/rad")
    angular_damping = _Constant(C_DS, "N m s/rad")
    stator_mass = _Constant(C_M, "kg")
    axial_stiffness = _Constant(C_KSZ, "N/m")
    axial_damping = _Constant(C_DSZ, "N s/m")
    #: F_cls of Eq. 17 (N)
    closing_force = _Constant(C_FCLS, "N")
    static_misalignment = _Constant(C_GST, "rad")
    rotor_runout = _Constant(C_GR, "rad")
    surface_sigma = _Constant(C_SIGMA, "m")
    #: the gap below which the contact pressure is integrated (m)
    contact_cutoff_gap = _Constant(C_HCUT, "m")
    #: d n / dt of the commanded speed ramp (rad/s^2; 0 at a steady speed)
    shaft_acceleration = _Constant(C_ACCEL, "rad/s^2")
    #: the fluid film's gap floor (m)
    fluid_gap_floor = _Constant(C_HFLOOR, "m")

    def __init__(self, array: np.ndarray) -> None:
        if array.shape != (N_CONST,):
            raise ValueError(f"a constant vector has {N_CONST} entries, not {array.shape}")
        self.array = array

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The named constants, in the vector's order."""
        slots = [v for v in vars(cls).values() if isinstance(v, _Constant)]
        return tuple(v.name for v in sorted(slots, key=lambda v: v.index))


class KernelArrays(NamedTuple):
    """The per-run arrays every compiled kernel reads, bundled (one argument, not six).

    A namedtuple of arrays: numba passes it as the arrays themselves (no allocation, no
    reference counting in the kernels compiled without NRT), and its fields are the kernels'
    names: ``c`` the packed constant vector (``C_*``; written through :class:`ModelConstants`),
    ``coeffs`` the contact table (:attr:`ModelSetup.table_coeffs`), ``fq`` the film's radial
    rule (:func:`fluid_quadrature`), ``cx``, ``cw`` the contact's Gauss-Legendre rule on
    [0, 1], ``tq`` the circumferential table (:func:`theta_table`).
    """

    c: np.ndarray
    coeffs: np.ndarray
    fq: np.ndarray
    cx: np.ndarray
    cw: np.ndarray
    tq: np.ndarray


@dataclass(frozen=True)
class ModelSetup:
    """Everything the right-hand side needs, computed once per parameter set."""

    params: SealParameters
    derived: Derived
    table: ContactTable
    const: np.ndarray  # float64[N_CONST]
    table_coeffs: np.ndarray  # (n, 8): per interval, cubic of P_c then of log P_c (kernel layout)
    fluid_nodes: np.ndarray  # the radial rule's nodes on [0, 1] (radial_rule)
    fluid_weights: np.ndarray
    contact_nodes: np.ndarray
    contact_weights: np.ndarray
    n_theta: int
    rtol: float
    atol: float
    fluid_table: (
        np.ndarray
    )  # (6, n_radial): the compiled kernel's radial rule, see fluid_quadrature
    #: (3, n_theta): cos and sin of the node offsets from the thinnest line and their weights,
    #: see theta_quadrature
    theta_table: np.ndarray
    #: the radial rule once the grid has refined (``n_radial_refined``; empty: no change);
    #: its columns of ``fluid_table`` follow those of the first rule
    refined_fluid_nodes: np.ndarray
    refined_fluid_weights: np.ndarray

    def fluid_rule(self, const: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The film's radial rule (nodes, weights on [0, 1]) in force with ``const``."""
        c = self.const if const is None else const
        if c[C_RQ0] > 0.0:
            return self.refined_fluid_nodes, self.refined_fluid_weights
        return self.fluid_nodes, self.fluid_weights

    def kernel_arrays(self, const: np.ndarray | None = None) -> KernelArrays:
        """The kernels' bundle of this setup, with ``const`` (default: the setup's own)."""
        return KernelArrays(
            self.const if const is None else const,
            self.table_coeffs,
            self.fluid_table,
            self.contact_nodes,
            self.contact_weights,
            self.theta_table,
        )


def _gauss_01(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(int(n))
    return 0.5 * (x + 1.0), 0.5 * w


def radial_rule(n_radial: int, grading: float) -> tuple[np.ndarray, np.ndarray]:
    """The film's radial rule on [0, 1]: nodes s_q and weights (``radial_grading`` a).

    Gauss-Legendre nodes x_q, w_q on [-1, 1] mapped by s = 1/2 + tanh(a x) / (2 tanh a) with
    the weights of the mapping, w_q a sech^2(a x_q) / (2 tanh a): denser towards both radii
    (the spacing at the ends a / (tanh a cosh^2 a) times Gauss-Legendre's, e.g. 0.30 at a =
    1.5), where the thin end of a tilted radial line lies and where the film's pressure, in a
    layer about h_min / |h_o - h_i| of the dam wide, varies steeply; the end of a line is not
    known before the run and changes along it, so both are graded. The weights are scaled to
    sum to 1 (the mapped rule alone integrates a constant to 1e-5 at a = 1.5 with 8 nodes).
    a = 0 is Gauss-Legendre.
    """
    x, w = np.polynomial.legendre.leggauss(int(n_radial))
    a = float(grading)
    if a == 0.0:
        return 0.5 * (x + 1.0), 0.5 * w
    t = math.tanh(a)
    s = 0.5 + np.tanh(a * x) / (2.0 * t)
    ws = w * a / (np.cosh(a * x) ** 2 * (2.0 * t))
    return s, ws / ws.sum()  # the mapped rule integrates a constant exactly, as Gauss-Legendre


#: rows of the fluid quadrature table ``fq`` (6 x N_r), see :func:`fluid_quadrature`
FQ_W, FQ_R, FQ_RMRI, FQ_1MS, FQ_DAM, FQ_R2 = range(6)
#: rows of the circumferential table ``tq`` (3 x N_theta): cos^2(u_j/2), sin^2(u_j/2) and
#: sin(u_j/2) cos(u_j/2) of the uniform nodes u_j = 2 pi j / N_theta (see theta_quadrature)
TQ_C2, TQ_S2, TQ_SC = range(3)


def grid_grading(c: np.ndarray, g: float) -> float:
    """The grading epsilon of the circumferential grid at relative tilt magnitude ``g`` (rad).

    epsilon = [eps_min^4 + (1 + r_o g / (lambda sigma))^-2]^(1/4) / (1 + eps_min^4)^(1/4):
    eps_min (``theta_grading``) once the tilt has made the band of thinnest film narrow, i.e. for
    r_o g >> lambda sigma, and towards the uniform grid (epsilon = 1) as the tilt vanishes, where
    the film is nearly axisymmetric and the contact patch wide; smooth in g. lambda =
    ``theta_grading_tilt``; c[C_TGAIN] = r_o / (lambda sigma), 0 for a fixed grading eps_min.
    (The patch of contact is about sqrt(sigma / (r_o g)) wide in angle, so lambda = 4 puts about
    1.4 nodes across it at every tilt; docs/validation.md, "Convergence".)
    """
    e0 = c[C_TGRADE]
    gain = c[C_TGAIN]
    if gain == 0.0:
        return float(e0)
    e4 = e0**4
    return float(((e4 + (1.0 + gain * g) ** -2) / (1.0 + e4)) ** 0.25)


def band_refinement_tilt(
    sigma_m: float, r_o_m: float, eps_min: float, n_theta: int, refinements: int
) -> float:
    """The relative tilt (rad) beyond which the graded grid no longer resolves the contact band.

    Near the line of thinnest film the gap grows as h = h_min + r_o g (1 - cos phi), about
    h_min + r_o g phi^2 / 2 (Eq. 12 at the outer radius), so the asperities (Eq. 20's
    contact, sigma the combined roughness) touch over a band about
    w = sqrt(sigma / (r_o g)) wide in angle. Once the grading has reached eps_min, the grid's
    finest spacing is eps_min 2 pi / N_theta; the band is narrower than that spacing from
    g* = sigma / (r_o (eps_min 2 pi / N_theta)^2) on. There the rule refines itself
    (``theta_refinements``): N_theta doubles and eps_min halves, so the spacing opposite the
    thinnest line, 2 pi / (eps_min N_theta), where the film is smooth, stays what it was,
    and the finest spacing becomes a quarter: the next threshold is 16 g*. Returns +inf
    when no refinement is left (``refinements`` = 0).
    """
    if refinements <= 0:
        return math.inf
    spacing = eps_min * 2.0 * math.pi / n_theta
    return sigma_m / (r_o_m * spacing * spacing)


def refine_grid(c: np.ndarray) -> bool:
    """One refinement of the circumferential grid in ``c`` (see :func:`band_refinement_tilt`).

    Moves to the next grid of the table (:func:`refinable_theta_table`: the uniform nodes of
    N_theta, 2 N_theta, ... lines side by side), halves eps_min and moves the threshold to 16
    times the tilt; the last refinement sets it to +inf. Returns whether there was one left.
    At the first refinement the film's radial rule becomes that of ``n_radial_refined`` where
    it is set: the layer at the thin edge of a radial line, about h_min / (g (r_o - r_i)) of
    the dam wide, narrows with the tilt as the band does (docs/validation.md, "Why 8 radial
    nodes were not enough"). The compiled twin is inlined in :func:`kernels.advance`.
    """
    if c[C_TLEFT] <= 0.0:
        return False
    c[C_TQ0] += c[C_TQN]
    c[C_TQN] *= 2.0
    c[C_TLEFT] -= 1.0
    c[C_TGRADE] *= 0.5
    c[C_TREFINE] = c[C_TREFINE] * 16.0 if c[C_TLEFT] > 0.0 else math.inf
    if c[C_RQREF] > 0.0:  # the radial rule of the refined grid, from the first refinement on
        c[C_RQ0] = c[C_RQN]
        c[C_RQN] = c[C_RQREF]
        c[C_RQREF] = 0.0
    return True


def theta_quadrature(n_theta: int, grading: float) -> tuple[np.ndarray, np.ndarray]:
    """Graded circumferential rule: node offsets phi_j from the line of thinnest film, weights.

    The periodic rectangle rule in u_j = 2 pi j / N_theta, mapped by
    tan(phi / 2) = epsilon tan(u / 2) (epsilon = ``grading``; Boyd's map for periodic functions
    with a peak, a Moebius map of the circle): phi_j = 2 atan2(epsilon sin(u_j/2), cos(u_j/2)),
    with the weights of the mapping, w_j = (2 pi / N_theta) d phi / d u
    = (2 pi / N_theta) epsilon / (cos^2(u_j/2) + epsilon^2 sin^2(u_j/2)), scaled by
    (1 - r) / (1 + r), r = (-q)^N_theta, q = (1 - epsilon) / (1 + epsilon), so that they sum to
    2 pi exactly (d phi / d u is the Poisson kernel 1 + 2 sum (-q)^k cos k u, which the rule
    sums to (1 + r) / (1 - r)). Node spacing is epsilon times the uniform one at the thinnest
    line and 1/epsilon times it opposite; epsilon = 1 is the uniform grid.
    """
    n = int(n_theta)
    u = 2.0 * math.pi * np.arange(n) / n
    half_c, half_s = np.cos(0.5 * u), np.sin(0.5 * u)
    eps = float(grading)
    phi = 2.0 * np.arctan2(eps * half_s, half_c)
    return phi, _theta_weights(half_c**2, half_s**2, eps)


def _theta_weights(c2: np.ndarray, s2: np.ndarray, eps: float) -> np.ndarray:
    n = c2.size
    r = (-(1.0 - eps) / (1.0 + eps)) ** n
    return (2.0 * math.pi / n) * eps / (c2 + eps * eps * s2) * ((1.0 - r) / (1.0 + r))


def theta_table(n_theta: int) -> np.ndarray:
    """The compiled kernel's ``tq``: rows TQ_C2, TQ_S2, TQ_SC of the uniform nodes u_j.

    With them the kernel forms the nodes and weights of :func:`theta_quadrature` for the grading
    of the state (:func:`grid_grading`) without trigonometric functions:
    cos phi = (c^2 - epsilon^2 s^2) / D, sin phi = 2 epsilon s c / D, D = c^2 + epsilon^2 s^2.
    """
    n = int(n_theta)
    u = 2.0 * math.pi * np.arange(n) / n
    half_c, half_s = np.cos(0.5 * u), np.sin(0.5 * u)
    tq = np.empty((3, n))
    tq[TQ_C2] = half_c**2
    tq[TQ_S2] = half_s**2
    tq[TQ_SC] = half_s * half_c
    return tq


def refinable_theta_table(n_theta: int, refinements: int) -> np.ndarray:
    """:func:`theta_table` of n_theta, 2 n_theta, ... 2^refinements n_theta lines, side by side.

    The grid in force is c[C_TQN] columns from c[C_TQ0] (:func:`refine_grid`): each one
    contiguous, as the kernel reads it. Every line of a grid is a line of the next
    (u_2j of 2 N is u_j of N, to the bit: the angles differ by powers of two).
    """
    return np.ascontiguousarray(
        np.hstack([theta_table(n_theta * 2**k) for k in range(int(refinements) + 1)])
    )


def graded_nodes(tq: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cos phi_j, sin phi_j and w_j of the rule of grading ``eps`` from the table ``tq``."""
    d = tq[TQ_C2] + eps * eps * tq[TQ_S2]
    cos_phi = (tq[TQ_C2] - eps * eps * tq[TQ_S2]) / d
    sin_phi = 2.0 * eps * tq[TQ_SC] / d
    return cos_phi, sin_phi, _theta_weights(tq[TQ_C2], tq[TQ_S2], eps)


def fluid_quadrature(nodes: np.ndarray, weights: np.ndarray, r_i: float, r_o: float) -> np.ndarray:
    """The film's radial rule with its per-node constants, once per parameter set.

    Rows: weight x (r_o - r_i), r, r - r_i, 1 - s, (r_o - r)(r - r_i), r^2 for Gauss-Legendre
    nodes s on [0, 1] (r = r_i + (r_o - r_i) s); the circumferential weight of each line
    (:func:`theta_quadrature`) multiplies the line's sums. Precomputed because the kernel
    evaluates them at every node of every line of every right-hand side (7 % of its cost).
    Radii are not run-time controls, so the table stays valid for a whole run.
    """
    s = np.asarray(nodes, dtype=float)
    dr = r_o - r_i
    r = r_i + dr * s
    fq = np.empty((6, s.size))
    fq[FQ_W] = np.asarray(weights, dtype=float) * dr
    fq[FQ_R] = r
    fq[FQ_RMRI] = r - r_i
    fq[FQ_1MS] = 1.0 - s
    fq[FQ_DAM] = (r_o - r) * (r - r_i)
    fq[FQ_R2] = r * r
    return fq


def setup_model(p: SealParameters, derived: Derived | None = None) -> ModelSetup:
    """Precompute the constant vector, quadrature rules and contact table for ``p``."""
    d = derived or derive(p)
    tab = contact_table(p)
    num = p.numerics()
    c = np.zeros(N_CONST)
    c[C_RI], c[C_RO], c[C_C0], c[C_BETA] = p.inner_radius, p.outer_radius, p.clearance, p.coning
    c[C_PI], c[C_PO], c[C_MU] = p.inner_pressure, p.outer_pressure, p.viscosity
    c[C_IT], c[C_KS], c[C_DS] = d.moment_of_inertia, d.angular_stiffness, d.angular_damping
    c[C_M], c[C_KSZ], c[C_DSZ] = p.stator_mass, p.axial_stiffness, p.axial_damping
    c[C_FCLS], c[C_GST], c[C_GR] = d.closing_force, p.static_misalignment, p.rotor_runout
    c[C_SIGMA], c[C_HCUT], c[C_TX0], c[C_TDX] = tab.sigma, tab.h_cut, tab.x0, tab.dx
    c[C_ACCEL] = 0.0
    c[C_HFLOOR] = FLUID_GAP_FLOOR_FRACTION * p.clearance
    c[C_HSMODEL] = float(HYDROSTATIC_MODELS.index(p.hydrostatic_model))
    fx, fw = radial_rule(num["n_radial"], num["radial_grading"])
    cx, cw = _gauss_01(num["n_radial_contact"])
    coeffs = np.ascontiguousarray(np.vstack([tab.p_coeffs, tab.coeffs]).T)
    n_theta = int(num["n_theta"])
    fq = fluid_quadrature(fx, fw, p.inner_radius, p.outer_radius)
    # the radial rule once the grid has refined: its columns after those of n_radial
    n_refined = int(num["n_radial_refined"]) if int(num["theta_refinements"]) > 0 else 0
    if n_refined == int(num["n_radial"]):
        n_refined = 0  # the same rule: nothing to switch
    rx = rw = np.empty(0)
    if n_refined:
        rx, rw = radial_rule(n_refined, num["radial_grading"])
        fq = np.ascontiguousarray(
            np.hstack([fq, fluid_quadrature(rx, rw, p.inner_radius, p.outer_radius)])
        )
    c[C_RQ0], c[C_RQN], c[C_RQREF] = 0.0, float(fx.size), float(n_refined)
    c[C_TGRADE] = float(num["theta_grading"])
    tilt = float(num["theta_grading_tilt"])
    c[C_TGAIN] = p.outer_radius / (tilt * p.surface_sigma) if tilt > 0.0 else 0.0
    refinements = int(num["theta_refinements"])
    tq = refinable_theta_table(n_theta, refinements)
    c[C_TQ0], c[C_TQN], c[C_TLEFT] = 0.0, float(n_theta), float(refinements)
    c[C_TREFINE] = band_refinement_tilt(
        p.surface_sigma, p.outer_radius, c[C_TGRADE], n_theta, refinements
    )
    return ModelSetup(
        p,
        d,
        tab,
        c,
        coeffs,
        fx,
        fw,
        cx,
        cw,
        n_theta,
        float(num["rtol"]),
        float(num["atol"]),
        fq,
        tq,
        rx,
        rw,
    )


def initial_state(p: SealParameters) -> np.ndarray:
    """The paper's initial condition: gamma_xi(0) = gamma_r, all else zero (n = shaft_speed)."""
    y = np.zeros(8)
    y[0] = p.rotor_runout
    y[7] = p.shaft_speed
    return y


def relative_tilt(y: np.ndarray, gamma_r: float) -> tuple[float, float]:
    """Components (a, b) of the relative tilt, Eq. 10.

    a = gamma_xi - gamma_r cos psi_r, b = gamma_eta - gamma_r sin psi_r.
    """
    return y[0] - gamma_r * math.cos(y[6]), y[1] - gamma_r * math.sin(y[6])


def film_geometry(
    c: np.ndarray, y: np.ndarray, r: np.ndarray, theta: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Film thickness and its derivatives, Eqs. 12-14 in inertial-frame form.

    h = C0 + u_z + r (a sin th - b cos th) + beta (r - r_i)
    dh/dth = r (a cos th + b sin th)
    dh/dt = u_z' + r (a' sin th - b' cos th),  a' = gamma_xi' + gamma_r n sin psi_r,
    b' = gamma_eta' - gamma_r n cos psi_r.
    """
    gr, n, psi = c[C_GR], y[7], y[6]
    a = y[0] - gr * math.cos(psi)
    b = y[1] - gr * math.sin(psi)
    ad = y[3] + gr * n * math.sin(psi)
    bd = y[4] - gr * n * math.cos(psi)
    st, ct = np.sin(theta), np.cos(theta)
    h = c[C_C0] + y[2] + r * (a * st - b * ct) + c[C_BETA] * (r - c[C_RI])
    h_theta = r * (a * ct + b * st)
    h_t = y[5] + r * (ad * st - bd * ct)
    return h, h_theta, h_t


def minimum_film_thickness(c: np.ndarray, y: np.ndarray) -> tuple[float, bool]:
    """Exact min over the face of h (m) and whether it lies at the inner radius.

    h is linear in r and sinusoidal in theta:
    h_min = C0 + u_z + min(-r_i g, beta (r_o - r_i) - r_o g),
    g the relative tilt magnitude (docs/model.md).
    """
    a, b = relative_tilt(y, c[C_GR])
    g = math.hypot(a, b)
    inner = -c[C_RI] * g
    outer = c[C_BETA] * (c[C_RO] - c[C_RI]) - c[C_RO] * g
    return c[C_C0] + y[2] + min(inner, outer), inner <= outer


def theta_grid(
    c: np.ndarray, y: np.ndarray, n_theta: int, tq: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Circumferential nodes and weights at state y: node 0 on the line of thinnest film.

    theta_j = theta_0 + phi_j with phi_j, w_j of :func:`theta_quadrature` at the grading of the
    state's relative tilt (:func:`grid_grading`); ``tq``: the setup's table
    (:attr:`ModelSetup.theta_table`, of every grid the refinements can reach: the grid in
    force is its c[C_TQN] columns from c[C_TQ0]), or None for :func:`theta_table` of ``n_theta``.
    """
    a, b = relative_tilt(y, c[C_GR])
    theta0 = math.atan2(b, a) - 0.5 * math.pi
    if tq is None:
        tq = theta_table(n_theta)
    else:
        q0 = int(c[C_TQ0])
        tq = tq[:, q0 : q0 + int(c[C_TQN])]
    cos_phi, sin_phi, w = graded_nodes(tq, grid_grading(c, math.hypot(a, b)))
    return theta0 + np.arctan2(sin_phi, cos_phi), w


def fluid_pressure(
    c: np.ndarray,
    h: np.ndarray,
    h_i: np.ndarray,
    h_o: np.ndarray,
    h_m: np.ndarray,
    h_theta: np.ndarray,
    h_t: np.ndarray,
    s: np.ndarray,
    n: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Total fluid pressure with cavitation, Eqs. 15, 18, 19 (Pa).

    P_s: Eq. 15 in the regular form of docs/model.md on each radial line (``narrow_seal``),
    or the linear profile P_o - (P_o - P_i)(1 - s), independent of the gap (``tilt_free``,
    the flat face's limit of Eq. 15 at zero tilt, kept under tilt); P_d: Eq. 18 with h_m
    the gap at the mean radius; cavitation: P_f = max(P_s + P_d, 0) (absolute pressure).
    """
    fl = c[C_HFLOOR]
    h = np.maximum(h, fl)
    h_i = np.maximum(h_i, fl)
    h_o = np.maximum(h_o, fl)
    h_m = np.maximum(h_m, fl)
    ri, ro = c[C_RI], c[C_RO]
    r = ri + (ro - ri) * s
    if c[C_HSMODEL] == HS_TILT_FREE:
        p_s = c[C_PO] - (c[C_PO] - c[C_PI]) * (1.0 - s) * np.ones_like(h)
    else:
        p_s = c[C_PO] - (c[C_PO] - c[C_PI]) * (1.0 - s) * h_i**2 * (h_o + h) / (h**2 * (h_o + h_i))
    p_d = -3.0 * c[C_MU] * (n * h_theta + 2.0 * h_t) * (ro - r) * (r - ri) / (h_m * h**2)
    return np.maximum(p_s + p_d, 0.0), p_s, p_d


def pressures(
    setup: ModelSetup, y: np.ndarray, theta: np.ndarray | None = None, s: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Fluid and contact pressure fields on a (theta, s) grid, for plots (Fig. 6).

    Returns theta, r, P_f, P_c with P_f, P_c of shape (len(theta), len(s)).
    """
    c = setup.const
    if theta is None:
        theta = theta_grid(c, y, setup.n_theta, setup.theta_table)[0]
    theta = np.asarray(theta)
    s = setup.fluid_rule()[0] if s is None else np.asarray(s)
    ri, ro = c[C_RI], c[C_RO]
    r = ri + (ro - ri) * s
    rr = r[None, :]
    th = theta[:, None]
    h, h_th, h_t = film_geometry(c, y, rr, th)
    h_i = film_geometry(c, y, np.array([[ri]]), th)[0]
    h_o = film_geometry(c, y, np.array([[ro]]), th)[0]
    h_m = film_geometry(c, y, np.array([[0.5 * (ri + ro)]]), th)[0]
    p_f, _, _ = fluid_pressure(c, h, h_i, h_o, h_m, h_th, h_t, s[None, :], y[7])
    p_c = setup.table.pressure(h)
    return theta, r, p_f, p_c


def forces(setup: ModelSetup, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Film + contact loads of Eqs. 1-3 and Eq. 27, and the contact part alone.

    Returns (total, contact), each [M_xi, M_eta, F_z] with
    M_xi = int int P r^2 sin th dr dth, M_eta = -int int P r^2 cos th dr dth,
    F_z = int int P r dr dth (N m, N m, N).
    """
    c = setup.const
    ri, ro = c[C_RI], c[C_RO]
    dr = ro - ri
    # graded grid about the thinnest line (theta_grid): nodes theta_0 + phi_j, weights w_j
    theta, w_theta = theta_grid(c, y, setup.n_theta, setup.theta_table)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    fluid_nodes, fluid_weights = setup.fluid_rule()
    s = fluid_nodes[None, :]
    r = ri + dr * s
    h, h_th, h_t = film_geometry(c, y, r, theta[:, None])
    h_i = film_geometry(c, y, np.array([[ri]]), theta[:, None])[0]
    h_o = film_geometry(c, y, np.array([[ro]]), theta[:, None])[0]
    h_m = film_geometry(c, y, np.array([[0.5 * (ri + ro)]]), theta[:, None])[0]
    p_f, _, _ = fluid_pressure(c, h, h_i, h_o, h_m, h_th, h_t, s, y[7])
    w = w_theta[:, None] * dr * fluid_weights[None, :]
    fluid = np.array(
        [np.sum(w * p_f * r**2 * st), -np.sum(w * p_f * r**2 * ct), np.sum(w * p_f * r)]
    )
    # contact: on each line, Gauss-Legendre over the part with h < h_cut
    h_cut = c[C_HCUT]
    hi, ho = h_i[:, 0], h_o[:, 0]
    contact = np.zeros(3)
    for j in np.nonzero(np.minimum(hi, ho) < h_cut)[0]:
        s0, s1 = _contact_interval(hi[j], ho[j], h_cut)
        sc = s0 + (s1 - s0) * setup.contact_nodes
        rc = ri + dr * sc
        hc = hi[j] + (ho[j] - hi[j]) * sc
        pc = setup.table.pressure(hc)
        wc = w_theta[j] * dr * (s1 - s0) * setup.contact_weights
        contact += np.array(
            [
                np.sum(wc * pc * rc**2) * st[j, 0],
                -np.sum(wc * pc * rc**2) * ct[j, 0],
                np.sum(wc * pc * rc),
            ]
        )
    return fluid + contact, contact


def _contact_interval(h_i: float, h_o: float, h_cut: float) -> tuple[float, float]:
    """The part [s0, s1] of a radial line (s in [0, 1]) where the linear gap is below h_cut."""
    dh = h_o - h_i
    if dh == 0.0:
        return 0.0, 1.0
    sc = (h_cut - h_i) / dh
    if dh > 0.0:
        return 0.0, min(1.0, sc)
    return max(0.0, sc), 1.0


def rhs(setup: ModelSetup, y: np.ndarray) -> np.ndarray:
    """Equations of motion, Eqs. 1-3, as a first-order system (see module doc)."""
    c = setup.const
    total, _ = forces(setup, y)
    dy = np.empty(8)
    dy[0:3] = y[3:6]
    dy[3] = (c[C_KS] * c[C_GST] + total[0] - c[C_DS] * y[3] - c[C_KS] * y[0]) / c[C_IT]  # Eq. 1
    dy[4] = (total[1] - c[C_DS] * y[4] - c[C_KS] * y[1]) / c[C_IT]  # Eq. 2
    dy[5] = (total[2] - c[C_FCLS] - c[C_DSZ] * y[5] - c[C_KSZ] * y[2]) / c[C_M]  # Eq. 3
    dy[6] = y[7]
    dy[7] = c[C_ACCEL]
    return dy


#: Gauss-Legendre nodes of the viscous-torque rule on each part of a radial line
#: (:func:`film_losses`): 1/h over a line whose gap varies up to 20-fold (sigma to a few C0)
#: integrates to better than 1e-3 with 8 nodes, exactly for the untilted coned film.
SHEAR_NODES = 8


def shear_rule() -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1] of the viscous-torque rule."""
    return _gauss_01(SHEAR_NODES)


def film_losses(
    setup: ModelSetup, y: np.ndarray, c: np.ndarray | None = None
) -> tuple[float, float, float]:
    """Leakage, viscous torque and the contact's torque integral at state y (docs/model.md).

    Returns (Q, T_v, I_c):

    * Q (m^3/s), the volumetric flow from the outer (high-pressure) reservoir to the inner one
      through the mean radius r_m: Q = int r_m h_m^3 / (12 mu) dP_f/dr dtheta, the radial
      Poiseuille flow of the narrow-seal film (the circumferential Couette flow has no radial
      part; the squeeze flow is in the gradient of P_d). With P_s of Eq. 15 in its regular
      form, h^3 dP_s/dr = K = 2 dP h_i^2 h_o^2 / ((r_o - r_i)(h_i + h_o)) is the same at every
      radius of a line (the narrow-seal solution); for ``tilt_free`` dP_s/dr = dP/(r_o - r_i).
      dP_d/dr follows from Eq. 18 with h_m fixed on the line and dh/dr = beta + the tilt term;
      at r_m the factor (r_o - r)(r - r_i) has zero slope. Cavitation (Eq. 19) is treated as
      the pressure model treats it: where P_s + P_d <= 0 at r_m the pressure is held at zero,
      so its gradient, and the flow, vanish there. For an untilted coned film this is
      Q = pi r_m dP h_i^2 h_o^2 / (3 mu (r_o - r_i)(h_i + h_o)), dP = P_o - P_i.
    * T_v (N m), the viscous torque of Couette shear: int int mu n r / h r r dr dtheta, with h
      held at or above the surface sigma (where the faces touch the asperities carry the load
      and the shear; without the floor 1/h would diverge). Full film, cavitated sectors
      included (the film breaks into streamers there; the narrow-seal model carries no
      film fraction). Untilted: 2 pi mu n int r^3 / h dr.
    * I_c (N m), int int P_c r^2 dr dtheta over the contacting part of each line (Eq. 26): the
      asperity friction torque is f I_c, f the friction coefficient.

    Same circumferential rule as :func:`forces` (graded, node 0 on the thinnest line); ``c``
    defaults to ``setup.const`` (the simulation's run-time constants may differ).
    """
    c = setup.const if c is None else c
    ri, ro = c[C_RI], c[C_RO]
    dr = ro - ri
    rm = 0.5 * (ri + ro)
    mu, n, beta = c[C_MU], y[7], c[C_BETA]
    dp = c[C_PO] - c[C_PI]
    fl = c[C_HFLOOR]
    theta, w_theta = theta_grid(c, y, setup.n_theta, setup.theta_table)
    gr, psi = c[C_GR], y[6]
    a, b = y[0] - gr * math.cos(psi), y[1] - gr * math.sin(psi)
    ad = y[3] + gr * n * math.sin(psi)
    bd = y[4] - gr * n * math.cos(psi)
    st, ct = np.sin(theta), np.cos(theta)
    g = a * st - b * ct  # dh/dr from the tilt on each line
    g_th = a * ct + b * st
    g_t = ad * st - bd * ct
    base = c[C_C0] + y[2]
    h_i = base + ri * g
    h_o = base + beta * dr + ro * g
    h_m = base + 0.5 * beta * dr + rm * g
    hi_f, ho_f, hm_f = np.maximum(h_i, fl), np.maximum(h_o, fl), np.maximum(h_m, fl)
    # hydrostatic part at r_m
    if c[C_HSMODEL] == HS_TILT_FREE:
        p_s = c[C_PO] - 0.5 * dp * np.ones_like(hm_f)
        dps = dp / dr * np.ones_like(hm_f)
    else:
        p_s = c[C_PO] - 0.5 * dp * hi_f**2 * (ho_f + hm_f) / (hm_f**2 * (ho_f + hi_f))
        dps = 2.0 * dp * hi_f**2 * ho_f**2 / (dr * (hi_f + ho_f)) / hm_f**3
    # hydrodynamic part at r_m (Eq. 18): p_d = -3 mu A D / (h_m h^2), A = n h_theta + 2 h_t
    dam = 0.25 * dr * dr
    big_a = n * rm * g_th + 2.0 * (y[5] + rm * g_t)
    big_a_r = n * g_th + 2.0 * g_t
    slope = np.where(h_m > fl, beta + g, 0.0)
    p_d = -3.0 * mu * big_a * dam / hm_f**3
    dpd = -3.0 * mu * dam / hm_f**3 * (big_a_r - 2.0 * big_a * slope / hm_f)
    wet = (p_s + p_d) > 0.0
    leak = float(np.sum(np.where(wet, w_theta * rm * hm_f**3 / (12.0 * mu) * (dps + dpd), 0.0)))
    # viscous torque: Couette shear with h >= sigma, Gauss-Legendre on each side of h = sigma
    vx, vw = shear_rule()
    hv = c[C_SIGMA]
    t_v = 0.0
    for j in range(theta.size):
        for s0, s1, clip in _shear_parts(h_i[j], h_o[j], hv):
            s = s0 + (s1 - s0) * vx
            r = ri + dr * s
            h = hv if clip else h_i[j] + (h_o[j] - h_i[j]) * s
            t_v += w_theta[j] * dr * (s1 - s0) * float(np.sum(vw * r**3 / h))
    t_v *= mu * n
    # the contact's torque integral on the part of each line below h_cut (as forces does)
    i_c = 0.0
    for jc in np.nonzero(np.minimum(h_i, h_o) < c[C_HCUT])[0]:
        s0, s1 = _contact_interval(h_i[jc], h_o[jc], c[C_HCUT])
        sc = s0 + (s1 - s0) * setup.contact_nodes
        rc = ri + dr * sc
        pc = setup.table.pressure(h_i[jc] + (h_o[jc] - h_i[jc]) * sc)
        i_c += w_theta[jc] * dr * (s1 - s0) * float(np.sum(setup.contact_weights * pc * rc**2))
    return leak, t_v, i_c


def _shear_parts(h_i: float, h_o: float, h_v: float) -> list[tuple[float, float, bool]]:
    """[s0, s1] parts of a line with h above (False) and at or below (True) the floor h_v."""
    if h_i == h_o:
        return [(0.0, 1.0, h_i <= h_v)]
    sc = (h_v - h_i) / (h_o - h_i)
    if not 0.0 < sc < 1.0:
        return [(0.0, 1.0, min(h_i, h_o) <= h_v and max(h_i, h_o) <= h_v)]
    return [(0.0, sc, h_i < h_o), (sc, 1.0, h_i > h_o)]
