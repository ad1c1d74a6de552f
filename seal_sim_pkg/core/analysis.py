"""Offline summary of a run: film margin, contact, order spectrum, Poincare section.

Plain numpy (the Hann window and the peak picking are scipy.signal's, written out so that a
``seal-rig simulate`` process does not import scipy.signal: ``hann_window`` and
``local_maxima`` equal ``scipy.signal.windows.hann(n, sym=False)`` and
``scipy.signal.find_peaks(x)[0]``, tests/test_analysis.py). The streaming, order-tracked
versions for variable speed live in the monitor core; this module serves constant-speed
offline runs and validation.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..interface.contract import CONTACT_FORCE_THRESHOLD_N

if TYPE_CHECKING:
    from .params import Derived, SealParameters
    from .simulation import Series

__all__ = [
    "CONTACT_FORCE_THRESHOLD_N",
    "distinct_fraction",
    "hann_window",
    "local_maxima",
    "order_spectrum",
    "poincare_points",
    "spectrum_peaks",
    "summarize",
]


def hann_window(n: int) -> np.ndarray:
    """The periodic Hann window of length n, as ``scipy.signal.windows.hann(n, sym=False)``."""
    if n <= 1:
        return np.ones(max(n, 0))
    fac = np.linspace(-math.pi, math.pi, n + 1)[:n]
    w = np.zeros(n)
    w += 0.5 * np.cos(0.0 * fac)
    w += 0.5 * np.cos(fac)
    return w


def local_maxima(x: np.ndarray) -> np.ndarray:
    """Indices of the local maxima of ``x``, as ``scipy.signal.find_peaks(x)[0]``.

    A sample higher than both neighbours; a flat top (equal samples) counts once, at its middle
    (the left one of two), when it is higher than the samples on either side.
    """
    x = np.asarray(x, dtype=float)
    if x.size < 3:
        return np.empty(0, dtype=np.intp)
    dx = np.diff(x)
    rise = dx[:-1] > 0.0
    peaks = list(np.nonzero(rise & (dx[1:] < 0.0))[0] + 1)
    last = x.size - 1
    for i in np.nonzero(rise & (dx[1:] == 0.0))[0] + 1:
        ahead = i + 1
        while ahead < last and x[ahead] == x[i]:
            ahead += 1
        if x[ahead] < x[i]:
            peaks.append((i + ahead - 1) // 2)
    return np.array(sorted(peaks), dtype=np.intp)


def order_spectrum(
    x: np.ndarray, sample_rate: float, shaft_speed: float
) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum of ``x`` against shaft order (1 = synchronous).

    Mean removed, Hann window, amplitude-corrected (a sinusoid of amplitude A
    shows a peak of A). Returns (orders, amplitude).
    """
    x = np.asarray(x, dtype=float)
    x = x - x.mean()
    w = hann_window(x.size)
    spec = np.fft.rfft(x * w)
    amp = 2.0 * np.abs(spec) / w.sum()
    freq = np.fft.rfftfreq(x.size, 1.0 / sample_rate)
    return freq / (shaft_speed / (2.0 * math.pi)), amp


def spectrum_peaks(
    orders: np.ndarray, amp: np.ndarray, count: int = 8, min_order: float = 0.05
) -> list[dict[str, float]]:
    """The ``count`` largest local maxima (order >= min_order), largest first."""
    idx = local_maxima(amp)
    idx = idx[orders[idx] >= min_order]
    idx = idx[np.argsort(amp[idx])[::-1][:count]]
    return [{"order": float(orders[i]), "amplitude_rad": float(amp[i])} for i in idx]


def poincare_points(
    shaft_angle: np.ndarray, gamma_xi: np.ndarray, gamma_eta: np.ndarray
) -> np.ndarray:
    """Tilt pair (gamma_xi, gamma_eta) once per revolution (angle = 2 pi k), shape (K, 2)."""
    ang = shaft_angle
    if ang.size < 2:
        return np.empty((0, 2))
    k0 = math.ceil(ang[0] / (2.0 * math.pi))
    k1 = math.floor(ang[-1] / (2.0 * math.pi))
    targets = 2.0 * math.pi * np.arange(k0, k1 + 1)
    if targets.size == 0:
        return np.empty((0, 2))
    return np.column_stack([np.interp(targets, ang, gamma_xi), np.interp(targets, ang, gamma_eta)])


def distinct_fraction(
    points: np.ndarray, rel_tol: float = 1e-3, scale: float | None = None
) -> float:
    """Number of distinct Poincare points over the number of points.

    Points closer than ``rel_tol`` x ``scale`` (``scale`` should be the tilt orbit's
    peak-to-peak size; 0.1 % of it is far above the solver's noise on a periodic orbit) are one
    point. Periodic motion gives 1/K, period-k about k/K,
    aperiodic (quasi-periodic, chaotic) motion close to 1.
    """
    if len(points) == 0:
        return 0.0
    if scale is None:
        scale = float(np.max(np.ptp(points, axis=0))) if len(points) > 1 else 0.0
    tol = max(rel_tol * scale, 1e-12)
    reps = np.empty((len(points), 2))
    count = 0
    for pt in points:
        if count == 0 or np.min(np.hypot(*(reps[:count] - pt).T)) > tol:
            reps[count] = pt
            count += 1
    return count / len(points)


def return_error(points: np.ndarray, scale: float, max_period: int = 8) -> tuple[int, float]:
    """Best period k (1..max_period) of the Poincare sequence and its return error.

    rel_rms(k) = RMS |p[i+k] - p[i]| / scale. Periodic (period-k) motion returns to
    within solver noise and slow drift (<< 1 %); aperiodic motion does not
    (several % to tens of %). Independent of the number of points, unlike
    :func:`distinct_fraction`.
    """
    best_k, best = 0, float("inf")
    for k in range(1, max_period + 1):
        if len(points) <= k + 1:
            break
        e = float(np.sqrt(np.mean(np.sum((points[k:] - points[:-k]) ** 2, axis=1)))) / max(
            scale, 1e-15
        )
        if e < best * 0.999:
            best_k, best = k, e
    return best_k, best


def summarize(
    series: Series,
    params: SealParameters,
    derived: Derived,
    status: str,
    wall_time_s: float,
    steady_window_tau: tuple[float, float] | None = None,
) -> dict[str, Any]:
    """The summary.json content (SI units): see docs/parameters.md and the README."""
    n = params.shaft_speed
    tau = series.t * n
    if steady_window_tau is None:
        end = float(tau[-1]) if len(tau) else 0.0
        steady_window_tau = (0.5 * end, end)
    lo, hi = steady_window_tau
    sel = (tau >= lo) & (tau <= hi)
    c0, sigma = params.clearance, params.surface_sigma
    out: dict[str, Any] = {
        "derived": {
            k: v
            for k, v in derived.summary_dict().items()
            if k in ("r_b", "F_cls", "K_s", "D_s", "I_t", "S_y", "omega_c", "sigma_s", "y_s", "B")
        },
        "steady_window_tau": [float(lo), float(hi)],
        "status": status,
        "fidelity": params.fidelity,
        "numerics": params.numerics(),
        "samples": len(series),
        "sim_time_s": float(series.t[-1]) if len(series) else 0.0,
        "wall_time_s": float(wall_time_s),
    }
    out["real_time_factor"] = out["sim_time_s"] / wall_time_s if wall_time_s > 0 else None
    if sel.sum() < 4:
        out["note"] = "steady window holds fewer than 4 samples: no statistics"
        return out
    hmin = series.h_min[sel]
    fz = series.contact_f_z[sel]
    out["h_min_over_C0"] = {
        "min": float(hmin.min() / c0),
        "max": float(hmin.max() / c0),
        "mean": float(hmin.mean() / c0),
    }
    out["h_min_over_sigma_min"] = float(hmin.min() / sigma)
    out["contact_force_max_N"] = float(fz.max())
    out["contact_force_mean_N"] = float(fz.mean())
    out["contact_time_fraction"] = float(np.mean(fz > CONTACT_FORCE_THRESHOLD_N))
    out["thinnest_film_at"] = "inner" if np.mean(series.h_min_at_inner[sel]) >= 0.5 else "outer"
    orders, amp = order_spectrum(series.gamma_xi[sel], params.sample_rate, n)
    out["spectrum_peaks"] = spectrum_peaks(orders, amp)
    pts = poincare_points(series.shaft_angle[sel], series.gamma_xi[sel], series.gamma_eta[sel])
    orbit_size = float(max(np.ptp(series.gamma_xi[sel]), np.ptp(series.gamma_eta[sel])))
    out["poincare"] = {
        "points": pts.tolist(),
        "distinct_fraction": distinct_fraction(pts, scale=orbit_size),
        "tolerance_rad": 1e-3 * orbit_size,
    }
    k, err = return_error(pts, orbit_size)
    out["poincare"]["best_period_revs"] = k
    out["poincare"]["return_error_rel"] = err
    return out
