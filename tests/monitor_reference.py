"""The monitor core's numeric stages computed the straightforward way: the reference.

What the monitor computes per frame, as it was computed before it was made cheaper per frame
(scipy's CubicSpline per frame and np.unwrap for the order tracking, the Welch spectra with
their window and segments formed per call, the indicators by loops, ndimage's median filter for
the film margin, the probes' checks probe by probe, the block test with np.diff), copied from the
analyser of then and cut down to the numbers: no frame joining, no data-quality rules, no alarms
(those are compared with the monitor's recorded results instead, tests/test_monitor_frames.py).
tests/test_monitor_speed_equivalence.py runs the monitor's stages over streams and these on the
same frames (the monitor's frames, restarts and states) and requires the same numbers. Not for
use outside the tests.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping

import numpy as np
from scipy import fft as sp_fft
from scipy import interpolate, ndimage, signal

from seal_monitor_pkg.core.frame import REQUIRED_CHANNELS
from seal_monitor_pkg.core.settings import MonitorSettings

TWO_PI = 2.0 * math.pi


def block_problem(kind: str, channels: tuple[str, ...], rows) -> str | None:
    """Why a block cannot be analysed (its layout or its sample clock), or None if it can."""
    if kind not in REQUIRED_CHANNELS:
        return f"unknown stream kind {kind!r}"
    if not isinstance(rows, np.ndarray) or rows.ndim != 2:
        return f"{kind}: rows are not a 2-D array"
    if rows.shape[0] == 0:
        return f"{kind}: empty block"
    if len(channels) != rows.shape[1]:
        return f"{kind}: {len(channels)} channel names for {rows.shape[1]} columns"
    if not channels or channels[0] != "t":
        return f"{kind}: the first channel is {channels[:1]!r}, not 't'"
    if len(set(channels)) != len(channels):
        return f"{kind}: repeated channel names {channels}"
    missing = [c for c in REQUIRED_CHANNELS[kind] if c not in channels]
    if missing:
        return f"{kind}: missing channel(s) {', '.join(missing)}"
    if rows.dtype.kind not in "fiu":
        return f"{kind}: values of type {rows.dtype} are not numbers"
    t = rows[:, 0]
    if not np.all(np.isfinite(t)):
        return f"{kind}: non-finite sample times"
    if t.size > 1 and not np.all(np.diff(t) > 0.0):
        return f"{kind}: sample times do not increase"
    return None


class Spectrum:
    """Order spectra of the tilts (one-sided) and of gamma_xi + i gamma_eta (full, whirl)."""

    def __init__(self, orders, gamma_xi, gamma_eta, full_orders, full):
        self.orders, self.gamma_xi, self.gamma_eta = orders, gamma_xi, gamma_eta
        self.full_orders, self.full = full_orders, full


def order_spectra(x, y, samples_per_rev: int, revs_per_segment: int) -> Spectrum:
    """Amplitude spectra in shaft orders of order-domain tilts (Welch, Hann, amplitude scaling)."""
    nper = samples_per_rev * revs_per_segment
    step = nper - nper // 2
    win = signal.windows.hann(nper, sym=False)
    win /= win.sum()

    def welch(z, onesided: bool):
        nseg = (z.shape[-1] - nper) // step + 1
        seg = z[..., np.arange(nper)[None, :] + step * np.arange(nseg)[:, None]]
        seg = (seg - seg.mean(axis=-1, keepdims=True)) * win
        if onesided:
            spec = sp_fft.rfft(seg, axis=-1)
            p = (spec.real**2 + spec.imag**2).mean(axis=-2)
            p[..., 1 : -1 if nper % 2 == 0 else None] *= 2.0
            return sp_fft.rfftfreq(nper, 1.0 / samples_per_rev), p
        spec = sp_fft.fft(seg, axis=-1)
        return sp_fft.fftfreq(nper, 1.0 / samples_per_rev), (spec.real**2 + spec.imag**2).mean(
            axis=-2
        )

    f, pxy = welch(np.vstack((x, y)), True)
    pxx, pyy = pxy[0], pxy[1]
    ff, pzz = welch(x + 1j * y, False)
    amp_x, amp_y = np.sqrt(2.0 * pxx), np.sqrt(2.0 * pyy)
    amp_x[0], amp_y[0] = np.sqrt(pxx[0]), np.sqrt(pyy[0])
    order = np.argsort(ff)
    return Spectrum(f, amp_x, amp_y, ff[order], np.sqrt(pzz[order]))


def nonsync_fraction(orders, amp, revs_per_segment: int, min_order: float = 0.25) -> float:
    """Energy at orders > min_order away from integer orders, over all at orders > min_order."""
    sel = orders > min_order
    e = amp[sel] ** 2
    total = float(e.sum())
    if total <= 0.0:
        return 0.0
    dist = np.abs(orders[sel] - np.rint(orders[sel]))
    near = dist <= 1.5 / revs_per_segment + 1e-9
    return float(e[~near].sum() / total)


def harmonic_count(orders, amp, threshold: float, max_harmonic: int = 20) -> int:
    """Integer orders 2..max_harmonic with amplitude above ``threshold`` x the order-1 amplitude."""

    def at(k: int) -> float:
        i = int(np.argmin(np.abs(orders - k)))
        return float(amp[max(i - 1, 0) : i + 2].max()) if abs(orders[i] - k) < 0.5 else 0.0

    a1 = at(1)
    if a1 <= 0.0:
        return 0
    return sum(1 for k in range(2, max_harmonic + 1) if k <= orders[-1] and at(k) > threshold * a1)


def poincare_scatter(points, orbit_size: float, max_period: int = 8) -> float:
    """Best return error over periods 1..max_period: RMS |p[i+k] - p[i]| / orbit size."""
    if len(points) < max_period + 2:
        return math.nan
    scale = max(float(orbit_size), 1e-9)
    best = math.inf
    for k in range(1, max_period + 1):
        d = points[k:] - points[:-k]
        best = min(best, float(np.sqrt(np.mean(np.sum(d * d, axis=1)))) / scale)
    return best


def film_margin(s: MonitorSettings, h) -> tuple[float, float]:
    """(film margin in sigma, h_min / C0) of a frame's film: the minimum of its running median."""
    if h.size >= 5:
        h = np.asarray(ndimage.median_filter(h, size=5, mode="mirror"))
    return float(h.min()) / s.surface_sigma, float(h.min()) / s.clearance


class OrderTracking:
    """Computed order tracking with the buffers and indicators of one analyser, the old way."""

    OVERLAP = 4

    def __init__(self, s: MonitorSettings) -> None:
        self.s = s
        n_keep = s.samples_per_revolution * s.spectrum_revolutions * (s.spectrum_averages + 1) // 2
        self._od_cap = max(n_keep, s.samples_per_revolution * s.spectrum_revolutions)
        self.last_rev_t: float | None = None
        self.revolutions = 0
        self.shaft_speed = math.nan
        self.spectrum: Spectrum | None = None
        self.restart()

    def restart(self) -> None:
        self._last_row = None
        self._next_order_index = None
        self.od = np.empty((0, 2))
        self.poincare: deque[tuple[float, float, float]] = deque(maxlen=self.s.poincare_points)

    def keyphasor_lost(self, t_end: float) -> bool:
        return self.last_rev_t is not None and t_end - self.last_rev_t > self.s.keyphasor_timeout_s

    def track(self, t, ang_wrapped, gxi, geta) -> None:
        s = self.s
        if self._last_row is None:
            ang = np.unwrap(ang_wrapped)
            tt, aa, xx, yy = t, ang, gxi, geta
        else:
            t_prev, a_prev, x_prev, y_prev = self._last_row
            d = np.diff(np.concatenate(([a_prev[-1] % TWO_PI], ang_wrapped)))
            d = (d + math.pi) % TWO_PI - math.pi
            ang = a_prev[-1] + np.cumsum(d)
            tt = np.concatenate((t_prev, t))
            aa = np.concatenate((a_prev, ang))
            xx = np.concatenate((x_prev, gxi))
            yy = np.concatenate((y_prev, geta))
        k = self.OVERLAP
        self._last_row = (t[-k:].copy(), ang[-k:].copy(), gxi[-k:].copy(), geta[-k:].copy())
        if aa.size > 1 and tt[-1] > tt[0]:
            self.shaft_speed = float((ang[-1] - aa[0]) / (tt[-1] - tt[0]))
        dtheta = TWO_PI / s.samples_per_revolution
        if self._next_order_index is None:
            self._next_order_index = math.ceil(aa[0] / dtheta - 1e-9)
            if self.last_rev_t is None:
                self.last_rev_t = float(tt[0])
        j1 = math.floor(aa[-1] / dtheta + 1e-9)
        if j1 < self._next_order_index:
            return
        js = np.arange(self._next_order_index, j1 + 1)
        theta = js * dtheta
        inc = np.diff(aa)
        if np.all(inc > 0.0):
            spl = interpolate.CubicSpline(aa, np.column_stack((xx, yy, tt)))
            oxy = spl(theta)
            ox, oy, ot_all = oxy[:, 0], oxy[:, 1], oxy[:, 2]
        else:  # standstill or reverse rotation within the frame: linear, monotone pieces only
            keep = np.concatenate(([True], inc > 0.0))
            ox = np.interp(theta, aa[keep], xx[keep])
            oy = np.interp(theta, aa[keep], yy[keep])
            ot_all = np.interp(theta, aa[keep], tt[keep])
        self.od = np.concatenate((self.od, np.column_stack((ox, oy))))[-self._od_cap :]
        revs = js % s.samples_per_revolution == 0
        if np.any(revs):
            for tk, xk, yk in zip(ot_all[revs], ox[revs], oy[revs], strict=True):
                self.poincare.append((float(tk), xk, yk))
                self.revolutions += 1
                self.last_rev_t = float(tk)
        self._next_order_index = j1 + 1

    def poincare_points(self):
        return np.array([(x, y) for _, x, y in self.poincare]).reshape(-1, 2)

    def orbit_size(self) -> float | None:
        return float(np.max(np.ptp(self.od, axis=0))) if len(self.od) else None

    def indicators(self) -> dict[str, float]:
        """The indicators formed from the buffers (those that can be), the spectrum kept."""
        s = self.s
        out: dict[str, float] = {}
        if len(self.od) >= s.samples_per_revolution * s.spectrum_revolutions:
            sp = order_spectra(
                self.od[:, 0], self.od[:, 1], s.samples_per_revolution, s.spectrum_revolutions
            )
            self.spectrum = sp
            amp = np.hypot(sp.gamma_xi, sp.gamma_eta)
            out["nonsync_fraction"] = nonsync_fraction(sp.orders, amp, s.spectrum_revolutions)
            out["harmonic_count"] = float(harmonic_count(sp.orders, amp, s.harmonic_threshold))
        if (
            len(self.poincare) >= min(s.poincare_points, 16)
            and len(self.od) >= s.samples_per_revolution
        ):
            out["poincare_scatter"] = poincare_scatter(
                self.poincare_points(), self.orbit_size() or 0.0
            )
        return out


def probe_film(
    s: MonitorSettings,
    beta: float,
    runout: float | None,
    const: Mapping[str, tuple[float, float]],
    t,
    tc: tuple[str, ...],
    tilt,
    fc: tuple[str, ...],
    film,
):
    """The probes' film and health, probe by probe: (h or None, problem, status, runout, const)."""
    const = dict(const)
    names = [c for c in fc if c.startswith("probe_")]
    if not names:
        return None, "no probe channels in the film stream", {}, runout, const
    if len(names) != len(s.probe_angles_deg):
        return (
            None,
            f"the film stream has {len(names)} probes, the monitor is set for "
            f"{len(s.probe_angles_deg)} (probe_angles_deg)",
            {},
            runout,
            const,
        )
    c0, ri, ro = s.clearance, s.inner_radius, s.outer_radius
    rp = s.probe_radius or ro
    th = np.radians(np.asarray(s.probe_angles_deg))
    g = film[:, [fc.index(n) for n in names]]
    status = dict.fromkeys(names, "ok")
    lo, hi = s.gap_ok_min_C0 * c0, s.gap_ok_max_C0 * c0
    t_end = float(t[-1])
    for k, name in enumerate(names):
        col = g[:, k]
        if not np.all(np.isfinite(col)):
            status[name] = "not OK: no reading (non-finite values)"
            const.pop(name, None)
            continue
        if float(col.min()) < lo or float(col.max()) > hi:
            v = float(col[np.argmax((col < lo) | (col > hi))])
            status[name] = f"not OK: {v:.4g} m outside its range [{lo:.3g}, {hi:.3g}] m"
            continue
        c_lo, c_hi = float(col.min()), float(col.max())
        prev = const.get(name)
        if c_lo == c_hi and prev is not None and prev[1] == c_lo:
            if t_end - prev[0] >= s.stuck_time_s:
                status[name] = f"not OK: stuck at {c_lo:.4g} m for {t_end - prev[0]:.2f} s"
        elif c_lo == c_hi:
            const[name] = (float(t[0]), c_lo)
        else:
            const.pop(name, None)
    uz = tilt[:, tc.index("u_z")]
    gx, ge = tilt[:, tc.index("gamma_xi")], tilt[:, tc.index("gamma_eta")]
    psi = tilt[:, tc.index("shaft_angle")]
    base = c0 + uz + beta * (rp - ri)
    y = g - base[:, None] - rp * (gx[:, None] * np.sin(th) - ge[:, None] * np.cos(th))
    x = -rp * np.sin(th[None, :] - psi[:, None])
    ok = np.array([status[n] == "ok" for n in names])
    tol = s.probe_consistency_C0 * c0

    def fit(use) -> float:
        xx, yy = x[:, use], y[:, use]
        return float(np.sum(xx * yy) / max(float(np.sum(xx * xx)), 1e-300))

    def deviation(r: float):
        return np.asarray(np.max(np.abs(y - r * x), axis=0))

    span = float(np.ptp(np.unwrap(psi))) if psi.size > 1 else 0.0
    if span >= TWO_PI and ok.any():
        estimate = fit(ok)
        dev = deviation(estimate)
        good = [int(i) for i in np.flatnonzero(ok)]
        if len(good) >= 3 and sum(1 for i in good if dev[i] > tol) > 1:
            found = []
            for i in good:
                use = ok.copy()
                use[i] = False
                est_k = fit(use)
                dev_k = deviation(est_k)
                if dev_k[i] > tol and all(dev_k[j] <= tol for j in good if j != i):
                    found.append(est_k)
            if len(found) == 1:
                estimate = found[0]
        runout = estimate
    if runout is not None:
        dev = deviation(runout)
        bad = [k for k in range(len(names)) if ok[k] and dev[k] > tol]
        if len(bad) == 1:
            k = bad[0]
            status[names[k]] = (
                f"not OK: {dev[k] * 1e6:.3g} um from what u_z, the tilts and the other probes imply"
            )
        elif len(bad) > 1:
            unverified = {n: (st if st != "ok" else "unverified") for n, st in status.items()}
            problem = (
                "probes disagree with the axial and tilt channels ("
                + ", ".join(names[k] for k in bad)
                + f" by more than {tol * 1e6:.3g} um): the film cannot be measured"
            )
            return None, problem, unverified, runout, const
    ok = np.array([status[n] == "ok" for n in names])
    if ok.sum() >= 3:
        design = np.column_stack(
            (np.ones(int(ok.sum())), rp * np.sin(th[ok]), -rp * np.cos(th[ok]))
        )
        coef, *_ = np.linalg.lstsq(design, g[:, ok].T, rcond=None)
        h0, a, b = coef[0] - beta * (rp - ri), coef[1], coef[2]
    elif ok.sum() == 2:
        design = np.column_stack((rp * np.sin(th[ok]), -rp * np.cos(th[ok])))
        coef = np.linalg.solve(design, (g[:, ok] - base[:, None]).T)
        h0, a, b = c0 + uz, coef[0], coef[1]
    else:
        bad_names = ", ".join(n for n in names if status[n] != "ok")
        problem = f"fewer than two probes OK ({bad_names} not OK): the film cannot be measured"
        return None, problem, status, runout, const
    gam = np.hypot(a, b)
    h = h0 + np.minimum(-ri * gam, beta * (ro - ri) - ro * gam)
    return np.asarray(h, dtype=float), None, status, runout, const
