"""Jackson-Green elastoplastic rough-surface contact (Eqs. 20-26).

The average asperity contact pressure P_c depends on the local film thickness h
only, so it is computed once per parameter set: Eq. 26 is integrated on a uniform
grid of h/sigma by a fixed composite Gauss-Legendre rule over the asperity
interference, shared by every node of the grid and evaluated for the whole table
in one numpy pass (:func:`log_contact_pressure`; the integrand is smooth once the
Hertz part is written in sqrt(omega) and the plastic part in log(omega), and the
rule agrees with adaptive quadrature, :func:`contact_pressure_quad`, to about
1e-13). log P_c and P_c are interpolated by not-a-knot cubic splines
(:func:`not_a_knot_spline`, scipy's ``CubicSpline`` layout). The interpolation error is
measured against the quadrature at the midpoints of the grid and stored as
:attr:`ContactTable.max_relative_error`, the quadrature's own error (the rule
against one of lower order) as :attr:`ContactTable.quadrature_error` (the paper's
exponential fit is replaced because the Gaussian tail makes log P_c bend down,
see docs/model.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .params import Derived, SealParameters, derive

__all__ = [
    "ContactTable",
    "asperity_force",
    "contact_pressure_quad",
    "contact_table",
    "log_contact_pressure",
    "not_a_knot_spline",
]

#: Contact pressure below which contact is treated as absent (Pa); ~1e-8 of the sealed pressure.
CONTACT_PRESSURE_FLOOR_PA = 1.0e-3
#: Lower end of the table in h/sigma; log P_c is extrapolated linearly below it.
TABLE_LOW_H_OVER_SIGMA = -4.0
TABLE_STEP_H_OVER_SIGMA = 0.02
#: The quadrature of Eq. 26 in the interference omega = z - d, integrated up to
#: max(0, -d) + OMEGA_SPAN_SIGMAS sigma_s (the Gaussian has fallen by exp(-98) there).
OMEGA_SPAN_SIGMAS = 14.0
#: Gauss-Legendre nodes on the Hertz part [0, 1.9 omega_c] in t = sqrt(omega / (1.9 omega_c))
#: (F ~ omega^1.5 is a polynomial in t), and panels x nodes on the plastic part in
#: v = log(omega / (1.9 omega_c)); the lower-order rule of the error estimate.
QUAD_RULE = (16, 16, 12)
QUAD_RULE_CHECK = (12, 12, 10)


def asperity_force(omega: np.ndarray | float, p: SealParameters, d: Derived) -> np.ndarray:
    """Single-asperity contact force F(omega) in N (Eqs. 21-23, Jackson & Green 2005).

    Hertz, F = (4/3) E sqrt(R) omega^1.5, for omega <= 1.9 omega_c; Eq. 22 above
    that, with the hardness of Eq. 23 written as in Jackson & Green (2005):
    H_G = 2.84 S_y [1 - exp(-0.82 (a/R)^-0.7)], a/R = sqrt(omega/R) (omega/(1.9 omega_c))^(B/2).
    """
    omega = np.asarray(omega, dtype=float)
    w = np.maximum(omega, 0.0) / d.critical_interference
    cs = d.c_nu * d.yield_strength
    f_c = (
        (4.0 / 3.0) * (p.asperity_radius / p.elastic_modulus) ** 2 * (0.5 * math.pi * cs) ** 3
    )  # Eq. 21
    hertz = f_c * w**1.5
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a_over_r = np.sqrt(np.maximum(omega, 0.0) / p.asperity_radius) * (w / 1.9) ** (
            d.jg_exponent_b / 2.0
        )
        h_g_over_cs = (2.84 / d.c_nu) * (
            1.0 - np.exp(-0.82 * a_over_r**-0.7)
        )  # Eq. 23 (original form)
        plastic = f_c * (
            np.exp(-0.25 * w ** (5.0 / 12.0)) * w**1.5
            + 4.0 * h_g_over_cs * (1.0 - np.exp(-(w ** (5.0 / 9.0)) / 25.0)) * w
        )  # Eq. 22
    return np.where(w <= 1.9, hertz, plastic)


def _log_contact_pressure_quad(h: float, p: SealParameters, d: Derived) -> float:
    """Log of Eq. 26 at film thickness h (m), by adaptive quadrature.

    P_c = eta * int_d^inf F(z - d) phi(z) dz, with d = h - y_s and phi the Gaussian
    of asperity heights (Eq. 20, standard deviation sigma_s). Written in the
    interference w = z - d with phi(d) factored out so the far tail keeps its
    relative accuracy.
    """
    ss = d.asperity_sigma
    sep = h - d.asperity_offset
    log_phi_d = -0.5 * (sep / ss) ** 2 - math.log(math.sqrt(2.0 * math.pi) * ss)

    def integrand(w: float) -> float:
        return float(asperity_force(w, p, d)) * math.exp(-(2.0 * sep * w + w * w) / (2.0 * ss * ss))

    from scipy import integrate  # tests and checks only: the table uses log_contact_pressure

    upper = max(0.0, -sep) + OMEGA_SPAN_SIGMAS * ss
    pts = sorted({1.9 * d.critical_interference, max(0.0, -sep)} - {0.0})
    pts = [x for x in pts if 0.0 < x < upper]
    val, _ = integrate.quad(
        integrand, 0.0, upper, points=pts or None, limit=400, epsabs=0.0, epsrel=1e-11
    )
    return math.log(p.asperity_density) + log_phi_d + math.log(val)


def contact_pressure_quad(
    h: np.ndarray | float, p: SealParameters, d: Derived | None = None
) -> np.ndarray:
    """Eq. 26 by adaptive quadrature (scipy ``quad``, epsrel 1e-11; Pa): slow, for checks."""
    d = d or derive(p)
    hs = np.atleast_1d(np.asarray(h, dtype=float))
    out = np.array([math.exp(_log_contact_pressure_quad(float(x), p, d)) for x in hs])
    return out.reshape(np.shape(h))


def _gauss_01(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(int(n))
    return 0.5 * (x + 1.0), 0.5 * w


def omega_rule(
    p: SealParameters, d: Derived, h_low: float, rule: tuple[int, int, int] = QUAD_RULE
) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights (m) in the interference omega for Eq. 26 at every h >= ``h_low``.

    Hertz part [0, w1], w1 = 1.9 omega_c: omega = w1 t^2, Gauss-Legendre in t (the Hertz force
    w^1.5 becomes t^3, smooth); plastic part [w1, W]: omega = w1 e^v, composite Gauss-Legendre
    in v on equal panels (F is a sum of powers of omega there, and the Gaussian's scale
    ranges from sigma^2 / d near w1 to sigma around omega = -d). W = max(0, -d) + 14 sigma_s
    at the lowest h, so one rule serves the whole table.
    """
    n_hertz, panels, per_panel = rule
    w1 = 1.9 * d.critical_interference
    top = max(0.0, -(h_low - d.asperity_offset)) + OMEGA_SPAN_SIGMAS * d.asperity_sigma
    t, wt = _gauss_01(n_hertz)
    hertz = w1 * t * t
    hertz_w = wt * 2.0 * w1 * t
    xs, ws = _gauss_01(per_panel)
    edges = np.linspace(0.0, math.log(top / w1), panels + 1)
    width = np.diff(edges)[:, None]
    v = (edges[:-1, None] + width * xs[None, :]).ravel()
    plastic = w1 * np.exp(v)
    plastic_w = (width * ws[None, :]).ravel() * plastic
    return np.concatenate([hertz, plastic]), np.concatenate([hertz_w, plastic_w])


def log_contact_pressure(
    h: np.ndarray, p: SealParameters, d: Derived, rule: tuple[int, int, int] = QUAD_RULE
) -> np.ndarray:
    """Natural log of Eq. 26 (Pa) at every film thickness in ``h`` (m), in one numpy pass.

    P_c = eta * int_0^inf F(w) phi(w + d) dw, d = h - y_s, phi the Gaussian of asperity heights
    (Eq. 20, standard deviation sigma_s) with phi(d) factored out, as in
    :func:`contact_pressure_quad`, on the fixed rule of :func:`omega_rule`.
    """
    h = np.asarray(h, dtype=float)
    ss = d.asperity_sigma
    omega, weight = omega_rule(p, d, float(h.min()), rule)
    force = weight * asperity_force(omega, p, d)
    sep = h.ravel() - d.asperity_offset
    log_phi_d = -0.5 * (sep / ss) ** 2 - math.log(math.sqrt(2.0 * math.pi) * ss)
    gauss = np.exp(-(2.0 * sep[:, None] * omega[None, :] + omega[None, :] ** 2) / (2.0 * ss * ss))
    val = math.log(p.asperity_density) + log_phi_d + np.log(gauss @ force)
    return val.reshape(h.shape)


def not_a_knot_spline(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Coefficients (4, n - 1) of the not-a-knot cubic interpolating spline of ``y`` at ``x``.

    The layout of scipy's ``CubicSpline(x, y, bc_type="not-a-knot").c``: ``c[k, i]`` multiplies
    (x - x_i)^(3-k) on interval i. Slopes from the tridiagonal system scipy solves (same rows),
    by the Thomas algorithm; at least 4 points.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = x.size
    if n < 4:
        raise ValueError("not_a_knot_spline needs at least 4 points")
    dx = np.diff(x)
    slope = np.diff(y) / dx
    lower = np.zeros(n)  # A[i, i-1]
    diag = np.zeros(n)
    upper = np.zeros(n)  # A[i, i+1]
    rhs = np.empty(n)
    diag[1:-1] = 2.0 * (dx[:-1] + dx[1:])
    upper[1:-1] = dx[:-1]
    lower[1:-1] = dx[1:]
    rhs[1:-1] = 3.0 * (dx[1:] * slope[:-1] + dx[:-1] * slope[1:])
    d0 = x[2] - x[0]
    diag[0], upper[0] = dx[1], d0
    rhs[0] = ((dx[0] + 2.0 * d0) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / d0
    d1 = x[-1] - x[-3]
    diag[-1], lower[-1] = dx[-2], d1
    rhs[-1] = (dx[-1] ** 2 * slope[-2] + (2.0 * d1 + dx[-1]) * dx[-2] * slope[-1]) / d1
    # Thomas algorithm (the system is diagonally dominant but for the two boundary rows, which
    # a first elimination step handles like any other)
    c_ = np.empty(n)
    d_ = np.empty(n)
    c_[0] = upper[0] / diag[0]
    d_[0] = rhs[0] / diag[0]
    for i in range(1, n):
        m = diag[i] - lower[i] * c_[i - 1]
        c_[i] = upper[i] / m
        d_[i] = (rhs[i] - lower[i] * d_[i - 1]) / m
    s = np.empty(n)
    s[-1] = d_[-1]
    for i in range(n - 2, -1, -1):
        s[i] = d_[i] - c_[i] * s[i + 1]
    t = (s[:-1] + s[1:] - 2.0 * slope) / dx
    return np.ascontiguousarray(np.stack((t / dx, (slope - s[:-1]) / dx - t, s[:-1], y[:-1])))


def _spline_eval(coeffs: np.ndarray, x0: float, dx: float, x: np.ndarray) -> np.ndarray:
    """A uniform-grid spline (``coeffs`` as above) at ``x``, extrapolated by its end cubics."""
    n = coeffs.shape[1]
    i = np.clip(np.floor((x - x0) / dx).astype(int), 0, n - 1)
    t = x - (x0 + i * dx)
    c = coeffs
    return ((c[0, i] * t + c[1, i]) * t + c[2, i]) * t + c[3, i]


@dataclass(frozen=True)
class ContactTable:
    """Cubic spline of log P_c against x = h / sigma on a uniform grid.

    ``coeffs[k, i]`` multiplies (x - x_i)^(3-k) on interval i (scipy's PPoly layout),
    so a compiled kernel evaluates it in O(1). Above ``x_cut`` P_c is taken as
    zero (P_c(x_cut) = CONTACT_PRESSURE_FLOOR_PA); below the first node log P_c is
    extrapolated linearly.
    """

    sigma: float
    x0: float
    dx: float
    coeffs: np.ndarray  # shape (4, n_intervals): spline of log P_c
    x_cut: float
    max_relative_error: float
    #: spline of P_c itself on the same grid (what the compiled kernel evaluates: no exp per
    #: node; for a function this close to exponential the cubic's relative error stays ~1e-7)
    p_coeffs: np.ndarray = None  # type: ignore[assignment]
    p_max_relative_error: float = 0.0
    #: largest relative difference of P_c between the quadrature rule and one of lower order
    #: over the grid (an error estimate of the tabulated values themselves)
    quadrature_error: float = 0.0

    @property
    def h_cut(self) -> float:
        """Film thickness (m) above which contact pressure is zero."""
        return self.x_cut * self.sigma

    def log_pressure(self, h: np.ndarray | float) -> np.ndarray:
        """The natural log of P_c(h) (Pa) by its spline, extrapolated linearly below the table."""
        x = np.asarray(h, dtype=float) / self.sigma
        n = self.coeffs.shape[1]
        i = np.clip(np.floor((x - self.x0) / self.dx).astype(int), 0, n - 1)
        t = x - (self.x0 + i * self.dx)
        c = self.coeffs
        lin = x < self.x0
        val = ((c[0, i] * t + c[1, i]) * t + c[2, i]) * t + c[3, i]
        # linear extrapolation below the table
        val = np.where(lin, c[3, 0] + c[2, 0] * (x - self.x0), val)
        return val

    def pressure(self, h: np.ndarray | float) -> np.ndarray:
        """Contact pressure P_c(h) in Pa (Eq. 26, interpolated as the compiled kernel does).

        Direct spline of P_c inside the table, exp of the linear log-extrapolation below it.
        """
        x = np.asarray(h, dtype=float) / self.sigma
        n = self.p_coeffs.shape[1]
        i = np.clip(np.floor((x - self.x0) / self.dx).astype(int), 0, n - 1)
        t = x - (self.x0 + i * self.dx)
        c = self.p_coeffs
        inside = ((c[0, i] * t + c[1, i]) * t + c[2, i]) * t + c[3, i]
        below = np.exp(self.coeffs[3, 0] + self.coeffs[2, 0] * (np.minimum(x, self.x0) - self.x0))
        val = np.where(x < self.x0, below, inside)
        return np.where(x < self.x_cut, val, 0.0)


@lru_cache(maxsize=32)
def _table_for(key: tuple[tuple[str, float], ...]) -> ContactTable:
    p = SealParameters.from_mapping(dict(key))
    d = derive(p)
    sigma = p.surface_sigma
    step = TABLE_STEP_H_OVER_SIGMA
    log_floor = math.log(CONTACT_PRESSURE_FLOOR_PA)
    # the cut: the first x = 4, 4.5, ..., 30 where P_c < floor
    scan = np.arange(4.0, 30.0 + 1e-9, 0.5)
    below = np.nonzero(log_contact_pressure(scan * sigma, p, d) <= log_floor)[0]
    x_cut = float(scan[below[0]]) if below.size else 30.0
    n = math.ceil((x_cut + 0.5 - TABLE_LOW_H_OVER_SIGMA) / step) + 1
    xs = TABLE_LOW_H_OVER_SIGMA + step * np.arange(n)
    mids = xs[:-1] + 0.5 * step
    both = np.concatenate([xs, mids]) * sigma
    exact = log_contact_pressure(both, p, d)
    check = log_contact_pressure(both, p, d, QUAD_RULE_CHECK)
    logp, exact_mid = exact[:n], exact[n:]
    coeffs = not_a_knot_spline(xs, logp)
    x0 = float(xs[0])
    # refine the cut to where the spline crosses the floor
    fine = np.linspace(x_cut - 0.5, x_cut, 501)
    above = fine[_spline_eval(coeffs, x0, step, fine) > log_floor]
    x_cut = float(above[-1]) if above.size else x_cut
    # error bounds at the interval midpoints below the cut, against the quadrature
    inside = mids < x_cut
    err = float(
        np.max(np.abs(np.expm1(_spline_eval(coeffs, x0, step, mids[inside]) - exact_mid[inside])))
    )
    p_coeffs = not_a_knot_spline(xs, np.exp(logp))
    p_err = float(
        np.max(
            np.abs(_spline_eval(p_coeffs, x0, step, mids[inside]) / np.exp(exact_mid[inside]) - 1.0)
        )
    )
    q_err = float(np.max(np.abs(np.expm1(check - exact))[np.concatenate([xs, mids]) < x_cut]))
    return ContactTable(
        sigma=sigma,
        x0=x0,
        dx=step,
        coeffs=coeffs,
        x_cut=x_cut,
        max_relative_error=err,
        p_coeffs=p_coeffs,
        p_max_relative_error=p_err,
        quadrature_error=q_err,
    )


_CONTACT_FIELDS = (
    "surface_sigma",
    "plasticity_index",
    "elastic_modulus",
    "poisson_ratio",
    "asperity_density",
    "asperity_radius",
)


def contact_table(p: SealParameters) -> ContactTable:
    """The (cached) contact-pressure table of the surface parameters of ``p``."""
    key = tuple((k, getattr(p, k)) for k in _CONTACT_FIELDS)
    return _table_for(key)
