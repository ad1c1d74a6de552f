"""Order spectra, their indicators and the Poincare return error (plain numpy/scipy, no ROS).

* :func:`order_spectra`: spectra in shaft orders of gamma_xi, gamma_eta (one-sided) and of
  gamma_xi + i gamma_eta (full spectrum: positive orders forward whirl, negative reverse), Welch's
  method on the order-domain signal (Hann, ``spectrum_revolutions`` per segment, 50 % overlap,
  amplitude-scaled: a sinusoid of amplitude A shows A);
* :func:`nonsync_fraction`, :func:`harmonic_count`: the indicators read off a spectrum;
* :func:`poincare_scatter`: how far the once-per-revolution points are from a period-k orbit.

Each is written out for the monitor's per-frame cost (docs/performance.md) and equal to the
straightforward computation (tests/test_monitor_numerics.py, tests/test_welch.py).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = [
    "Spectrum",
    "harmonic_count",
    "nonsync_fraction",
    "order_spectra",
    "poincare_scatter",
]


class Spectrum:
    """Order spectra of the tilts (one-sided) and of gamma_xi + i gamma_eta (full, whirl).

    ``full`` may be given as ``full_of``, a function that forms it: then it is formed when first
    read (the analyser forms a spectrum every frame, and only the published ones need it).
    """

    __slots__ = ("_full", "_full_of", "full_orders", "gamma_eta", "gamma_xi", "orders", "t")

    def __init__(
        self,
        orders: np.ndarray,
        gamma_xi: np.ndarray,
        gamma_eta: np.ndarray,
        full_orders: np.ndarray,
        full: np.ndarray | None = None,
        t: float = math.nan,
        *,
        full_of: Callable[[], np.ndarray] | None = None,
    ) -> None:
        if (full is None) == (full_of is None):
            raise ValueError("give full or full_of")
        self.orders = orders  #: one-sided orders 0..max (for gamma_xi, gamma_eta)
        self.gamma_xi = gamma_xi  #: amplitude (rad)
        self.gamma_eta = gamma_eta
        self.full_orders = full_orders  #: -max..max
        self._full = full
        self._full_of = full_of
        self.t = t  #: data time of the last sample used (s)

    @property
    def full(self) -> np.ndarray:
        """Amplitude of gamma_xi + i gamma_eta (rad) at ``full_orders``; > 0 forward whirl."""
        if self._full is None:
            assert self._full_of is not None
            self._full, self._full_of = self._full_of(), None
        return self._full

    @full.setter
    def full(self, value: np.ndarray) -> None:
        self._full, self._full_of = value, None

    def __repr__(self) -> str:
        return f"Spectrum(t={self.t!r}, orders={self.orders.size}, full={self.full_orders.size})"

    def __reduce__(self) -> tuple[type[Spectrum], tuple[Any, ...]]:
        # pickled and copied with its full spectrum formed (the function that forms it is not)
        args = (self.orders, self.gamma_xi, self.gamma_eta, self.full_orders, self.full, self.t)
        return (Spectrum, args)


def order_spectra(
    x: np.ndarray, y: np.ndarray, samples_per_rev: int, revs_per_segment: int
) -> Spectrum:
    """Amplitude spectra in shaft orders of order-domain tilts (Welch, Hann, amplitude scaling)."""
    sp = _order_spectra(x, y, samples_per_rev, revs_per_segment)
    sp.full  # noqa: B018 (formed now: the caller may change x and y after)
    return sp


def _order_spectra(
    x: np.ndarray, y: np.ndarray, samples_per_rev: int, revs_per_segment: int
) -> Spectrum:
    """:func:`order_spectra` with the full spectrum formed when first read.

    ``x`` and ``y`` must then stay as they are (the analyser's order-domain buffers are never
    changed).
    """
    # scipy.signal.welch(z, fs=samples_per_rev, window="hann", nperseg=nper, noverlap=nper // 2,
    # detrend="constant", scaling="spectrum") written out: equal to rounding (1e-16 of the
    # peak; tests/test_welch.py). The window, the segments' indices and the orders are the same
    # for every frame (_welch_layout); what is left is a dozen numpy calls: 60 us a frame here
    # where scipy.signal.welch took 600 us and the first written-out form (window and indices
    # formed per call) 210 us. The transforms are numpy.fft's: the same pocketfft as scipy.fft's
    # (equal to the last bit, tests/test_monitor_numerics.py) without scipy's backend dispatch,
    # 7 us a call here
    xy = np.empty((2, x.shape[-1]))
    xy[0], xy[1] = x, y
    return _order_spectra_rows(xy, samples_per_rev, revs_per_segment)


def _order_spectra_rows(xy: np.ndarray, samples_per_rev: int, revs_per_segment: int) -> Spectrum:
    """:func:`_order_spectra` of the tilts as the two rows of ``xy`` (gamma_xi, gamma_eta).

    The analyser's order-domain buffer is such an array: read as it is, not copied into one.
    """
    win, seg_index, f, one_sided, ff, order = _welch_layout(
        samples_per_rev, revs_per_segment, xy.shape[-1]
    )
    nseg = seg_index.shape[0]

    def power(z: np.ndarray, onesided: bool) -> np.ndarray:
        # np.take, not z[..., seg_index]: on the 2-row (gamma_xi, gamma_eta) array that fancy
        # index comes back with the rows innermost in memory, and each operation after it on that
        # layout cost 5x. On it the segment mean was a plain running sum (not numpy's pairwise
        # one): kept, as the last of np.cumsum, so that the spectra stay equal to the last bit
        seg = z.take(seg_index, axis=-1)
        if onesided:
            # (in place: the same operations without two arrays of the segments' size)
            seg -= (_running_sums(seg) / seg.shape[-1])[..., None]
            seg *= win
            spec = np.fft.rfft(seg, axis=-1)
            sq = spec.real**2
            sq += spec.imag**2
            # the mean over the segments as np.mean forms it (the sum over their count)
            p = np.add.reduce(sq, axis=-2)  # sq.sum(axis=-2)
            p /= nseg
            p[..., one_sided] *= 2.0
            return p
        seg = (seg - seg.mean(axis=-1, keepdims=True)) * win
        spec = np.fft.fft(seg, axis=-1)
        return (spec.real**2 + spec.imag**2).sum(axis=-2) / nseg

    pxy = power(xy, True)
    # 'spectrum' scaling gives the mean square per bin: a one-sided sinusoid of amplitude A has
    # A^2 / 2 in its bin, a complex exponential of amplitude A has A^2 (both tilts at once)
    amp = 2.0 * pxy
    np.sqrt(amp, out=amp)
    amp[:, 0] = np.sqrt(pxy[:, 0])
    return Spectrum(
        f.copy(),
        amp[0],
        amp[1],
        ff.copy(),
        full_of=lambda: np.asarray(np.sqrt(power(xy[0] + 1j * xy[1], False)[order])),
    )


def _running_sums(seg: np.ndarray) -> np.ndarray:
    """``seg.cumsum(axis=-1)[..., -1]``: each row's plain running sum (not numpy's pairwise).

    The same additions in the same order, by np.einsum over a strided copy of the rows: on an
    axis that is not contiguous its sum is the plain loop ``acc += x`` from 0.0 (numpy's
    einsum_sumprod, "outstride0"; on a contiguous one it would use several accumulators, and
    np.add.reduce is pairwise on any axis), where the cumsum ran through memory one row at a
    time, each addition waiting on the one stored before. 6 us for the 8 segments of 512 where
    the cumsum took 16 us (measured on this machine; tests/test_monitor_numerics.py compares
    the two). Equal but for a row of -0.0 alone (its sum is 0.0 here, -0.0 there): a segment's
    mean is then a zero either way, and its power the same zeros.
    """
    strided = np.empty((*seg.shape, 2))[..., 0]  # every other double: a stride of 16 bytes
    strided[...] = seg
    return np.asarray(np.einsum("...i->...", strided))


def periodic_hann(n: int) -> np.ndarray:
    """``scipy.signal.windows.hann(n, sym=False)``, the same operations (equal to the last bit).

    Written out because importing scipy.signal (with scipy.stats, optimize, interpolate and
    special, which it imports) took 0.45 s of every monitor process's start, for this window
    alone (tests/test_monitor_numerics.py compares the two). scipy forms it as the general
    cosine window [0.5, 0.5] on n + 1 points, the last dropped.
    """
    if n <= 1:
        return np.ones(n)
    fac = np.linspace(-np.pi, np.pi, n + 1)
    w = np.zeros(n + 1)
    for k, a in enumerate((0.5, 0.5)):
        w += a * np.cos(k * fac)
    return w[:-1]


@functools.lru_cache(maxsize=8)
def _welch_layout(
    samples_per_rev: int, revs_per_segment: int, length: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, slice, np.ndarray, np.ndarray]:
    """What order_spectra's Welch takes from its sizes alone, formed once per layout.

    The normalised Hann window, the segments' sample indices (50 % overlap), the one-sided orders
    and the bins doubled in the one-sided power, the full orders sorted and their sort order.
    """
    nper = samples_per_rev * revs_per_segment
    step = nper - nper // 2
    win = periodic_hann(nper)
    win /= win.sum()
    nseg = (length - nper) // step + 1
    seg_index = np.arange(nper)[None, :] + step * np.arange(nseg)[:, None]
    f = np.fft.rfftfreq(nper, 1.0 / samples_per_rev)
    one_sided = slice(1, -1 if nper % 2 == 0 else None)
    ff = np.fft.fftfreq(nper, 1.0 / samples_per_rev)
    order = np.argsort(ff)
    for a in (win, seg_index, f, ff, order):
        a.flags.writeable = False
    return win, seg_index, f, one_sided, ff[order], order


def nonsync_fraction(
    orders: np.ndarray, amp: np.ndarray, revs_per_segment: int, min_order: float = 0.25
) -> float:
    """Energy at orders > min_order away from integer orders, over all energy at orders > min_order.

    "At an integer order" = within 1.5 bins (Hann main lobe) of it.
    """
    sel, far = _nonsync_layout(orders.tobytes(), revs_per_segment, min_order)
    return _nonsync_of(sel, far, amp)


def _nonsync_of(sel: np.ndarray, far: np.ndarray, amp: np.ndarray) -> float:
    """:func:`nonsync_fraction` on its layout (:func:`_nonsync_layout`)."""
    e = amp[sel] ** 2
    total = float(np.add.reduce(e))
    if total <= 0.0:
        return 0.0
    return float(np.add.reduce(e[far]) / total)


@functools.lru_cache(maxsize=16)
def _nonsync_layout(
    orders_bytes: bytes, revs_per_segment: int, min_order: float
) -> tuple[np.ndarray, np.ndarray]:
    """The bins above ``min_order`` and, among those, the ones away from integer orders.

    The same for every spectrum of one layout: formed once, not per frame.
    """
    orders = np.frombuffer(orders_bytes)
    sel = orders > min_order
    dist = np.abs(orders[sel] - np.rint(orders[sel]))
    near = dist <= 1.5 / revs_per_segment + 1e-9
    return np.flatnonzero(sel), np.flatnonzero(~near)


def harmonic_count(
    orders: np.ndarray, amp: np.ndarray, threshold: float, max_harmonic: int = 20
) -> int:
    """Integer orders 2..max_harmonic with amplitude above ``threshold`` x the order-1 amplitude.

    The amplitude at order k: the largest of the bin nearest k and its two neighbours (0 when
    no bin is within half an order of k).
    """
    window, found, counted = _harmonic_layout(orders.tobytes(), max_harmonic)
    return _harmonic_count_of(window, found, counted, amp, threshold)


def _harmonic_count_of(
    window: np.ndarray,
    found: tuple[bool, ...],
    counted: tuple[bool, ...],
    amp: np.ndarray,
    threshold: float,
) -> int:
    """:func:`harmonic_count` on its layout (:func:`_harmonic_layout`).

    The windows' maxima as Python floats and the 20 orders' tests on them in a loop: the same
    comparisons as numpy's elementwise ones (np.where, >, &, count_nonzero), 2 us where those
    took 5 us (measured on this machine).
    """
    peaks = np.maximum.reduce(amp.take(window), axis=1).tolist()  # orders 1..max_harmonic
    at = [p if f else 0.0 for p, f in zip(peaks, found, strict=True)]
    a1 = at[0]
    if a1 <= 0.0:
        return 0
    limit = threshold * a1
    return sum(1 for a, c in zip(at[1:], counted, strict=True) if c and a > limit)


@functools.lru_cache(maxsize=16)
def _harmonic_layout(
    orders_bytes: bytes, max_harmonic: int
) -> tuple[np.ndarray, tuple[bool, ...], tuple[bool, ...]]:
    """Per order 1..max_harmonic, formed once per layout: the bins of its window.

    The window: the nearest bin (the first of equals) and its neighbours, repeated at the ends;
    with whether the nearest is within half an order, and (orders 2..) whether it is counted at
    all (k <= the highest order).
    """
    orders = np.frombuffer(orders_bytes)
    ks = np.arange(1, max_harmonic + 1)
    nearest = np.array([int(np.argmin(np.abs(orders - k))) for k in ks], dtype=np.intp)
    last = orders.size - 1
    window = np.column_stack((np.maximum(nearest - 1, 0), nearest, np.minimum(nearest + 1, last)))
    found = np.abs(orders[nearest] - ks) < 0.5
    return window, tuple(found.tolist()), tuple((ks[1:] <= orders[-1]).tolist())


@functools.lru_cache(maxsize=8)
def spectrum_indicator_layout(
    samples_per_rev: int, revs_per_segment: int, max_harmonic: int = 20, min_order: float = 0.25
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, tuple[bool, ...], tuple[bool, ...]]]:
    """The layouts of :func:`nonsync_fraction` and :func:`harmonic_count` for these sizes.

    On the orders of :func:`order_spectra` (the same for every spectrum of these sizes), formed
    once: the analyser reads them without forming the orders' bytes every frame.
    """
    f = _welch_layout(samples_per_rev, revs_per_segment, samples_per_rev * revs_per_segment)[2]
    return (
        _nonsync_layout(f.tobytes(), revs_per_segment, min_order),
        _harmonic_layout(f.tobytes(), max_harmonic),
    )


def poincare_scatter(points: np.ndarray, orbit_size: float, max_period: int = 8) -> float:
    """Best return error over periods 1..max_period: RMS |p[i+k] - p[i]| / orbit size.

    ``orbit_size``: peak-to-peak extent of the tilt orbit over the same revolutions (rad;
    floored at 1e-9). ~0 for periodic and period-k motion, several % and more for
    aperiodic motion.
    """
    # min_k (rms_k / scale) is (min_k rms_k) / scale exactly: division by a positive number is
    # monotonic in floating point
    return _best_return_rms(points, max_period) / max(float(orbit_size), 1e-9)


def _best_return_rms(points: np.ndarray, max_period: int = 8) -> float:
    """Min over k = 1..max_period of RMS |p[i+k] - p[i]| (nan with < max_period + 2 points).

    The loop over k of np.sqrt(np.mean(np.sum(d * d, axis=1))), its differences and squares
    formed for all k at once (the same values), each k's mean over its own row. The points'
    coordinates are gathered by ``take`` from the flat (C-order) points, and the sum of a
    difference's two squares is their one addition (what the sum over that axis of two is).
    Row k - 1 holds the n - k pairs of period k, then zeros (pairs of the zeros after the
    points): when numpy's pairwise sum adds those zeros only after every pair
    (:func:`_return_index`), one sum over the rows gives each row's own sum, to the bit (one
    numpy call, 2 us, where the sums row by row took 9 us; measured on this machine).
    """
    n = len(points)
    if n < max_period + 2:
        return math.nan
    hi, lo, whole_rows = _return_index(n, max_period)
    flat = np.empty(2 * n + 2)
    flat[: 2 * n].reshape(n, 2)[...] = points
    flat[2 * n :] = 0.0
    d = flat.take(hi) - flat.take(lo)
    d *= d
    d2 = d[..., 0] + d[..., 1]
    if whole_rows:
        sums = np.add.reduce(d2, axis=1).tolist()
    else:
        sums = [float(d2[k - 1, : n - k].sum()) for k in range(1, max_period + 1)]
    best = math.inf
    for k in range(1, max_period + 1):
        best = min(best, math.sqrt(sums[k - 1] / (n - k)))
    return best


@functools.lru_cache(maxsize=8)
def _return_index(n: int, max_period: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """Row k - 1: the indices of p[i + k] and p[i], i < n - k, then of the zeros after p.

    As indices of the two coordinates in the flat (C-order) n x 2 points with two zeros after
    them: (max_period, n - 1, 2). With whether a row's sum over all n - 1 is its sum over its
    n - k pairs, to the bit: numpy's pairwise sum of m <= 128 values adds blocks of 8 into 8
    accumulators and the m % 8 left over one by one after (fewer than 8: one by one), so the
    zeros after the pairs are added last, to a sum that is not -0.0 (of squares), when every
    row's n - k has the (n - 1)'s number of whole blocks.
    """
    i = np.arange(n - 1)
    k = np.arange(1, max_period + 1)[:, None]
    used = i[None, :] < n - k
    hi = np.where(used, i[None, :] + k, n)  # the zeros: "point" n
    lo = np.where(used, i[None, :], n)
    xy = np.arange(2)
    whole = n - 1 <= 128 and (n - max_period) // 8 == (n - 1) // 8
    return 2 * hi[..., None] + xy, 2 * lo[..., None] + xy, whole
