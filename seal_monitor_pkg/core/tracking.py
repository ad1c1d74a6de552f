"""Computed order tracking: the shaft angle, the order domain, its spectra and Poincare points.

Two stages:

* :class:`ShaftAngle` (a check stage: it decides whether the keyphasor is lost, and so whether a
  frame is analysed): the keyphasor's wrapped angle unwrapped across frames, the order-domain
  angles 2 pi j / ``samples_per_revolution`` each frame reaches, the revolutions (the angles
  2 pi k) and the time of the last one, the shaft speed. What it yields for a frame is an
  :class:`AngleTrack`.
* :class:`OrderTracker`: the tilts resampled at those angles (so speed changes are handled), the
  order-domain buffer of the last ``spectrum_averages`` half-overlapping segments, the
  once-per-revolution (Poincare) points, and what is formed from them per frame: the order
  spectra (:func:`~seal_monitor_pkg.core.spectra.order_spectra`), ``nonsync_fraction``,
  ``harmonic_count`` and ``poincare_scatter``.

The resampling is a cubic spline in angle: linear interpolation would attenuate order k by
~(2 pi k / N)^2 / 8 at N samples per revolution (0.6 % at order 3 and 71 samples/rev); scipy's
CubicSpline, written out (:func:`~seal_monitor_pkg.core.numerics.not_a_knot_spline`). Plain
numpy/scipy, no ROS.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .numerics import not_a_knot_spline, not_a_knot_value, spline_at, spline_slopes, spline_value_at
from .settings import MonitorSettings
from .spectra import (
    Spectrum,
    _best_return_rms,
    _harmonic_count_of,
    _nonsync_of,
    _order_spectra_rows,
    _welch_layout,
    harmonic_count,
    nonsync_fraction,
    spectrum_indicator_layout,
)

__all__ = ["AngleTrack", "OrderTracker", "SegmentSpectra", "ShaftAngle"]

TWO_PI = 2.0 * math.pi


@dataclass(slots=True)
class AngleTrack:
    """One frame's shaft angle as the order tracking resamples it, with the frame's film.

    The samples carry the previous frame's last :data:`ShaftAngle.OVERLAP` samples first
    (``overlap`` of them; none when the tracking restarted at this frame), so the spline runs on
    across frames.
    """

    #: 4 x K: the unwrapped shaft angle (rad; the spline's knots, increasing but for standstill),
    #: gamma_xi and gamma_eta (rad) of the samples, and the film thickness the film margin is read
    #: from (m; NaN where not measured: set by the check stages). One array: one to hand to
    #: another process
    samples: np.ndarray
    overlap: int  #: samples of the previous frame first
    first: int  #: order-domain index of the first angle to resample at (2 pi first / N)
    last: int  #: of the last (first - 1: the frame reaches none)
    monotone: bool  #: the angle increases throughout (else linear, on the increasing pieces)
    fresh: bool  #: the tracking (re)started at this frame: nothing before it continues
    #: the spline's slopes of gamma_xi and gamma_eta (numerics.spline_slopes), when the check
    #: stage solved them with the sample times' (not handed to another process: solved again)
    spline: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @property
    def knots(self) -> np.ndarray:
        """The unwrapped shaft angle of the samples (rad)."""
        return self.samples[0]

    @property
    def rows(self) -> np.ndarray:
        """gamma_xi and gamma_eta at the knots (2 x K, rad)."""
        return self.samples[1:3]

    @property
    def film(self) -> np.ndarray:
        """The frame's film thickness (m, per sample of the frame; NaN: not measured)."""
        return self.samples[3, self.overlap :]

    def __reduce__(self) -> tuple[type[AngleTrack], tuple[Any, ...]]:
        fields = (self.samples, self.overlap, self.first, self.last, self.monotone, self.fresh)
        return (AngleTrack, fields)


class ShaftAngle:
    """The shaft angle across frames: unwrapping, order-domain angles, revolutions, speed."""

    #: samples of the previous frame kept as overlap for the interpolating spline
    OVERLAP = 4

    def __init__(self, samples_per_revolution: int) -> None:
        self.samples_per_revolution = samples_per_revolution
        #: the previous frame's last samples: rows unwrapped angle, gamma_xi, gamma_eta, film, t
        self._last: np.ndarray | None = None
        self._next: int | None = None  # the order-domain index of the next angle to reach
        #: data time of the last revolution (the start of the tracking before the first one)
        self.last_revolution_t: float | None = None
        self.revolutions = 0
        self.shaft_speed = math.nan  #: rad/s over the last frame

    def restart(self) -> None:
        """Restart the tracking (after a gap, bad data, a lost keyphasor): no continuity."""
        self._last = None
        self._next = None

    def keyphasor_lost(self, t_end: float, timeout_s: float) -> str | None:
        """Why the keyphasor is lost at data time ``t_end`` (no revolution for ``timeout_s``)."""
        if self.last_revolution_t is not None and t_end - self.last_revolution_t > timeout_s:
            return f"keyphasor lost: no revolution for {t_end - self.last_revolution_t:.2f} s"
        return None

    def track(
        self,
        t: np.ndarray,
        ang_wrapped: np.ndarray,
        gxi: np.ndarray,
        geta: np.ndarray,
        increments: np.ndarray | None = None,
    ) -> AngleTrack:
        """One frame's samples: its :class:`AngleTrack`; revolutions and speed counted.

        ``increments``: ``ang_wrapped``'s own increments wrapped as here
        (:meth:`~.frame.Frame.angle_increments`, which the data-quality test formed), if at hand.
        """
        n = t.size
        fresh = self._last is None
        if self._last is None:
            ang = np.unwrap(ang_wrapped)
            k = 0
            samples = np.empty((5, n))  # the unwrapped angle, the spline's curves, film, t
        else:
            prev = self._last  # the previous frame's tail
            # continue the unwrapped angle: per-sample increments wrapped to (-pi, pi]
            # (np.diff of [a_prev[-1] % 2 pi, *ang_wrapped], written out)
            d = np.empty(n)
            if increments is None:
                d[0] = ang_wrapped[0] - prev[0, -1] % TWO_PI
                d[1:] = ang_wrapped[1:] - ang_wrapped[:-1]
                d = (d + math.pi) % TWO_PI - math.pi
            else:  # the same operations, the first on Python floats (whose % is np.mod's)
                d0 = float(ang_wrapped[0]) - float(prev[0, -1]) % TWO_PI
                d[0] = (d0 + math.pi) % TWO_PI - math.pi
                d[1:] = increments
            k = prev.shape[1]
            samples = np.empty((5, k + n))
            samples[:, :k] = prev
            # the previous angle plus the running sum, formed in its row
            ang = np.add.accumulate(d, out=samples[0, k:])  # d.cumsum()
            ang += prev[0, -1]
        samples[0, k:], samples[1, k:], samples[2, k:], samples[4, k:] = ang, gxi, geta, t
        samples[3, k:] = math.nan
        self._last = samples[:, -self.OVERLAP :].copy()
        aa, tt = samples[0], samples[4]
        # the ends as Python floats: the same IEEE operations as on numpy's scalars
        a_first, a_last, t_first, t_last = float(aa[0]), float(aa[-1]), float(tt[0]), float(tt[-1])
        if aa.size > 1 and t_last > t_first:
            self.shaft_speed = (a_last - a_first) / (t_last - t_first)
        spr = self.samples_per_revolution
        dtheta = TWO_PI / spr
        if self._next is None:
            self._next = math.ceil(a_first / dtheta - 1e-9)
            if self.last_revolution_t is None:
                self.last_revolution_t = t_first
        first = self._next
        j1 = math.floor(a_last / dtheta + 1e-9)
        inc = aa[1:] - aa[:-1]
        monotone = bool(np.minimum.reduce(inc) > 0.0) if inc.size else False
        track = AngleTrack(samples[:4], k, first, j1, monotone, fresh)
        if j1 < first:
            return track
        solved = None
        if monotone:
            # one solve of the spline for the tilts and the sample times (the order tracking
            # resamples the tilts on it, the revolutions' times are read from it): each curve's
            # slopes the bits of its own solve, one tridiagonal system formed, not two
            solved = spline_slopes(aa, samples[[1, 2, 4]], inc)
            if solved is not None:
                sol, slope, dx = solved
                track.spline = (sol[:2], slope[:2], dx)
        # the revolutions: the order-domain indices j (first <= j <= j1) with j % spr == 0,
        # first + range((-first) % spr, j1 - first + 1, spr) (counted, not formed)
        revs = range((-first) % spr, j1 - first + 1, spr)
        if revs:
            self.revolutions += len(revs)
            # the time of the last one, from the spline (or the pieces) the tilts are resampled
            # on: the same values as resampling t with them (each curve is solved on its own)
            theta = (first + revs[-1]) * dtheta
            if solved is not None:
                sol, slope, dx = solved
                self.last_revolution_t = spline_value_at(aa, tt, (sol[2], slope[2], dx), theta)
            elif monotone:
                self.last_revolution_t = not_a_knot_value(aa, tt, theta)
            else:
                self.last_revolution_t = float(
                    resample(track, tt[None, :], np.array([theta]))[0, 0]
                )
        self._next = j1 + 1
        return track


def resample(track: AngleTrack, curves: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``curves`` (m x knots) at the angles ``theta``: the spline, or linear at standstill.

    At standstill or reverse rotation within the frame: linear, on the increasing pieces only.
    """
    aa = track.knots
    if track.monotone:
        return not_a_knot_spline(aa, curves, theta)
    inc = aa[1:] - aa[:-1]
    keep = np.concatenate(([True], inc > 0.0))
    return np.array([np.interp(theta, aa[keep], row[keep]) for row in curves])


class OrderTracker:
    """The tilts in the order domain: the buffer, the Poincare points, spectra and indicators.

    Fed each analysed frame's :class:`AngleTrack` (:meth:`add`), restarted with the tracking
    (:meth:`restart`). What is formed per frame (:meth:`indicators`) reads the buffer as a
    whole; it changes only by whole samples appended and the oldest dropped, so a spectrum that
    updates its segments as they complete instead (a faster monitor) is a change inside this
    class: :meth:`add` and :meth:`indicators`.
    """

    def __init__(self, settings: MonitorSettings) -> None:
        s = self.settings = settings
        # spectrum_averages segments of spectrum_revolutions with 50 % overlap
        n_keep = s.samples_per_revolution * s.spectrum_revolutions * (s.spectrum_averages + 1) // 2
        self._od_cap = max(n_keep, s.samples_per_revolution * s.spectrum_revolutions)
        #: order-domain (gxi, geta) as two rows, the last _od_cap samples
        self._od = np.empty((2, 0))
        #: once-per-revolution points (gxi, geta), the last poincare_points
        self._poincare = np.empty((0, 2))
        #: changes with every change of the Poincare points (what is derived from them is cached)
        self._poincare_version = 0
        self._poincare_cache: tuple[int, float] | None = None
        #: the last spectrum formed (None before the buffer holds a segment)
        self.spectrum: Spectrum | None = None

    def restart(self) -> None:
        """Forget the order-domain buffer and the Poincare points (the spectrum is kept)."""
        self._od = np.empty((2, 0))
        self._poincare = np.empty((0, 2))
        self._poincare_version += 1

    def add(self, track: AngleTrack) -> None:
        """Resample a frame's tilts at the order-domain angles it reaches; keep the revolutions'."""
        s = self.settings
        if track.fresh:
            self.restart()
        first, last = track.first, track.last
        if last < first:
            return
        spr = s.samples_per_revolution
        theta = np.arange(first, last + 1) * (TWO_PI / spr)
        if track.spline is not None:  # solved by the check stage (ShaftAngle.track)
            ox, oy = spline_at(track.knots, track.rows, track.spline, theta)
        else:
            ox, oy = resample(track, track.rows, theta)
        # the buffer's last _od_cap samples of the old ones and the new: the old ones that stay
        # copied, not all of them
        n_old, m = self._od.shape[1], theta.size
        keep = max(0, min(n_old, self._od_cap - m))
        od = np.empty((2, keep + m))
        od[:, :keep] = self._od[:, n_old - keep :]
        od[0, keep:], od[1, keep:] = ox, oy
        self._od = od[:, -self._od_cap :]
        # the revolutions' samples: every spr-th from the first whole revolution (a slice)
        revs = slice((-first) % spr, None, spr)
        n_revs = len(range(theta.size)[revs])
        if n_revs:
            pts = np.empty((self._poincare.shape[0] + n_revs, 2))
            pts[: self._poincare.shape[0]] = self._poincare
            pts[self._poincare.shape[0] :, 0] = ox[revs]
            pts[self._poincare.shape[0] :, 1] = oy[revs]
            self._poincare = pts[-s.poincare_points :]
            self._poincare_version += 1

    def indicators(self, t_end: float) -> dict[str, float]:
        """The indicators the buffer gives at the frame ending at ``t_end``; the spectrum formed.

        ``nonsync_fraction`` and ``harmonic_count`` once the buffer holds a segment,
        ``poincare_scatter`` once there are enough points (16, or ``poincare_points``) and a
        revolution of buffer; the indicators not formed are left out (they keep their values).
        """
        s = self.settings
        out: dict[str, float] = {}
        od = self._od
        if od.shape[1] >= s.samples_per_revolution * s.spectrum_revolutions:
            # the full (whirl) spectrum formed when read: the node publishes a few a second
            # (the buffer is never changed in place: a new array each frame)
            sp = _order_spectra_rows(od, s.samples_per_revolution, s.spectrum_revolutions)
            sp.t = t_end
            self.spectrum = sp
            amp = np.hypot(sp.gamma_xi, sp.gamma_eta)
            # nonsync_fraction and harmonic_count on their layouts for these sizes
            (sel, far), (window, found, counted) = spectrum_indicator_layout(
                s.samples_per_revolution, s.spectrum_revolutions
            )
            out["nonsync_fraction"] = _nonsync_of(sel, far, amp)
            out["harmonic_count"] = float(
                _harmonic_count_of(window, found, counted, amp, s.harmonic_threshold)
            )
        self._poincare_scatter(out)
        return out

    def _poincare_scatter(self, out: dict[str, float]) -> None:
        """``poincare_scatter`` into ``out`` once there are enough points and a revolution."""
        s = self.settings
        if (
            len(self._poincare) >= min(s.poincare_points, 16)
            and self._od.shape[1] >= s.samples_per_revolution
        ):
            # poincare_scatter(points, orbit size), its part from the points formed once per set
            # of points
            rms = self._from_poincare(_best_return_rms)
            out["poincare_scatter"] = rms / max(float(self.orbit_size() or 0.0), 1e-9)

    def poincare_points(self) -> np.ndarray:
        """The kept once-per-revolution tilt points (gamma_xi, gamma_eta), shape (K, 2)."""
        return self._poincare.copy()

    def _from_poincare(self, derive: Callable[[np.ndarray], float]) -> float:
        """``derive(points)``, formed once per set of Poincare points.

        They change about once a revolution; the frames between reuse it.
        """
        hit = self._poincare_cache
        if hit is None or hit[0] != self._poincare_version:
            hit = self._poincare_cache = (self._poincare_version, derive(self._poincare))
        return hit[1]

    def orbit_size(self) -> float | None:
        """Peak-to-peak extent of the order-domain tilt orbit in the buffer (rad), None if empty."""
        od = self._od
        if not od.shape[1]:
            return None
        # np.max(np.ptp(od, axis=1)), written out (ptp is max - min), the two rows' on Python
        # floats (numpy's maximum of the two: a NaN carried through)
        hi, lo = np.maximum.reduce(od, axis=1), np.minimum.reduce(od, axis=1)
        (hi_x, hi_y), (lo_x, lo_y) = hi.tolist(), lo.tolist()
        px, py = hi_x - lo_x, hi_y - lo_y
        return px if px != px or px >= py else py


class SegmentSpectra(OrderTracker):
    """:class:`OrderTracker` with its spectra formed as segments complete, not every frame.

    The order-domain samples since the tracking (re)started are cut into segments of
    ``spectrum_revolutions`` with 50 % overlap on a fixed grid (segment k starts at sample
    k * step); each segment's power is formed once, when its last sample arrives, and the
    spectrum is the mean of the last ``spectrum_averages`` of them (Welch over those segments,
    as :func:`~seal_monitor_pkg.core.spectra.order_spectra` forms it on their samples). The
    indicators read from the spectrum change only when a segment completes.

    Not the monitor's default: :class:`OrderTracker` forms the spectrum every frame over the
    segments that end at the frame's last sample, so this one's spectra lag those by up to a
    segment step (half a segment: 4 revolutions at the default settings) and its indicators
    differ frame by frame (docs/performance.md, "Spectra as segments complete").
    """

    def __init__(self, settings: MonitorSettings) -> None:
        super().__init__(settings)
        self._restart_segments()

    def _restart_segments(self) -> None:
        self._seg_done = 0  #: segments formed since the restart
        self._total = 0  #: order-domain samples since the restart
        #: the last spectrum_averages segments: their one-sided power (2 x bins), their samples
        self._seg_power: list[np.ndarray] = []
        self._seg_rows: list[np.ndarray] = []
        self._formed: dict[str, float] = {}

    def restart(self) -> None:
        """Forget the buffer, the Poincare points and the segments (the spectrum is kept)."""
        super().restart()
        self._restart_segments()

    def add(self, track: AngleTrack) -> None:
        """As :meth:`OrderTracker.add`; each segment that completes has its power formed."""
        if track.fresh:
            self.restart()
        super().add(track)
        if track.last < track.first:
            return
        s = self.settings
        self._total += track.last - track.first + 1
        spr, revs = s.samples_per_revolution, s.spectrum_revolutions
        nper = spr * revs
        step = nper - nper // 2
        win, _, _, one_sided, _, _ = _welch_layout(spr, revs, nper)
        while self._seg_done * step + nper <= self._total:
            after = self._total - (self._seg_done * step + nper)  # samples past its end
            stop = self._od.shape[1] - after
            self._seg_done += 1
            if stop < nper:  # a frame longer than the buffer's spare room: the segment is gone
                continue
            seg = self._od[:, stop - nper : stop].copy()
            # the segment's one-sided power as _order_spectra forms it (its running-sum mean)
            z = (seg - seg.cumsum(axis=-1)[..., -1:] / nper) * win
            spec = np.fft.rfft(z, axis=-1)
            power = spec.real**2 + spec.imag**2
            power[..., one_sided] *= 2.0
            keep = s.spectrum_averages
            self._seg_power = [*self._seg_power, power][-keep:]
            self._seg_rows = [*self._seg_rows, seg][-keep:]
            self._formed = {}

    def indicators(self, t_end: float) -> dict[str, float]:
        """As :meth:`OrderTracker.indicators`, the spectrum's part formed once per segment."""
        s = self.settings
        out: dict[str, float] = {}
        if self._seg_power:
            if not self._formed:
                self.spectrum = self._spectrum()
                sp = self.spectrum
                amp = np.hypot(sp.gamma_xi, sp.gamma_eta)
                self._formed = {
                    "nonsync_fraction": nonsync_fraction(sp.orders, amp, s.spectrum_revolutions),
                    "harmonic_count": float(harmonic_count(sp.orders, amp, s.harmonic_threshold)),
                }
            assert self.spectrum is not None
            self.spectrum.t = t_end
            out.update(self._formed)
        self._poincare_scatter(out)
        return out

    def _spectrum(self) -> Spectrum:
        """The mean of the kept segments' power as a :class:`Spectrum` (full one when read)."""
        s = self.settings
        spr, revs = s.samples_per_revolution, s.spectrum_revolutions
        nper = spr * revs
        win, _, f, _, ff, order = _welch_layout(spr, revs, nper)
        pxy = np.stack(self._seg_power).mean(axis=0)
        amp_x, amp_y = np.sqrt(2.0 * pxy[0]), np.sqrt(2.0 * pxy[1])
        amp_x[0], amp_y[0] = np.sqrt(pxy[0, 0]), np.sqrt(pxy[1, 0])
        rows = list(self._seg_rows)

        def full() -> np.ndarray:
            segs = np.stack([r[0] + 1j * r[1] for r in rows])
            z = (segs - segs.mean(axis=-1, keepdims=True)) * win
            spec = np.fft.fft(z, axis=-1)
            return np.asarray(np.sqrt((spec.real**2 + spec.imag**2).mean(axis=0)[order]))

        return Spectrum(f.copy(), amp_x, amp_y, ff.copy(), full_of=full)
