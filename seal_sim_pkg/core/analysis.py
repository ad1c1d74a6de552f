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
    "APERIODIC_RETURN_ERROR",
    "CONTACT_FORCE_THRESHOLD_N",
    "FILM_LOST_H_OVER_C0",
    "HEAVY_FORCE_FRACTION_OF_F_CLS",
    "IMPACT_CONTACT_TIME_FRACTION",
    "ORBIT_CLASSES",
    "REGIMES",
    "SMALL_ANGLE_LIMIT_RAD",
    "classify_regime",
    "distinct_fraction",
    "hann_window",
    "local_maxima",
    "meter_figures",
    "orbit_class",
    "orbit_classes_within",
    "order_spectrum",
    "poincare_points",
    "relative_tilt_components",
    "spectrum_peaks",
    "summarize",
]

#: Regime labels of a run, in order of severity (:func:`classify_regime`, docs/sweeps.md).
REGIMES = ("no_contact", "light_contact", "heavy_contact", "film_lost", "failed")
#: Poincare return error (best period up to 8 revolutions) above which the motion is aperiodic:
#: set 1 (periodic, Fig. 5) returns within 0.02 %, set 2 (aperiodic, Fig. 7) no better than 10 %.
APERIODIC_RETURN_ERROR = 0.05
#: Peak contact force, as a fraction of the closing force F_cls, above which contact is heavy:
#: the paper's light contact carries "small contact forces ... compared to those resulting from
#: the fluid film" (Fig. 6b; set 1: 16 N of 720 N), its heavy contact 210-220 N (Fig. 7).
HEAVY_FORCE_FRACTION_OF_F_CLS = 0.1
#: Classes of the steady motion (:func:`orbit_class`): the convergence criterion of the fidelity
#: levels beside the figures (docs/validation.md, "The convergence set").
ORBIT_CLASSES = ("periodic", "aperiodic", "impact_rebound")
#: Contact-time fraction below which heavy contact is an impact-rebound motion: the face leaves
#: the rotor between impacts (set 2, Fig. 7: 0.57; the tilt-free flat face of Fig. 8: 0.32) rather
#: than riding on it (continuous heavy contact: 1.00).
IMPACT_CONTACT_TIME_FRACTION = 0.9
#: Largest h_min (in C0) of a face the film still carries: set 2's heavy contact (Fig. 7) swings
#: up to 2.6 C0; above 5 C0 the face has been thrown clear of the rotor.
FILM_LOST_H_OVER_C0 = 5.0
#: The relative tilt beyond which the small-angle kinematics (Eq. 10) no longer hold: the bound
#: SealParameters.validate puts on |gamma_st| + gamma_r.
SMALL_ANGLE_LIMIT_RAD = 0.02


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
        out["regime"] = "failed"
        return out
    hmin = series.h_min[sel]
    fz = series.contact_f_z[sel]
    out["h_min_over_C0"] = {
        "min": float(hmin.min() / c0),
        "max": float(hmin.max() / c0),
        "mean": float(hmin.mean() / c0),
    }
    out["h_min_over_sigma_min"] = float(hmin.min() / sigma)
    uz = series.u_z[sel] / c0
    out["u_z_over_C0"] = {"min": float(uz.min()), "max": float(uz.max()), "mean": float(uz.mean())}
    out["relative_tilt_rad"] = _relative_tilt_figures(series, params.rotor_runout, sel)
    out["contact_force_max_N"] = float(fz.max())
    out["contact_force_mean_N"] = float(fz.mean())
    out["contact_time_fraction"] = float(np.mean(fz > CONTACT_FORCE_THRESHOLD_N))
    out.update(meter_figures(series, sel, params.fluid_temperature))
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
    out["regime"] = classify_regime(out, params)
    out["orbit_class"] = orbit_class(out)
    return out


def meter_figures(series: Series, sel: np.ndarray, fluid_temperature: float) -> dict[str, Any]:
    """The meters' summary figures over the samples ``sel`` (SI; docs/model.md).

    ``leakage_m3_s`` {mean, max}, ``friction_torque_Nm`` {mean, max} (viscous + asperity),
    ``friction_power_W`` {mean}, ``face_temperature_rise_K`` {max} (above the fluid).
    """
    leak = series.leakage[sel]
    torque = series.friction_torque[sel]
    return {
        "leakage_m3_s": {"mean": float(leak.mean()), "max": float(leak.max())},
        "friction_torque_Nm": {"mean": float(torque.mean()), "max": float(torque.max())},
        "friction_power_W": {"mean": float(series.friction_power[sel].mean())},
        "face_temperature_rise_K": {
            "max": float(series.face_temperature[sel].max() - fluid_temperature)
        },
    }


def relative_tilt_components(series: Series, rotor_runout: float) -> tuple[np.ndarray, np.ndarray]:
    """Relative tilt between the faces, Eq. 10, in the inertial frame (rad).

    (a, b) = (gamma_xi - gamma_r cos psi_r, gamma_eta - gamma_r sin psi_r), psi_r the shaft angle.
    """
    psi = series.shaft_angle
    a = series.gamma_xi - rotor_runout * np.cos(psi)
    return a, series.gamma_eta - rotor_runout * np.sin(psi)


def _relative_tilt_figures(
    series: Series, rotor_runout: float, sel: np.ndarray
) -> dict[str, float]:
    """Magnitude gamma* of the relative tilt (Eqs. 10-11) over the window, static and synchronous.

    With z = a + i b (a, b from :func:`relative_tilt_components`): ``static`` = |mean z| (the
    tilt the misalignment leaves), ``synchronous`` = |mean z exp(-i psi)| (the forward whirl at
    shaft speed the run-out drives); both over the whole revolutions of the window, so that they
    are the order-0 and order-1 Fourier coefficients the linear theory predicts
    (:mod:`seal_sim_pkg.core.linear`).
    """
    a, b = relative_tilt_components(series, rotor_runout)
    g = np.hypot(a[sel], b[sel])
    out = {"min": float(g.min()), "max": float(g.max()), "mean": float(g.mean())}
    psi = series.shaft_angle[sel]
    revs = math.floor((psi[-1] - psi[0]) / (2.0 * math.pi))
    if revs >= 1:
        whole = psi < psi[0] + 2.0 * math.pi * revs
        z = (a[sel] + 1j * b[sel])[whole]
        out["static"] = float(abs(z.mean()))
        out["synchronous"] = float(abs(np.mean(z * np.exp(-1j * psi[whole]))))
    return out


def orbit_class(summary: dict[str, Any]) -> str:
    """The class of the steady motion from its summary figures: one of :data:`ORBIT_CLASSES`.

    * ``impact_rebound``: heavy impacts (peak contact force above
      :data:`HEAVY_FORCE_FRACTION_OF_F_CLS` of the closing force) and the face off the rotor
      between them (contact in less than :data:`IMPACT_CONTACT_TIME_FRACTION` of the time),
      periodic or not: set 2's Fig. 7, the tilt-free flat face's cycle of Fig. 8;
    * ``aperiodic``: otherwise, a Poincare return error above :data:`APERIODIC_RETURN_ERROR`
      (no period up to 8 revolutions);
    * ``periodic``: otherwise (steady, periodic or period-k motion, in contact or not).

    A run that failed or has no statistics is ``failed``.
    """
    if summary.get("status") != "ok" or "contact_force_max_N" not in summary:
        return "failed"
    f_cls = summary["derived"]["F_cls"]
    heavy = summary["contact_force_max_N"] > HEAVY_FORCE_FRACTION_OF_F_CLS * f_cls
    if heavy and summary["contact_time_fraction"] < IMPACT_CONTACT_TIME_FRACTION:
        return "impact_rebound"
    if summary["poincare"]["return_error_rel"] > APERIODIC_RETURN_ERROR:
        return "aperiodic"
    return "periodic"


def orbit_classes_within(
    summary: dict[str, Any], force_rel: float, time_fraction: float, return_factor: float = 1.5
) -> set[str]:
    """The orbit classes of the figures of ``summary`` moved within the given bounds.

    The peak contact force by +-``force_rel`` (relative), the contact-time fraction by
    +-``time_fraction``, the Poincare return error by the factor ``return_factor`` either way:
    a motion whose figures lie within these of a class threshold has both classes (a run that
    differs from it by less than the bounds of docs/validation.md may fall on either side).
    """
    if orbit_class(summary) == "failed":
        return {"failed"}
    f = summary["contact_force_max_N"]
    ctf = summary["contact_time_fraction"]
    err = summary["poincare"]["return_error_rel"]
    out = set()
    for fk in (1.0 - force_rel, 1.0, 1.0 + force_rel):
        for dc in (-time_fraction, 0.0, time_fraction):
            for ek in (1.0 / return_factor, 1.0, return_factor):
                moved = {
                    **summary,
                    "contact_force_max_N": f * fk,
                    "contact_time_fraction": min(1.0, max(0.0, ctf + dc)),
                    "poincare": {"return_error_rel": err * ek},
                }
                out.add(orbit_class(moved))
    return out


def classify_regime(summary: dict[str, Any], params: SealParameters) -> str:
    """The regime of a run from its summary figures (docs/sweeps.md, "Regimes").

    * ``failed``: the solver stopped (``status`` is not ``ok``) or the window holds no statistics;
    * ``film_lost``: the film no longer carries the face, as with the flat face of Fig. 8: either
      the stator has stopped tracking the rotor (over the whole steady window the relative tilt
      stays above C0 / (r_o - r_i), the tilt that alone changes the gap across the dam by C0, and
      the face is lifted by more than C0: cocked on a contact patch), or the face is thrown clear
      (h_min above :data:`FILM_LOST_H_OVER_C0` C0 at some instant: the impact-rebound cycle in
      which "the minimum film thickness becomes temporarily much larger than C0", Fig. 8a), or the
      relative tilt leaves the small-angle model (above :data:`SMALL_ANGLE_LIMIT_RAD`);
    * ``heavy_contact``: contact with aperiodic motion (Poincare return error above
      :data:`APERIODIC_RETURN_ERROR`, Fig. 7) or a peak contact force above
      :data:`HEAVY_FORCE_FRACTION_OF_F_CLS` of the closing force;
    * ``light_contact``: contact (peak force above the 1 mN contact threshold), periodic and small
      (Figs. 5-6);
    * ``no_contact``: the contact force stays below 1 mN.
    """
    if summary.get("status") != "ok" or "contact_force_max_N" not in summary:
        return "failed"
    tilt = summary["relative_tilt_rad"]["min"]
    lift = summary["u_z_over_C0"]["min"]
    cocked = tilt > params.clearance / (params.outer_radius - params.inner_radius) and lift > 1.0
    thrown = summary["h_min_over_C0"]["max"] > FILM_LOST_H_OVER_C0
    if cocked or thrown or summary["relative_tilt_rad"]["max"] > SMALL_ANGLE_LIMIT_RAD:
        return "film_lost"
    f_max = summary["contact_force_max_N"]
    if f_max <= CONTACT_FORCE_THRESHOLD_N:
        return "no_contact"
    f_cls = summary["derived"]["F_cls"]
    aperiodic = summary["poincare"]["return_error_rel"] > APERIODIC_RETURN_ERROR
    if aperiodic or f_max > HEAVY_FORCE_FRACTION_OF_F_CLS * f_cls:
        return "heavy_contact"
    return "light_contact"
