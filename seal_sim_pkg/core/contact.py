"""Jackson-Green elastoplastic rough-surface contact (Eqs. 20-26).

The average asperity contact pressure P_c depends on the local film thickness h
only, so it is computed once per parameter set: Eq. 26 is integrated with
``scipy.integrate.quad`` on a uniform grid of h/sigma and log P_c is
interpolated by a cubic spline (``scipy.interpolate.CubicSpline``). The
interpolation error is measured against direct quadrature at the midpoints of
the grid and stored as :attr:`ContactTable.max_relative_error` (the paper's
exponential fit is replaced because the Gaussian tail makes log P_c bend down,
see docs/model.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import integrate
from scipy.interpolate import CubicSpline

from .params import Derived, SealParameters, derive

__all__ = ["ContactTable", "asperity_force", "contact_pressure_quad", "contact_table"]

#: Contact pressure below which contact is treated as absent (Pa); ~1e-8 of the sealed pressure.
CONTACT_PRESSURE_FLOOR_PA = 1.0e-3
#: Lower end of the table in h/sigma; log P_c is extrapolated linearly below it.
TABLE_LOW_H_OVER_SIGMA = -4.0
TABLE_STEP_H_OVER_SIGMA = 0.02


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

    upper = max(0.0, -sep) + 14.0 * ss
    pts = sorted({1.9 * d.critical_interference, max(0.0, -sep)} - {0.0})
    pts = [x for x in pts if 0.0 < x < upper]
    val, _ = integrate.quad(
        integrand, 0.0, upper, points=pts or None, limit=400, epsabs=0.0, epsrel=1e-11
    )
    return math.log(p.asperity_density) + log_phi_d + math.log(val)


def contact_pressure_quad(
    h: np.ndarray | float, p: SealParameters, d: Derived | None = None
) -> np.ndarray:
    """Eq. 26 by direct quadrature (Pa); slow, for tables and tests."""
    d = d or derive(p)
    hs = np.atleast_1d(np.asarray(h, dtype=float))
    out = np.array([math.exp(_log_contact_pressure_quad(float(x), p, d)) for x in hs])
    return out.reshape(np.shape(h))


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
    # find the cut: first x where P_c < floor, scanning upward in unit steps
    x_cut = 4.0
    while (
        _log_contact_pressure_quad(x_cut * sigma, p, d) > math.log(CONTACT_PRESSURE_FLOOR_PA)
        and x_cut < 30
    ):
        x_cut += 0.5
    n = math.ceil((x_cut + 0.5 - TABLE_LOW_H_OVER_SIGMA) / step) + 1
    xs = TABLE_LOW_H_OVER_SIGMA + step * np.arange(n)
    logp = np.array([_log_contact_pressure_quad(x * sigma, p, d) for x in xs])
    spline = CubicSpline(xs, logp, bc_type="not-a-knot")
    # refine the cut to where the spline crosses the floor
    fine = np.linspace(x_cut - 0.5, x_cut, 501)
    above = fine[spline(fine) > math.log(CONTACT_PRESSURE_FLOOR_PA)]
    x_cut = float(above[-1]) if above.size else x_cut
    # error bound at interval midpoints (every 4th, to bound cost)
    mids = (xs[:-1] + 0.5 * step)[::4]
    mids = mids[mids < x_cut]
    exact = np.array([_log_contact_pressure_quad(x * sigma, p, d) for x in mids])
    err = float(np.max(np.abs(np.expm1(spline(mids) - exact))))
    p_spline = CubicSpline(xs, np.exp(logp), bc_type="not-a-knot")
    p_err = float(np.max(np.abs(p_spline(mids) / np.exp(exact) - 1.0)))
    return ContactTable(
        sigma=sigma,
        x0=float(xs[0]),
        dx=step,
        coeffs=np.ascontiguousarray(spline.c),
        x_cut=x_cut,
        max_relative_error=err,
        p_coeffs=np.ascontiguousarray(p_spline.c),
        p_max_relative_error=p_err,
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
