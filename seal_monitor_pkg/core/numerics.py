"""Per-frame numerics of the monitor, written out for speed (plain numpy and scipy, no ROS).

The results of the scipy calls they replace, at a fraction of the cost (docs/performance.md).
A 10 ms frame holds about 200 samples per stream, so the cost of the monitor's per-frame calls is
nearly all Python overhead (argument checks, validation, dispatch), not arithmetic. Each function
here does the same floating-point operations as the call it replaces, in the same order, so the
results are equal (bit for bit where stated; tests/test_monitor_numerics.py compares each with the
scipy call, and tests/test_monitor_speed_equivalence.py the analyser frame by frame with the
straightforward computation).

The monitor core calls its reductions on small arrays as ufunc methods (``np.add.reduce(x)``,
``np.minimum.reduce(x, axis=0)``, ``axis=None`` for all of an array): ndarray.sum, min and max
are the same reductions through numpy's Python wrappers (numpy/_core/_methods.py), 0.1-0.2 us a
call more (measured on this machine), and a frame makes some 30 of them.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

__all__ = [
    "min_of_median5",
    "not_a_knot_spline",
    "not_a_knot_value",
    "spline_at",
    "spline_slopes",
    "spline_value_at",
]

_dgtsv = lapack.dgtsv


def not_a_knot_spline(x: np.ndarray, y: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """``scipy.interpolate.CubicSpline(x, y.T)(xi).T`` (not-a-knot, extrapolating), bit for bit.

    ``x``: n strictly increasing knots (n >= 4), ``y``: m x n values (one row per curve, C order),
    ``xi``: k points; returns m x k. The same tridiagonal system as scipy's (solved by the same
    LAPACK dgtsv that scipy.linalg.solve_banded calls), the same Hermite coefficients and the same
    power-form evaluation as PPoly's: equal to the last bit (tests/test_monitor_numerics.py).
    scipy's spline costs about 170 us for one frame's 209 samples x 3 curves here, nearly all of
    it argument checks and array-API dispatch; this about 35 us (measured on this machine).
    """
    n = x.shape[0]
    if n < 4:  # the special cases of scipy's (n = 2, 3): not the monitor's frames
        return _scipy_spline(x, y, xi)
    solved = _slopes(x, y)
    if solved is None:  # singular: let scipy say so
        return _scipy_spline(x, y, xi)
    return spline_at(x, y, solved, xi)


def _scipy_spline(x: np.ndarray, y: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """The CubicSpline of scipy itself, for the cases the written-out one leaves to it.

    Imported here: scipy.interpolate took 0.5 s of every monitor process's start.
    """
    from scipy import interpolate

    return np.asarray(interpolate.CubicSpline(x, y.T)(xi)).T


def spline_at(
    x: np.ndarray, y: np.ndarray, solved: tuple[np.ndarray, np.ndarray, np.ndarray], xi: np.ndarray
) -> np.ndarray:
    """The not-a-knot spline of the curves ``y`` on the knots ``x`` at ``xi``, its slopes solved.

    ``solved``: what :func:`spline_slopes` gives for ``x`` and these curves (or for more curves
    of which ``y`` are the first rows: each curve's slopes are its own, the same bits whatever
    the others). :func:`not_a_knot_spline` is this after the solve.
    """
    s, slope, dx = solved
    # CubicHermiteSpline's coefficients at the intervals of the points (PPoly's search,
    # extrapolating from the end intervals: the interior knots), and PPoly's evaluation
    # c3 + c2 u + c1 u^2 + c0 u^3
    # (np.take, not s[:, i]: that fancy index comes back with the curves innermost in memory,
    # and every operation after it costs twice as much)
    # (s[:, 1:].take(i), not s.take(i + 1): the same values without forming i + 1)
    i = x[1:-1].searchsorted(xi, side="right")
    s0, s1, sl, h = (
        s.take(i, axis=1),
        s[:, 1:].take(i, axis=1),
        slope.take(i, axis=1),
        dx.take(i),
    )
    # t = (s0 + s1 - 2 sl) / h, c0 = t / h, c1 = (sl - s0) / h - t and the value
    # y + s0 u + c1 u^2 + c0 (u^2 u), in that order; in place (each array formed once)
    t = s0 + s1
    t -= 2 * sl
    t /= h
    c0 = t / h
    c1 = sl - s0
    c1 /= h
    c1 -= t
    u = xi - x.take(i)
    u2 = u * u
    out = y.take(i, axis=1)
    term = s0 * u
    out += term
    np.multiply(c1, u2, out=term)
    out += term
    u2 *= u
    np.multiply(c0, u2, out=term)
    out += term
    return out


def not_a_knot_value(x: np.ndarray, y: np.ndarray, xi: float) -> float:
    """``not_a_knot_spline(x, y[None, :], np.array([xi]))[0, 0]``: one curve at one point.

    The same system and the same operations on one curve, its two end rows and the evaluation
    on Python floats (IEEE doubles, as numpy's): equal to the last bit
    (tests/test_monitor_numerics.py), without a dozen numpy calls on one-element arrays.
    """
    n = x.shape[0]
    if n < 4:
        return float(not_a_knot_spline(x, y[None, :], np.array([xi]))[0, 0])
    dx = x[1:] - x[:-1]
    slope = (y[1:] - y[:-1]) / dx
    dx0, dx1, dxm1, dxm2 = float(dx[0]), float(dx[1]), float(dx[-1]), float(dx[-2])
    m0, m1, mm2, mm1 = float(slope[0]), float(slope[1]), float(slope[-2]), float(slope[-1])
    dl, d, du, d0, d1 = _not_a_knot_matrix(x, dx)
    b = np.empty(n)
    b[1:-1] = 3 * (dx[1:] * slope[:-1] + dx[:-1] * slope[1:])
    b[0] = ((dx0 + 2 * d0) * dx1 * m0 + (dx0 * dx0) * m1) / d0
    b[-1] = ((dxm1 * dxm1) * mm2 + (2 * d1 + dxm1) * dxm2 * mm1) / d1
    _, _, _, sol, info = _dgtsv(dl, d, du, b, 1, 1, 1, 1)
    if info != 0:
        return float(not_a_knot_spline(x, y[None, :], np.array([xi]))[0, 0])
    i = int(x[1:-1].searchsorted(xi, side="right"))
    s0, s1, sl, h = float(sol[i]), float(sol[i + 1]), float(slope[i]), float(dx[i])
    t = (s0 + s1 - 2 * sl) / h
    c0 = t / h
    c1 = (sl - s0) / h - t
    u = xi - float(x[i])
    u2 = u * u
    return float(y[i]) + s0 * u + c1 * u2 + c0 * (u2 * u)


def _not_a_knot_matrix(
    x: np.ndarray, dx: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """The tridiagonal matrix of the not-a-knot slopes (scipy's CubicSpline): dl, d, du, d0, d1.

    ``dx`` is ``np.diff(x)``; d0 = x[2] - x[0] and d1 = x[-1] - x[-3] enter the right-hand side too.
    """
    n = x.shape[0]
    d = np.empty(n)
    np.add(dx[:-1], dx[1:], out=d[1:-1])
    d[1:-1] *= 2  # 2 (dx[:-1] + dx[1:])
    d[0] = float(dx[1])
    d[-1] = float(dx[-2])
    du = np.empty(n - 1)
    du[1:] = dx[:-1]
    du[0] = d0 = float(x[2] - x[0])
    dl = np.empty(n - 1)
    dl[:-1] = dx[1:]
    dl[-1] = d1 = float(x[-1] - x[-3])
    return dl, d, du, d0, d1


def spline_value_at(
    x: np.ndarray, y: np.ndarray, solved: tuple[np.ndarray, np.ndarray, np.ndarray], xi: float
) -> float:
    """:func:`not_a_knot_value` of the curve ``y`` (one row) with its slopes solved.

    ``solved``: the curve's row of :func:`spline_slopes`' solution (slopes, data slopes) and
    ``np.diff(x)``. The same operations as :func:`not_a_knot_value`'s on Python floats.
    """
    sol, slope, dx = solved
    i = int(x[1:-1].searchsorted(xi, side="right"))
    s0, s1, sl, h = float(sol[i]), float(sol[i + 1]), float(slope[i]), float(dx[i])
    t = (s0 + s1 - 2 * sl) / h
    c0 = t / h
    c1 = (sl - s0) / h - t
    u = xi - float(x[i])
    u2 = u * u
    return float(y[i]) + s0 * u + c1 * u2 + c0 * (u2 * u)


def spline_slopes(
    x: np.ndarray, y: np.ndarray, dx: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The not-a-knot slopes of the curves ``y`` (m x n) on ``x``: for :func:`spline_at`.

    None when the system is singular or n < 4 (then :func:`not_a_knot_spline` is scipy's).
    One solve for several curves gives each curve the bits of its own solve (LAPACK's dgtsv
    eliminates every right-hand side with the same operations; tests/test_monitor_numerics.py).
    ``dx``: ``x[1:] - x[:-1]``, when the caller formed it.
    """
    if x.shape[0] < 4:
        return None
    return _slopes(x, y, dx)


def _slopes(
    x: np.ndarray, y: np.ndarray, dx: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The not-a-knot spline's slopes at the knots (m x n), the data's slopes and ``np.diff(x)``.

    scipy.interpolate.CubicSpline's banded system (n >= 4), None when it is singular.
    """
    if dx is None:
        dx = x[1:] - x[:-1]  # np.diff, without its overhead
    slope = y[:, 1:] - y[:, :-1]
    slope /= dx
    # the banded system of scipy.interpolate.CubicSpline for not-a-knot ends (scalars as Python
    # floats: the same IEEE operations as on scipy's 1-element arrays, x * x for its x**2)
    dx0, dx1, dxm1, dxm2 = float(dx[0]), float(dx[1]), float(dx[-1]), float(dx[-2])
    dl, d, du, d0, d1 = _not_a_knot_matrix(x, dx)
    b = np.empty(y.shape)  # b.T is the n x m right-hand side in Fortran order: no copy for LAPACK
    inner = b[:, 1:-1]  # 3 (dx[1:] slope[:, :-1] + dx[:-1] slope[:, 1:]), in place
    np.multiply(dx[1:], slope[:, :-1], out=inner)
    inner += dx[:-1] * slope[:, 1:]
    inner *= 3
    # the end rows ((dx0 + 2 d0) dx1 s0 + dx0^2 s1) / d0 and (dxm1^2 sm2 + (2 d1 + dxm1) dxm2 sm1)
    # / d1 per curve on Python floats, the factors formed first as numpy's scalar-times-array
    # expressions formed them: the same operations, 2 us where the 8 numpy calls on the curves'
    # columns took 5 us (measured)
    p0, q0 = (dx0 + 2 * d0) * dx1, dx0 * dx0
    p1, q1 = dxm1 * dxm1, (2 * d1 + dxm1) * dxm2
    b[:, 0] = [(p0 * u + q0 * v) / d0 for u, v in slope[:, :2].tolist()]
    b[:, -1] = [(p1 * u + q1 * v) / d1 for u, v in slope[:, -2:].tolist()]
    _, _, _, sol, info = _dgtsv(dl, d, du, b.T, 1, 1, 1, 1)
    if info != 0:
        return None
    return sol.T, slope, dx


def min_of_median5(x: np.ndarray) -> float:
    """``float(scipy.ndimage.median_filter(x, size=5, mode="mirror").min())`` (len(x) >= 5).

    The running median of 5 by min/max alone (the median of a, b, c, d, e is the median of e,
    max(min(a, b), min(c, d)) and min(max(a, b), max(c, d))): it picks values, so its minimum is
    exactly the filter's (tests/test_monitor_numerics.py). 8 us for a frame's 205 samples where
    the filter took 35 us (measured on this machine).
    """
    n = x.shape[0]
    p = np.empty(n + 4)  # mirrored ends: x2 x1 | x0 ... x[n-1] | x[n-2] x[n-3]
    p[2:-2] = x
    p[0], p[1], p[-2], p[-1] = x[2], x[1], x[-2], x[-3]
    # a, b, c, d, e = p[:-4], p[1:-3], p[3:-1], p[4:], p[2:-2]: min(a, b) and min(c, d) are
    # the minima of neighbours p[j], p[j + 1] at j = i and j = i + 3, formed once for all j
    # (the same pairs in the same order; likewise the maxima): 8 numpy calls, not 10
    lo2, hi2 = np.minimum(p[:-1], p[1:]), np.maximum(p[:-1], p[1:])
    f = np.maximum(lo2[:-3], lo2[3:])
    g = np.minimum(hi2[:-3], hi2[3:])
    e = p[2:-2]
    med = np.maximum(np.minimum(e, f), np.minimum(np.maximum(e, f), g))
    return float(np.minimum.reduce(med))
