"""The figures of a run as data: what each figure draws, reduced to what it shows.

No matplotlib here: :mod:`seal_sim_pkg.app.plots` draws the data, in the process of the run or in
the workers of ``seal-rig simulate`` (:class:`seal_sim_pkg.app.cli.FigureWorkers`), which are
sent this data, not the series: a few hundred kB whatever the length of the run.

Long runs are reduced to per-bin extremes: a trace of N samples becomes, for each of 2000 bins
along the time axis (twice the pixel columns of the figure), the band between its minimum and
its maximum, which draws the picture a line through every sample draws (it covers exactly the
range of values of each pixel column) at a cost that does not grow with the run; the spectrum
the same way (:func:`envelope_trace`), the orbit over the last 100 revolutions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.analysis import order_spectrum, poincare_points

if TYPE_CHECKING:
    from ..core.model import ModelSetup
    from ..core.params import SealParameters
    from ..core.simulation import Series

__all__ = [
    "ORBIT_REVS",
    "PRESSURE_RADIAL_LINES",
    "PRESSURE_THETA_LINES",
    "RUN_FIGURES",
    "TRACE_BINS",
    "envelope_trace",
    "figure_data",
    "pressure_fields",
    "trace_data",
]

#: bins of :func:`envelope_trace` and :func:`trace_data` (the 9-inch figures are 990 px wide at
#: 110 dpi)
TRACE_BINS = 2000
#: the orbit is drawn over the last this many revolutions of the steady window
ORBIT_REVS = 100
#: the figures of ``plots.plot_run``, in drawing order
RUN_FIGURES = ("h_min", "spectrum", "orbit", "contact_force", "meters")


def envelope_trace(t: np.ndarray, y: np.ndarray, bins: int = TRACE_BINS) -> tuple[Any, Any]:
    """(t, y) reduced to the minimum and maximum of each of ``bins`` equal bins, in time order.

    Returns the input when it has at most 2 x ``bins`` samples. Each bin contributes its two
    extremes at their own sample times, so the drawn line spans what the full trace spans.
    """
    n = t.size
    if n <= 2 * bins:
        return t, y
    k = n // bins
    m = k * bins
    yy = y[:m].reshape(bins, k)
    lo = np.argmin(yy, axis=1)
    hi = np.argmax(yy, axis=1)
    first = np.minimum(lo, hi)
    second = np.maximum(lo, hi)
    base = np.arange(bins) * k
    idx = np.empty(2 * bins, dtype=np.intp)
    idx[0::2] = base + first
    idx[1::2] = base + second
    if m < n:  # the samples after the last whole bin: their extremes, in time order
        tail = y[m:]
        ends = sorted({m + int(np.argmin(tail)), m + int(np.argmax(tail))})
        idx = np.concatenate([idx, np.array(ends, dtype=np.intp)])
    return t[idx], y[idx]


def trace_data(t: np.ndarray, y: np.ndarray) -> dict[str, np.ndarray]:
    """A trace as ``plots`` draws it: the samples of a short one, the bands of a long one.

    A short one: its samples (``t``, ``y``). A long one: the band between the extremes of each
    of :data:`TRACE_BINS` bins (``band_t``, the first time of each bin, ``band_lo``,
    ``band_hi``) and the line through the samples after the last whole bin (``t``, ``y``, from
    the last sample of that bin).
    """
    if t.size <= 2 * TRACE_BINS:
        return {"t": np.ascontiguousarray(t), "y": np.ascontiguousarray(y)}
    k = t.size // TRACE_BINS
    m = k * TRACE_BINS
    tt, yy = t[:m].reshape(TRACE_BINS, k), y[:m].reshape(TRACE_BINS, k)
    out = {"band_t": tt[:, 0].copy(), "band_lo": yy.min(axis=1), "band_hi": yy.max(axis=1)}
    if m < t.size:
        out["t"], out["y"] = t[m - 1 :].copy(), y[m - 1 :].copy()
    return out


def _window(series: Series, params: SealParameters, summary: dict[str, Any]) -> Any:
    tau = series.t * params.shaft_speed
    lo, hi = summary.get("steady_window_tau", (tau[0], tau[-1]))
    return tau, float(lo), float(hi), (tau >= lo) & (tau <= hi)


def figure_data(
    figure: str, series: Series, params: SealParameters, summary: dict[str, Any]
) -> dict[str, Any]:
    """What figure ``figure`` of :data:`RUN_FIGURES` draws of this run (``plots.draw_figure``)."""
    if figure == "meters":  # against tau, no steady window
        tau = series.t * params.shaft_speed
        return {
            "friction_torque": trace_data(tau, series.friction_torque),
            "contact_friction_torque": trace_data(tau, series.contact_friction_torque),
            "friction_power": trace_data(tau, series.friction_power),
            "leakage_ml_min": trace_data(tau, series.leakage * 6.0e7),  # m^3/s -> ml/min
            "temperature_rise": trace_data(tau, series.face_temperature - params.fluid_temperature),
            "coning_mrad": trace_data(tau, series.coning * 1e3),
        }
    tau, lo, hi, sel = _window(series, params, summary)
    if figure == "h_min":
        c0, sig = params.clearance, params.surface_sigma
        return {
            "trace": trace_data(tau, series.h_min / c0),
            "sigma_lines": {k: k * sig / c0 for k in (3, 4)},
            "window": (lo, hi),
        }
    if figure == "spectrum":
        data: dict[str, Any] = {"spectrum": None, "peaks": summary.get("spectrum_peaks", [])[:8]}
        if sel.sum() > 8:
            orders, amp = order_spectrum(
                series.gamma_xi[sel], params.sample_rate, params.shaft_speed
            )
            keep = orders <= 6.0
            data["spectrum"] = envelope_trace(orders[keep], np.maximum(amp[keep], 1e-12))
        return data
    if figure == "orbit":
        # the orbit of the last ORBIT_REVS revolutions of the window (a long window's revolutions
        # overdraw each other, at a cost that grows with the run), the Poincare points of all of it
        last = sel & (tau >= tau[sel][-1] - ORBIT_REVS * 2.0 * np.pi) if sel.any() else sel
        pts = poincare_points(series.shaft_angle[sel], series.gamma_xi[sel], series.gamma_eta[sel])
        return {
            "orbit": (series.gamma_xi[last] * 1e3, series.gamma_eta[last] * 1e3),
            "revs": min(ORBIT_REVS, (hi - lo) / (2.0 * np.pi)),
            "points": pts * 1e3 if len(pts) else None,
        }
    if figure == "contact_force":
        return {"trace": trace_data(tau, series.contact_f_z)}
    raise KeyError(f"no figure {figure!r}; figures: {', '.join(RUN_FIGURES)}")


#: the grid of the pressure maps: 360 x 40 cells (1 degree, 1/40 of the dam)
PRESSURE_THETA_LINES = 361
PRESSURE_RADIAL_LINES = 41


def pressure_fields(setup: ModelSetup, y: np.ndarray) -> tuple[np.ndarray, ...]:
    """theta, r, P_f, P_c of state ``y`` on the pressure maps' grid (``plots.draw_pressure_maps``).

    From :func:`seal_sim_pkg.core.model.pressures`; a millisecond's work, done where the run is
    (the figure workers do not import the model and its numba kernels).
    """
    from ..core.model import pressures

    theta = np.linspace(0.0, 2.0 * np.pi, PRESSURE_THETA_LINES)
    s = np.linspace(0.0, 1.0, PRESSURE_RADIAL_LINES)
    return pressures(setup, y, theta, s)
