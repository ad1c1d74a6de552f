"""Streaming seal analyser: order tracking, spectra, Poincare sampling, contact indicators, alarms.

Plain numpy/scipy, no ROS. Fed with the simulator's blocks (docs/interfaces.md), in
any interleaving of the three streams: a *frame* (one block time span) is analysed
once its tilt and film blocks (and the contact block, when that channel is in use)
are all in, so the result depends on the data only, never on arrival order -- a bag
analysed offline gives the live monitor's events.

Per frame:

* computed order tracking: the shaft angle (keyphasor, wrapped) is unwrapped and
  the tilts are resampled to ``samples_per_revolution`` points per revolution, so
  speed changes are handled; the points at angle 2 pi k are the once-per-revolution
  (Poincare) samples;
* spectra in shaft orders of gamma_xi, gamma_eta (one-sided) and of gamma_xi + i gamma_eta
  (full spectrum: positive orders forward whirl, negative reverse) by scipy.signal.welch
  on the order-domain signal (Hann, ``spectrum_revolutions`` per segment, ``spectrum_averages``
  segments, 50 % overlap, amplitude-scaled: a sinusoid of amplitude A shows A);
* indicators (seal_monitor_pkg.settings.INDICATORS) and their alarm channels;
* data quality: non-finite values, stuck channels, missing blocks, keyphasor lost.
  Bad data never raises a contact alarm: indicators are not updated and the status is STALE.

The meter stream (friction torque, face temperature; ``meters``) is optional: its blocks are
taken as they come, on their own clock, and its indicators (``torque_rise``,
``temperature_rate``) join the alarm at the next analysed frame. Without it (an old bag, a rig
without the meters) those indicators stay unset and nothing else changes: no frame waits for it.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import fft as sp_fft
from scipy import ndimage, signal

from seal_sim_pkg.interface.seal import parse_seal_values, seal_mismatches, seal_values

from .alarms import DANGER, LEVEL_NAMES, OK, STALE, AlarmChannel, AlarmEvent
from .checks import FrameAhead, frame_quality, probe_film
from .meter_checks import TemperatureCheck, coning_stepped, torque_dropped_out
from .numerics import min_of_median5, not_a_knot_spline
from .settings import INDICATORS, MonitorSettings

__all__ = [
    "SealAnalyser",
    "Spectrum",
    "Status",
    "film_shear_integral",
    "harmonic_count",
    "nonsync_fraction",
    "order_spectra",
    "poincare_scatter",
]

TWO_PI = 2.0 * math.pi

#: one block as fed: (channel names, N x C rows)
Block = tuple[tuple[str, ...], np.ndarray]
#: the blocks of one frame by stream kind ("tilt", "film", "contact")
Frame = dict[str, Block]

#: the channels each stream kind must carry after ``t`` for the analysis (docs/interfaces.md)
REQUIRED_CHANNELS = {
    "tilt": ("shaft_angle", "gamma_xi", "gamma_eta"),
    "film": ("h_min",),
    "contact": ("f_z",),
    # the meter stream (optional: the analysis of the other streams never waits for it)
    "meters": ("shaft_speed", "friction_torque", "face_temperature"),
}


def block_problem(kind: str, channels: tuple[str, ...], rows: np.ndarray) -> str | None:
    """Why a block cannot be analysed (its layout or its sample clock), or None if it can.

    Values are judged later, per frame (non-finite, out of the transducer's range, stuck).
    """
    if kind not in REQUIRED_CHANNELS:
        return f"unknown stream kind {kind!r}"
    if not isinstance(rows, np.ndarray) or rows.ndim != 2:
        return f"{kind}: rows are not a 2-D array"
    if rows.shape[0] == 0:
        return f"{kind}: empty block"
    problem = _layout_problem(kind, tuple(channels), rows.shape[1])
    if problem is not None:
        return problem
    if rows.dtype.kind not in "fiu":
        return f"{kind}: values of type {rows.dtype} are not numbers"
    t = rows[:, 0]
    # increasing with finite ends is finite throughout (a NaN or an infinity inside fails the
    # comparisons): the full test only when that does not decide, for its message
    increasing = t.size < 2 or bool((t[1:] > t[:-1]).all())
    if increasing and math.isfinite(t[0]) and math.isfinite(t[-1]):
        return None
    if not np.isfinite(t).all():
        return f"{kind}: non-finite sample times"
    if not increasing:  # np.diff(t) > 0 for finite t
        return f"{kind}: sample times do not increase"
    return None


@functools.lru_cache(maxsize=64)
def _layout_problem(kind: str, channels: tuple[str, ...], columns: int) -> str | None:
    """The channel-name tests of :func:`block_problem` (the same for every block of a layout)."""
    if len(channels) != columns:
        return f"{kind}: {len(channels)} channel names for {columns} columns"
    if not channels or channels[0] != "t":
        return f"{kind}: the first channel is {channels[:1]!r}, not 't'"
    if len(set(channels)) != len(channels):
        return f"{kind}: repeated channel names {channels}"
    missing = [c for c in REQUIRED_CHANNELS[kind] if c not in channels]
    if missing:
        return f"{kind}: missing channel(s) {', '.join(missing)}"
    return None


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


@dataclass
class Status:
    """A level with its message, data time and key-value pairs (as a DiagnosticStatus has them)."""

    level: int
    message: str
    t: float
    values: dict[str, str] = field(default_factory=dict)


# ---------------------------------------------------------------------- signal processing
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
    win, seg_index, f, one_sided, ff, order = _welch_layout(
        samples_per_rev, revs_per_segment, x.shape[-1]
    )

    def power(z: np.ndarray, onesided: bool) -> np.ndarray:
        # np.take, not z[..., seg_index]: on the 2-row (gamma_xi, gamma_eta) array that fancy
        # index comes back with the rows innermost in memory, and each operation after it on that
        # layout cost 5x. On it the segment mean was a plain running sum (not numpy's pairwise
        # one): kept, as the last of np.cumsum, so that the spectra stay equal to the last bit
        seg = z.take(seg_index, axis=-1)
        if onesided:
            seg = (seg - seg.cumsum(axis=-1)[..., -1:] / seg.shape[-1]) * win
        else:
            seg = (seg - seg.mean(axis=-1, keepdims=True)) * win
        if onesided:
            spec = np.fft.rfft(seg, axis=-1)
            p = (spec.real**2 + spec.imag**2).mean(axis=-2)
            p[..., one_sided] *= 2.0
            return p
        spec = np.fft.fft(seg, axis=-1)
        return (spec.real**2 + spec.imag**2).mean(axis=-2)

    xy = np.empty((2, x.shape[-1]))
    xy[0], xy[1] = x, y
    pxy = power(xy, True)
    pxx, pyy = pxy[0], pxy[1]
    # 'spectrum' scaling gives the mean square per bin: a one-sided sinusoid of amplitude A has
    # A^2 / 2 in its bin, a complex exponential of amplitude A has A^2.
    amp_x, amp_y = np.sqrt(2.0 * pxx), np.sqrt(2.0 * pyy)
    amp_x[0], amp_y[0] = np.sqrt(pxx[0]), np.sqrt(pyy[0])
    return Spectrum(
        f.copy(),
        amp_x,
        amp_y,
        ff.copy(),
        full_of=lambda: np.asarray(np.sqrt(power(x + 1j * y, False)[order])),
    )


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
    win = signal.windows.hann(nper, sym=False)
    win /= win.sum()
    nseg = (length - nper) // step + 1
    seg_index = np.arange(nper)[None, :] + step * np.arange(nseg)[:, None]
    f = sp_fft.rfftfreq(nper, 1.0 / samples_per_rev)
    one_sided = slice(1, -1 if nper % 2 == 0 else None)
    ff = sp_fft.fftfreq(nper, 1.0 / samples_per_rev)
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
    e = amp[sel] ** 2
    total = float(e.sum())
    if total <= 0.0:
        return 0.0
    return float(e[far].sum() / total)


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
    at = np.where(found, amp[window].max(axis=1), 0.0)  # orders 1..max_harmonic
    a1 = float(at[0])
    if a1 <= 0.0:
        return 0
    return int(np.count_nonzero(counted & (at[1:] > threshold * a1)))


@functools.lru_cache(maxsize=16)
def _harmonic_layout(
    orders_bytes: bytes, max_harmonic: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
    return window, found, ks[1:] <= orders[-1]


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
    formed for all k at once (the same values), each k's mean over its own row.
    """
    n = len(points)
    if n < max_period + 2:
        return math.nan
    hi, lo = _return_index(n, max_period)
    d = points[hi] - points[lo]
    d2 = (d * d).sum(axis=2)
    best = math.inf
    for k in range(1, max_period + 1):
        best = min(best, math.sqrt(float(d2[k - 1, : n - k].sum()) / (n - k)))
    return best


@functools.lru_cache(maxsize=8)
def _return_index(n: int, max_period: int) -> tuple[np.ndarray, np.ndarray]:
    """Row k - 1: the indices of p[i + k] and p[i], i < n - 1 (the ones past n - k unused)."""
    i = np.arange(n - 1)
    hi = np.minimum(i[None, :] + np.arange(1, max_period + 1)[:, None], n - 1)
    return hi, np.broadcast_to(i, hi.shape).copy()


# ---------------------------------------------------------------------- the analyser
class SealAnalyser:
    """Streaming analyser and alarm logic of the seal monitor (see module docstring)."""

    #: A frame whose tilt, film or contact block is missing once a later block of that stream
    #: has arrived goes on at once (each stream arrives in order: the block was lost): analysed
    #: without the contact block, dropped without tilt or film. With no later block arrived yet
    #: it waits for up to this many frames (the streams' queue depth): on a loaded machine one
    #: stream's burst can run hundreds of blocks ahead of another's, and a frame dropped or
    #: analysed without its contact force for that would delay or miss the alarms behind it
    MAX_PENDING_FRAMES = 1000
    #: the contact stream has stopped (a rig without the channel, a dead meter) when more than
    #: CONTACT_WAITING_FRAMES frames with tilt and film wait for it and no contact block came for
    #: CONTACT_SILENT_S of the caller's clock: they go on without it (offline: after
    #: MAX_PENDING_FRAMES)
    CONTACT_WAITING_FRAMES = 50
    CONTACT_SILENT_S = 0.5
    #: level changes kept for :meth:`take_changes` between two calls
    MAX_KEPT_CHANGES = 100

    def __init__(
        self, settings: MonitorSettings | None = None, use_contact_channel: bool = True
    ) -> None:
        self.settings = settings or MonitorSettings()
        self.use_contact_channel = use_contact_channel
        self.channels = {
            name: AlarmChannel(name, self.settings.setpoints(name), INDICATORS[name].unit)
            for name in INDICATORS
        }
        self.events: list[AlarmEvent] = []
        self.overall_events: list[tuple[float, int, int, str]] = []  # (t, level, previous, message)
        self._changes: list[Status] = []  # statuses of the level changes not yet taken
        #: the caller's clock at the first block and at the last contact block (None offline)
        self._first_wall_s: float | None = None
        self._contact_wall_s: float | None = None
        self._contact_stopped = False  # the contact stream stopped (until its next block)
        #: block_problem of the last block fed (None: it was usable); the offline digest reuses it
        self.last_block_problem: str | None = None
        self.reset_state()

    def reset_state(self) -> None:
        """Forget the data (buffers, tracking, indicators); alarm channels and events are kept."""
        s = self.settings
        self._pending: dict[float, Frame] = {}
        #: the previous frame's last samples (angle unwrapped; gxi, geta, t as rows), for continuity
        self._last_row: tuple[np.ndarray, np.ndarray] | None = None
        self._next_order_index: int | None = None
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
        self._last_rev_t: float | None = None
        self._last_t: float | None = None
        #: per stream: the start time of its last block (its own clock)
        self._last_key: dict[str, float] = {}
        #: blocks that came after their frame was analysed without them (or dropped)
        self.late_blocks = 0
        self._const_since: dict[str, tuple[float, float]] = {}
        self.quality = "no data"
        self.spectrum: Spectrum | None = None
        self.values: dict[str, float] = dict.fromkeys(INDICATORS, math.nan)
        self.frames = 0
        #: frames dropped because their tilt or film block never came (a subscriber that fell a
        #: whole queue behind loses blocks); the analysis goes on after them as after a gap
        self.frames_incomplete = 0
        # the data time of the last frame dropped: frames are analysed or dropped in data-time
        # order, so a block up to it that comes after all is late, not a new frame (which was
        # dropped and counted a second time)
        self._dropped_upto: float | None = None
        #: breaks in the sample clock between analysed frames (whole frames missing), and the
        #: samples they cover
        self.data_gaps = 0
        self.samples_missing = 0
        self.revolutions = 0
        self.shaft_speed = math.nan
        self.overall_level = STALE
        self.overall_message = "no data yet"
        self.t = math.nan
        #: messages that could not be used (bad layout, bad sample clock), per stream kind, and why
        self.unusable: dict[str, int] = {}
        self.last_unusable = ""
        self._unusable_since_frame = 0
        #: data-clock faults (the clock went back or repeated: a restarted source, two sources)
        self.clock_faults = 0
        #: (message, contiguous data time still to run before it clears)
        self._clock_fault: tuple[str, float] | None = None
        #: the data clocks seen lately: [end time of the last frame on it, frame count then];
        #: one normally, two while two sources stream onto the same topics
        self._tracks: list[list[float]] = []
        #: wall time (the caller's clock) of the last analysed frame, for the STALE timeout
        self.last_frame_wall_s: float | None = None
        #: the seal's sigma and C0 as its simulator reports them, when they differ from the settings
        self.seal_mismatch = ""
        #: per proximity probe: "ok" or why its transducer is not OK (in the status values)
        self.probe_status: dict[str, str] = {}
        self._probe_const: dict[str, tuple[float, float]] = {}
        #: checks of frames formed ahead (offer_ahead), by data time; the frames that took their
        #: data-quality checks and their probe checks from them
        self._ahead: dict[float, FrameAhead] = {}
        self.frames_ahead = 0
        self.probes_ahead = 0
        self._runout_estimate: float | None = None
        #: the meter stream: time of its last row, the torque-per-speed baseline, the recent
        #: (t, face temperature) rows for the rate, and the indicators' latest values
        self._meter_t: float | None = None
        self._torque_baseline: float | None = None
        self._temperature_rows: deque[tuple[float, float]] = deque()
        self._meter_values: dict[str, float] = {}
        self._meter_pending: list[tuple[tuple[str, ...], np.ndarray]] = []
        #: (t_start, t_end, shear integral or None if unusable) of the last analysed frames
        self._frame_films: deque[tuple[float, float, _LazyShear | None]] = deque(
            maxlen=self.FRAME_FILMS_KEPT
        )
        self._baseline_since: float | None = None
        self._meter_coning: float | None = None
        #: the film's shear integral of the last frame (m^2), see film_shear_integral; formed
        #: when the meter stream reads it (a bag without meters never does)
        self._shear: _LazyShear | None = None
        self.meter_blocks = 0
        #: why a meter reading is not OK (meter_checks), None while they are
        self.meter_problem: str | None = None
        self._temperature_check = TemperatureCheck(self.settings.stuck_time_s)

    @property
    def _shear_integral(self) -> float | None:
        """The film's shear integral of the last usable frame (m^2), None before one."""
        return None if self._shear is None else self._shear.value()

    def configure(self, settings: MonitorSettings) -> None:
        """New settings at run time (alarm states kept; buffers restart if their sizes change)."""
        old = self.settings
        self.settings = settings
        self._ahead.clear()  # formed with the old settings
        self._temperature_check.stuck_time_s = settings.stuck_time_s
        for name, ch in self.channels.items():
            ch.configure(settings.setpoints(name))
        sizes = (
            "samples_per_revolution",
            "spectrum_revolutions",
            "spectrum_averages",
            "poincare_points",
        )
        if any(getattr(old, k) != getattr(settings, k) for k in sizes):
            events, overall = self.events, self.overall_events
            channels = self.channels
            self.reset_state()
            self.events, self.overall_events, self.channels = events, overall, channels

    # ------------------------------------------------------------------ input
    def offer_ahead(self, key: float, ahead: FrameAhead) -> None:
        """The checks of the frame at data time ``key``, formed ahead with these settings.

        (:class:`~seal_monitor_pkg.core.checks.FramesAhead`, in the offline reader process.)
        They are taken only if the frame is formed from the same blocks and the analyser is in
        the state they were formed from; the analyser forms them itself otherwise.
        """
        if len(self._ahead) >= self.MAX_PENDING_FRAMES:  # frames never analysed (dropped)
            for k in [k for k in self._ahead if self._last_t is not None and k <= self._last_t]:
                del self._ahead[k]
            if len(self._ahead) >= self.MAX_PENDING_FRAMES:
                self._ahead.clear()
        self._ahead[key] = ahead

    def feed(
        self,
        topic: str,
        channels: tuple[str, ...],
        rows: np.ndarray,
        wall_time_s: float | None = None,
    ) -> list[AlarmEvent]:
        """Feed one block: topic is 'tilt', 'film' or 'contact'. Returns alarm events raised.

        Never raises on data: a block that cannot be used is counted (:attr:`unusable`) and
        ignored, and the STALE timeout of :meth:`check_stale` runs on, as for silence.
        ``wall_time_s`` (the caller's clock) stamps the frames it completes for that timeout.
        """
        problem = self.last_block_problem = block_problem(topic, tuple(channels), rows)
        if problem is not None:
            self.reject(topic, problem)
            return []
        channels = tuple(channels)
        if topic == "meters":
            self._buffer_meters(channels, np.asarray(rows, dtype=float))
            return []
        key = float(rows[0, 0])
        if wall_time_s is not None:
            if self._first_wall_s is None:
                self._first_wall_s = wall_time_s
            if topic == "contact":
                self._contact_wall_s = wall_time_s
        if topic == "contact":
            self._contact_stopped = False
        out: list[AlarmEvent] = []
        prev = self._last_key.get(topic)
        if prev is None or key > prev:
            if (self._last_t is not None and key <= self._last_t) or (
                self._dropped_upto is not None and key <= self._dropped_upto
            ):
                # a late block of a frame already analysed (or dropped): its stream came in
                # behind the others (a repaired sample of a reliable stream under load); the
                # frame went on without it -- not a clock fault
                self._last_key[topic] = key
                self.late_blocks += 1
                return []
        else:
            # this stream's own clock went back or repeated
            two_sources = self._continues_other_track(rows)
            if two_sources:
                message = (
                    f"two sources on the topics: data times near {key:.3f} s and "
                    f"{prev:.3f} s interleave on {topic} (a second simulator or player "
                    "on this ROS domain?)"
                )
            else:
                message = (
                    f"data clock went back from {prev:.6f} s to {key:.6f} s on {topic} "
                    "(a restarted source, or two sources on the topics?)"
                )
            if not two_sources:
                self._tracks.clear()  # a restarted source: its old clock is gone
            out += self._clock_went_back(message, key)
        self._last_key[topic] = key
        frame = self._pending.setdefault(key, {})
        if topic in frame:
            out += self._clock_went_back(
                f"two {topic} blocks for t = {key:.6f} s (two sources on the topics?)", key
            )
            frame = self._pending.setdefault(key, {})
        # a copy in column order: the analysis reads the block channel by channel (a column of
        # the row-major block is strided, and numpy's reductions across its rows cost 3x)
        frame[topic] = (channels, np.array(rows, dtype=float, copy=True, order="F"))
        for k in sorted(self._pending):
            fr = self._pending[k]
            core = "tilt" in fr and "film" in fr
            ready = core and (not self.use_contact_channel or "contact" in fr)
            overdue = len(self._pending) > self.MAX_PENDING_FRAMES
            if not ready and core:
                # the contact block is lost (a later one came) or the channel fell silent
                ready = self._passed("contact", k) or overdue or self._contact_silent(wall_time_s)
            if not ready and (
                overdue or any(self._passed(tp, k) for tp in ("tilt", "film") if tp not in fr)
            ):
                # its tilt or film block is lost: without this the frames behind it would wait
                # forever
                del self._pending[k]
                self.frames_incomplete += 1
                self._dropped_upto = k
                self._restart_tracking()
                continue
            if not ready:
                break
            del self._pending[k]
            out += self._frame(fr)
            if wall_time_s is not None:
                self.last_frame_wall_s = wall_time_s
        return out

    def flush(self) -> list[AlarmEvent]:
        """The end of a recording: analyse the frames still waiting that have tilt and film.

        Offline the frames behind a contact stream that ended early wait for
        :data:`MAX_PENDING_FRAMES`; at the end of the bag they are analysed without it. A frame
        without tilt or film (the recording stopped inside it) is left out, not counted.
        """
        out: list[AlarmEvent] = []
        for k in sorted(self._pending):
            fr = self._pending.pop(k)
            if "tilt" in fr and "film" in fr:
                out += self._frame(fr)
        return out

    def _contact_silent(self, now_s: float | None) -> bool:
        """The contact stream has stopped (see :data:`CONTACT_WAITING_FRAMES`; never offline)."""
        if self._contact_stopped or now_s is None:
            return self._contact_stopped
        since = self._contact_wall_s if self._contact_wall_s is not None else self._first_wall_s
        if since is None or now_s - since <= self.CONTACT_SILENT_S:
            return False
        waiting = sum(1 for f in self._pending.values() if "tilt" in f and "film" in f)
        # stopped until its next block: the frames after go on at once
        self._contact_stopped = waiting > self.CONTACT_WAITING_FRAMES
        return self._contact_stopped

    def _passed(self, topic: str, key: float) -> bool:
        """A block of ``topic`` later than data time ``key`` has arrived (its block is lost)."""
        last = self._last_key.get(topic)
        return last is not None and last > key

    @property
    def changes_pending(self) -> bool:
        """Level changes not yet taken (:meth:`take_changes`)."""
        return bool(self._changes)

    def take_changes(self) -> list[Status]:
        """The statuses of the overall level changes since the last call, oldest first.

        Each as it was at the frame that changed the level (its data time, message and values):
        one block can complete many frames (a stream catching up), and a consumer must see each
        change with the data time it happened, not only the level after the batch.
        """
        out, self._changes = self._changes, []
        return out

    #: below this shaft speed (rad/s) the torque per speed is not formed (a stopped shaft)
    METER_MIN_SPEED = 1.0
    #: data time (s) the torque baseline settles before the rise is formed (or the baseline's
    #: own time constant, if shorter): the first revolutions of a start
    TORQUE_WARMUP_S = 1.0

    #: meter rows kept waiting for their frame at most (about 10 s at the default 2048 Hz)
    MAX_PENDING_METER_ROWS = 20480
    #: analysed frames whose span and shear integral are kept for meter rows that come after
    FRAME_FILMS_KEPT = 200

    def _buffer_meters(self, channels: tuple[str, ...], rows: np.ndarray) -> None:
        """A meter block: its rows are read against the film of the frame that covers them.

        Rows of frames already analysed are read at once against that frame's shear integral
        (kept for the last :data:`FRAME_FILMS_KEPT` frames); the others wait until their frame
        is analysed (:meth:`_take_meters`). So the pairing does not depend on the order in which
        the streams arrive (the simulator publishes the meters after the frame's blocks).
        """
        t = rows[:, 0]
        done = t <= self._last_t if self._last_t is not None else np.zeros(t.size, dtype=bool)
        if done.any():
            for t0, t1, shear in self._frame_films:
                mine = done & (t >= t0) & (t <= t1)
                if mine.any() and shear is not None:
                    self._feed_meters(channels, rows[mine], shear.value())
            rows = rows[~done]  # rows of frames not kept, dropped or bad: not analysed
        if not rows.shape[0]:
            return
        self._meter_pending.append((channels, rows))
        total = sum(r.shape[0] for _, r in self._meter_pending)
        while total > self.MAX_PENDING_METER_ROWS and len(self._meter_pending) > 1:
            total -= self._meter_pending.pop(0)[1].shape[0]

    def _take_meters(self, t0: float, t_end: float, usable: bool) -> None:
        """The frame [t0, t_end] is analysed: its waiting meter rows are read against its film.

        With ``usable`` False they are dropped. Its shear integral is kept for meter rows that
        are still to come.
        """
        shear = self._shear if usable else None
        self._frame_films.append((t0, t_end, shear))
        pending, self._meter_pending = self._meter_pending, []
        for channels, rows in pending:
            mine = rows[:, 0] <= t_end
            if mine.any() and shear is not None:
                self._feed_meters(channels, rows[mine], shear.value())
            if not mine.all():
                self._meter_pending.append((channels, rows[~mine]))

    def _feed_meters(self, channels: tuple[str, ...], rows: np.ndarray, shear: float) -> None:
        """Update the meter indicators from a meter block (rows older than the last are skipped).

        ``torque_rise`` = x / B - 1, x = T / (n J) the friction torque over the speed and the
        film's shear integral J = int int r^3 / max(h, sigma) dr dtheta of the last frame
        (:func:`film_shear_integral`: x is the film's apparent viscosity, which contact raises
        and speed or film changes do not), B its baseline: an exponential average with time
        constant ``torque_baseline_s`` (data time; the running mean until the baseline is that
        old, so a start's transient fades from it), held while the rise is at or above the
        alert setpoint once formed (a sustained contact stays alarmed); the rise is formed after
        ``TORQUE_WARMUP_S`` of baseline (the running mean of a start's first second);
        the value is the largest rise in the block. ``temperature_rate``: the least-squares
        slope of the face temperature over the last ``temperature_rate_window_s``.
        """
        s = self.settings
        t = rows[:, 0]
        if self._meter_t is not None and t[-1] <= self._meter_t:
            # the meter clock went back (a restarted source): its baseline starts again
            self._restart_meters()
        elif self._meter_t is not None:
            rows = rows[t > self._meter_t]
            t = rows[:, 0]
        if not rows.shape[0]:
            return
        if not np.all(np.isfinite(rows)):
            return  # bad meter data: ignored, the other streams decide the data quality
        self.meter_blocks += 1
        n = rows[:, channels.index("shaft_speed")]
        torque = rows[:, channels.index("friction_torque")]
        temp = rows[:, channels.index("face_temperature")]
        if "coning" in channels:
            beta = float(rows[-1, channels.index("coning")])
            if coning_stepped(self._meter_coning, beta):
                # another film (meter_checks): the torque's baseline starts again
                self._torque_baseline = None
                self._baseline_since = None
            self._meter_coning = beta
        alert = s.setpoints("torque_rise").alert
        rise = -math.inf
        last = self._meter_t
        dropped = 0
        for ti, ni, qi in zip(t, n, torque, strict=True):
            if abs(ni) < self.METER_MIN_SPEED:
                # a stopped shaft or no film estimate yet: the baseline starts again after it
                self._torque_baseline = None
                self._baseline_since = None
                last = float(ti)
                continue
            x = float(qi / (abs(ni) * shear))
            b = self._torque_baseline
            if torque_dropped_out(float(qi), float(ni), x, b):
                dropped += 1  # not OK (meter_checks): no part in the baseline or the rise
                continue
            if b is None or b <= 0.0:
                self._torque_baseline = b = x
                self._baseline_since = float(ti)
            r = x / b - 1.0
            formed = self._baseline_since is not None and ti - self._baseline_since >= min(
                s.torque_baseline_s, self.TORQUE_WARMUP_S
            )
            if formed:
                rise = max(rise, r)
            if (r < alert or not formed) and last is not None:
                # the running mean while younger than torque_baseline_s, then exponential
                dt = float(ti) - last
                since = self._baseline_since
                age = float(ti) - since if since is not None else 0.0
                w = dt / age if 0.0 < age < s.torque_baseline_s else 0.0
                w = max(w, 1.0 - math.exp(-dt / s.torque_baseline_s))
                self._torque_baseline = b + (x - b) * min(w, 1.0)
            last = float(ti)
        self._meter_t = float(t[-1])
        self._meter_values["torque_rise"] = rise if math.isfinite(rise) else math.nan
        steps, stuck, why = self._temperature_check.check(t, temp)
        problems = [f"friction_torque dropped out ({dropped} rows)"] if dropped else []
        self.meter_problem = "; ".join([*problems, *([why] if why else [])]) or None
        buf = self._temperature_rows
        if steps.any():  # the rate's window starts again after the (last) step
            buf.clear()
            k = int(steps.size - 1 - np.argmax(steps[::-1]))
            t, temp = t[k:], temp[k:]
        # one point per block (its mean time and temperature): the temperature is smooth over a
        # block, and the window's least squares stays cheap (100 points a second, not 2048)
        buf.append((float(t.mean()), float(temp.mean())))
        while buf and buf[0][0] < t[-1] - s.temperature_rate_window_s:
            buf.popleft()
        if len(buf) >= 3 and buf[-1][0] - buf[0][0] >= 0.5 * s.temperature_rate_window_s:
            a = np.asarray(buf)
            tt = a[:, 0] - a[:, 0].mean()
            self._meter_values["temperature_rate"] = float(
                np.dot(tt, a[:, 1] - a[:, 1].mean()) / np.dot(tt, tt)
            )
        if stuck or steps.any():
            self._meter_values.pop("temperature_rate", None)  # not OK: withheld

    def _restart_meters(self) -> None:
        """Forget the meter stream's clock, baseline and temperature window."""
        self._meter_t = None
        self._torque_baseline = None
        self._baseline_since = None
        self._temperature_rows.clear()
        self._meter_values.clear()
        self._meter_pending.clear()
        self._frame_films.clear()
        self._temperature_check.reset()
        self.meter_problem = None

    def seal_parameters(self) -> dict[str, Any]:
        """The shared seal parameters the monitor is set for (probe radius made explicit)."""
        s = self.settings
        return {
            "surface_sigma": s.surface_sigma,
            "clearance": s.clearance,
            "inner_radius": s.inner_radius,
            "outer_radius": s.outer_radius,
            "coning": s.coning,
            "probe_angles_deg": list(s.probe_angles_deg),
            "probe_radius": s.probe_radius or s.outer_radius,
        }

    def note_seal(self, reported: Mapping[str, str]) -> bool:
        """Compare the seal's own parameters (as its simulator reports them) with the settings.

        ``reported``: the simulator's status values (``SEAL_REPORT_KEYS``). Sets
        :attr:`seal_mismatch` (shown in the status values; '' when they agree to 0.1 %) and
        returns True when that changed.
        """
        theirs = parse_seal_values(reported)
        text = "; ".join(seal_mismatches(self.seal_parameters(), theirs))
        changed = text != self.seal_mismatch
        self.seal_mismatch = text
        return changed

    def reject(self, kind: str, reason: str) -> None:
        """Count a message that cannot be used (the node calls it for what it cannot unpack)."""
        self.unusable[kind] = self.unusable.get(kind, 0) + 1
        self.last_unusable = reason
        self._unusable_since_frame += 1

    #: frames after which a data clock not continued is forgotten
    TRACK_MEMORY_FRAMES = 200
    #: a frame continues a data clock it follows by at most this much (lost blocks between)
    TRACK_WINDOW_S = 2.0

    def _track_of(self, t0: float) -> list[float] | None:
        """The remembered data clock a frame starting at ``t0`` continues (nearest), if any."""
        after = [tr for tr in self._tracks if 0.0 < t0 - tr[0] <= self.TRACK_WINDOW_S]
        return min(after, key=lambda tr: t0 - tr[0]) if after else None

    def _continues_other_track(self, rows: np.ndarray) -> bool:
        """Whether a block continues a data clock other than the current one."""
        current = self._tracks[-1] if self._tracks else None
        track = self._track_of(float(rows[0, 0]))
        return track is not None and track is not current

    def _follow_track(self, t0: float, t_end: float, dt: float) -> bool:
        """Book the frame on the data clock it continues (or on a new one).

        True while another clock is remembered (continued within ``TRACK_MEMORY_FRAMES``): a
        second source may still stream, however bursty its delivery.
        """
        track = self._track_of(t0)
        if track is None:
            track = [t_end, float(self.frames)]
        else:
            self._tracks.remove(track)
            track[0], track[1] = t_end, float(self.frames)
        self._tracks.append(track)  # the current clock last
        self._tracks = [
            tr for tr in self._tracks if self.frames - tr[1] <= self.TRACK_MEMORY_FRAMES
        ][-4:]
        return len(self._tracks) > 1

    def _clock_went_back(self, message: str, key: float) -> list[AlarmEvent]:
        """A data-clock fault: STALE until the clock has run forward for ``clock_fault_hold_s``.

        Forward means contiguous frames: a jump ahead (the other of two sources) starts the
        hold again. The frames waiting are from the other clock: dropped; tracking restarts.
        """
        self.clock_faults += 1
        self._last_key.clear()  # every stream starts on the new clock
        self._restart_meters()
        self._pending.clear()
        self._dropped_upto = None  # of the old clock: the new one may repeat its data times
        self._restart_tracking()
        self._last_t = None
        self._clock_fault = (message, self.settings.clock_fault_hold_s)
        self.quality = message
        self._set_overall(self.t, STALE, message)
        return []

    def check_stale(self, now_s: float, last_data_s: float | None = None) -> Status | None:
        """Called with the node's clock: STALE when no frame was analysed for ``stale_timeout_s``.

        ``last_data_s``: the clock reading of the last data; default the ``wall_time_s`` of the
        last frame :meth:`feed` analysed. Unusable messages do not count as data.
        """
        last = self.last_frame_wall_s if last_data_s is None else last_data_s
        if last is None:
            return None
        age = now_s - last
        if age > self.settings.stale_timeout_s:
            msg = f"no data for {age:.2f} s (stale timeout {self.settings.stale_timeout_s:g} s)"
            if self._unusable_since_frame:
                msg = (
                    f"no usable data for {age:.2f} s (stale timeout "
                    f"{self.settings.stale_timeout_s:g} s): {self._unusable_since_frame} unusable "
                    f"message(s), the last: {self.last_unusable}"
                )
            self.quality = msg
            return self._set_overall(self.t, STALE, msg)
        return None

    # ------------------------------------------------------------------ frame analysis
    def _frame(self, fr: Frame) -> list[AlarmEvent]:
        s = self.settings
        tc, tilt = fr["tilt"]
        fc, film = fr["film"]
        contact_block = fr.get("contact")
        cc, contact = contact_block if contact_block is not None else ((), None)
        t = tilt[:, 0]
        t_end = float(t[-1])
        self.frames += 1
        self._unusable_since_frame = 0
        ahead = self._ahead.pop(float(t[0]), None) if self._ahead else None
        if ahead is not None:
            if ahead.formed_from((tc, fc, cc), tilt, film, contact):
                self.frames_ahead += 1
            else:
                ahead = None
        dt = float(t[1] - t[0]) if t.size > 1 else 0.0
        other_clock_alive = self._follow_track(float(t[0]), t_end, dt)
        if self._clock_fault is not None:
            message, remaining = self._clock_fault
            last = self._last_t
            if last is not None and 0.0 < float(t[0]) - last <= 1.5 * dt:  # contiguous
                remaining -= t_end - last
            # cleared once the clock ran forward long enough and no other clock was seen meanwhile
            cleared = remaining <= 0.0 and not other_clock_alive
            self._clock_fault = None if cleared else (message, remaining)
        quality = self._quality(t, tc, tilt, fc, film, cc, contact, ahead)
        if self._clock_fault is not None:
            quality = self._clock_fault[0]
        if quality is None:
            self._order_track(
                t,
                tilt[:, tc.index("shaft_angle")],
                tilt[:, tc.index("gamma_xi")],
                tilt[:, tc.index("gamma_eta")],
            )
            if self._last_rev_t is not None and t_end - self._last_rev_t > s.keyphasor_timeout_s:
                quality = f"keyphasor lost: no revolution for {t_end - self._last_rev_t:.2f} s"
                # the order tracking restarts when it returns: a revolution across the gap
                # would be resampled from a wrong angle and show as harmonics
                self._restart_tracking()
        else:
            self._restart_tracking()  # after bad data
        self._last_t = t_end
        self.t = t_end
        events: list[AlarmEvent] = []
        if quality is not None:
            self.quality = quality
            self._set_overall(t_end, STALE, quality)
            self._take_meters(float(t[0]), t_end, usable=False)  # a bad frame: not analysed
            return events
        probe_h, probe_problem = self._probe_film(t, tc, tilt, fc, film, ahead)
        # with the film from the probes, probes that cannot give it leave the film margin out;
        # the other indicators go on (a contact the contact channel sees is still alarmed)
        film_problem = probe_problem if s.film_source == "probes" else None
        self.quality = "ok" if film_problem is None else film_problem
        # indicators
        v = self.values
        h = probe_h if s.film_source == "probes" else film[:, fc.index("h_min")]
        if h is not None and film_problem is None:
            uz = tilt[:, tc.index("u_z")] if "u_z" in tc else np.zeros(h.size)
            beta = s.coning if self._meter_coning is None else self._meter_coning
            self._shear = _LazyShear(s, float(uz.mean()), float(h.mean()), beta)
            # the minimum of the 5-sample running median (_median5), formed without the filter
            h_low = min_of_median5(h) if h.size >= 5 else float(h.min())
            v["film_margin"] = h_low / s.surface_sigma
            v["h_min_over_C0"] = h_low / s.clearance
        else:
            v["film_margin"] = v["h_min_over_C0"] = math.nan
        if contact is not None and "f_z" in cc:
            v["contact_force"] = float(contact[:, cc.index("f_z")].max())
        else:
            v["contact_force"] = math.nan
        self._take_meters(float(t[0]), t_end, usable=h is not None and film_problem is None)
        for name in ("torque_rise", "temperature_rate"):
            # the meters' latest values while their stream keeps up (within the stale timeout of
            # data time); unset without the stream
            fresh = self._meter_t is not None and t_end - self._meter_t <= s.stale_timeout_s
            v[name] = self._meter_values.get(name, math.nan) if fresh else math.nan
        need = s.samples_per_revolution * s.spectrum_revolutions
        if self._od.shape[1] >= need:
            od = self._od
            # the full (whirl) spectrum formed when read: the node publishes a few a second
            sp = _order_spectra(od[0], od[1], s.samples_per_revolution, s.spectrum_revolutions)
            sp.t = t_end
            self.spectrum = sp
            amp = np.hypot(sp.gamma_xi, sp.gamma_eta)
            v["nonsync_fraction"] = nonsync_fraction(sp.orders, amp, s.spectrum_revolutions)
            v["harmonic_count"] = float(harmonic_count(sp.orders, amp, s.harmonic_threshold))
        if (
            len(self._poincare) >= min(s.poincare_points, 16)
            and self._od.shape[1] >= s.samples_per_revolution
        ):
            # poincare_scatter(points, orbit size), its part from the points formed once per set
            # of points
            rms = self._from_poincare(_best_return_rms)
            v["poincare_scatter"] = rms / max(float(self.orbit_size() or 0.0), 1e-9)
        for name, ch in self.channels.items():
            val = v.get(name, math.nan)
            if not s.enabled(name) or not math.isfinite(val):
                continue
            ev = ch.update(t_end, val)
            if ev is not None:
                events.append(ev)
                self.events.append(ev)
        self._update_overall(t_end, film_problem)
        return events

    def _restart_tracking(self) -> None:
        self._last_row = None
        self._next_order_index = None
        self._od = np.empty((2, 0))
        self._poincare = np.empty((0, 2))
        self._poincare_version += 1

    def _quality(
        self,
        t: np.ndarray,
        tc: tuple[str, ...],
        tilt: np.ndarray,
        fc: tuple[str, ...],
        film: np.ndarray,
        cc: tuple[str, ...],
        contact: np.ndarray | None,
        ahead: FrameAhead | None = None,
    ) -> str | None:
        s = self.settings
        if self._last_t is not None:
            gap = float(t[0]) - self._last_t
            # dt is the median sample spacing; it is at least the smallest, so a gap within 1.5
            # of the smallest is none (the median, 15 us, formed only when that does not decide)
            d_t = t[1:] - t[:-1]
            if t.size > 1 and gap > 1.5 * float(d_t.min()):
                dt = float(np.median(np.diff(t)))
                if dt > 0 and gap > 1.5 * dt:
                    self._restart_tracking()  # a missing block: spectra and Poincare restart
                    self.data_gaps += 1
                    self.samples_missing += round(gap / dt) - 1
        if ahead is not None:
            problem, extremes = ahead.quality
        else:
            problem, extremes = frame_quality(s, t, tc, tilt, fc, film, cc, contact)
        if problem is not None:
            return problem
        t_end = float(t[-1])
        stuck_checked = ["gamma_xi", "gamma_eta"]
        if s.film_source == "h_min":
            stuck_checked.append("h_min")
        for chan in stuck_checked:
            lo, hi = extremes[chan]
            prev = self._const_since.get(chan)
            if lo == hi and prev is not None and prev[1] == lo:
                if t_end - prev[0] >= s.stuck_time_s:
                    return f"stuck channel {chan}: constant {lo:.6g} for {t_end - prev[0]:.2f} s"
            elif lo == hi:
                self._const_since[chan] = (float(t[0]), lo)
            else:
                self._const_since.pop(chan, None)
        return None

    def _probe_film(
        self,
        t: np.ndarray,
        tc: tuple[str, ...],
        tilt: np.ndarray,
        fc: tuple[str, ...],
        film: np.ndarray,
        ahead: FrameAhead | None = None,
    ) -> tuple[np.ndarray | None, str | None]:
        """The minimum film thickness from the probes, and their health (checks.probe_film).

        ``ahead``'s when it was formed from the state the analyser is in.
        """
        # the face's coning as the meter stream reports it (thermal coning), else the setting
        s = self.settings
        beta = s.coning if self._meter_coning is None else self._meter_coning
        got = ahead.probes if ahead is not None else None
        if got is not None and got.starts_from(beta, self._runout_estimate, self._probe_const):
            r = got.result
            self.probes_ahead += 1
        else:
            runout, const = self._runout_estimate, self._probe_const
            r = probe_film(s, beta, runout, const, t, tc, tilt, fc, film)
        self.probe_status, self._probe_const, self._runout_estimate = r.status, r.const, r.runout
        return r.h, r.problem

    #: samples of the previous frame kept as overlap for the interpolating spline
    OVERLAP = 4

    def _order_track(
        self, t: np.ndarray, ang_wrapped: np.ndarray, gxi: np.ndarray, geta: np.ndarray
    ) -> None:
        s = self.settings
        n = t.size
        if self._last_row is None:
            ang = np.unwrap(ang_wrapped)
            aa = ang
            rows = np.empty((3, n))  # the curves of the spline: gamma_xi, gamma_eta, t
            rows[0], rows[1], rows[2] = gxi, geta, t
        else:
            a_prev, r_prev = self._last_row  # the previous frame's tail: angles, (gxi, geta, t)
            # continue the unwrapped angle: per-sample increments wrapped to (-pi, pi]
            # (np.diff of [a_prev[-1] % 2 pi, *ang_wrapped], written out)
            d = np.empty(n)
            d[0] = ang_wrapped[0] - a_prev[-1] % TWO_PI
            d[1:] = ang_wrapped[1:] - ang_wrapped[:-1]
            d = (d + math.pi) % TWO_PI - math.pi
            ang = a_prev[-1] + d.cumsum()
            k = a_prev.size
            aa = np.empty(k + n)
            aa[:k], aa[k:] = a_prev, ang
            rows = np.empty((3, k + n))
            rows[:, :k] = r_prev
            rows[0, k:], rows[1, k:], rows[2, k:] = gxi, geta, t
        k = self.OVERLAP
        self._last_row = (ang[-k:].copy(), rows[:, -k:].copy())
        tt = rows[2]
        if aa.size > 1 and tt[-1] > tt[0]:
            self.shaft_speed = float((ang[-1] - aa[0]) / (tt[-1] - tt[0]))
        dtheta = TWO_PI / s.samples_per_revolution
        if self._next_order_index is None:
            self._next_order_index = math.ceil(aa[0] / dtheta - 1e-9)
            if self._last_rev_t is None:
                self._last_rev_t = float(tt[0])
        j1 = math.floor(aa[-1] / dtheta + 1e-9)
        if j1 < self._next_order_index:
            return
        js = np.arange(self._next_order_index, j1 + 1)
        theta = js * dtheta
        inc = aa[1:] - aa[:-1]
        if inc.min() > 0.0:
            # cubic spline in angle: linear interpolation would attenuate order k by
            # ~(2 pi k / N)^2 / 8 at N samples per revolution (0.6 % at order 3 and 71
            # samples/rev); scipy's CubicSpline, written out (numerics.not_a_knot_spline)
            ox, oy, ot_all = not_a_knot_spline(aa, rows, theta)
        else:  # standstill or reverse rotation within the frame: linear, monotone pieces only
            keep = np.concatenate(([True], inc > 0.0))
            ox = np.interp(theta, aa[keep], rows[0, keep])
            oy = np.interp(theta, aa[keep], rows[1, keep])
            ot_all = np.interp(theta, aa[keep], tt[keep])
        od = np.empty((2, self._od.shape[1] + theta.size))
        od[:, : self._od.shape[1]] = self._od
        od[0, self._od.shape[1] :], od[1, self._od.shape[1] :] = ox, oy
        self._od = od[:, -self._od_cap :]
        # the revolutions: the indices of js with js % samples_per_revolution == 0
        spr = s.samples_per_revolution
        revs = np.arange((-self._next_order_index) % spr, js.size, spr)
        if revs.size:
            pts = np.empty((self._poincare.shape[0] + revs.size, 2))
            pts[: self._poincare.shape[0]] = self._poincare
            pts[self._poincare.shape[0] :, 0] = ox[revs]
            pts[self._poincare.shape[0] :, 1] = oy[revs]
            self._poincare = pts[-s.poincare_points :]
            self.revolutions += int(revs.size)
            self._last_rev_t = float(ot_all[revs[-1]])
            self._poincare_version += 1
        self._next_order_index = j1 + 1

    # ------------------------------------------------------------------ status
    def _update_overall(self, t: float, film_problem: str | None = None) -> None:
        """Set the overall level: the worst indicator's.

        When the film cannot be measured the film margin is left out: STALE unless another
        indicator alarms (its message then says why the film margin is missing).
        """
        channels = [
            ch for n, ch in self.channels.items() if film_problem is None or n != "film_margin"
        ]
        worst = max((ch.level for ch in channels), default=OK)
        parts = [ch.describe() for ch in channels if ch.level == worst and worst > OK]
        if film_problem is not None:
            if worst == OK:
                self._set_overall(t, STALE, film_problem)
                return
            parts.append(f"film margin not measured ({film_problem})")
        if worst == OK:
            msg = f"no contact: film margin {self.values['film_margin']:.2f} sigma"
            notes = [f"{n} {st}" for n, st in self.probe_status.items() if st != "ok"]
            if self.meter_problem is not None:
                notes.append(f"meters not OK: {self.meter_problem}")
            if notes:
                msg += " (" + "; ".join(notes) + ")"
        else:
            word = "heavy contact / instability" if worst == DANGER else "contact suspected"
            msg = f"{word}: " + "; ".join(parts)
        self._set_overall(t, worst, msg)

    def _set_overall(self, t: float, level: int, message: str) -> Status | None:
        changed = level != self.overall_level
        prev = self.overall_level
        self.overall_level = level
        self.overall_message = message
        if changed:
            self.overall_events.append((t, level, prev, message))
            st = self.status()
            if len(self._changes) < self.MAX_KEPT_CHANGES:  # bounded (offline nobody takes
                self._changes.append(st)  # them); the first changes, the trip among them, kept
            return st
        return None

    def reset_alarms(self) -> list[AlarmEvent]:
        """Clear latched alarms whose condition has gone (the alarm_reset service)."""
        out = []
        for ch in self.channels.values():
            ev = ch.reset(self.t)
            if ev is not None:
                out.append(ev)
                self.events.append(ev)
        if self.overall_level != STALE:
            self._update_overall(self.t)
        return out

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
        # np.max(np.ptp(od, axis=1)), written out (ptp is max - min)
        return float((od.max(axis=1) - od.min(axis=1)).max()) if od.shape[1] else None

    def onset_t(self) -> float:
        """Data time the condition behind the current overall level began (nan if OK)."""
        lv = [
            ch.onset_t
            for ch in self.channels.values()
            if ch.level == self.overall_level and ch.level > OK
        ]
        return min(lv) if lv else math.nan

    def status(self) -> Status:
        """The overall contact status (what the alarm topic carries)."""
        vals = {
            "level": LEVEL_NAMES[self.overall_level],
            "data_quality": self.quality,
            "onset_time_s": f"{self.onset_t():.6f}",
            "data_time_s": f"{self.t:.6f}",
            "shaft_speed_rad_s": f"{self.shaft_speed:.6g}",
            "revolutions": str(self.revolutions),
            "frames_incomplete": str(self.frames_incomplete),
            "data_gaps": str(self.data_gaps),
            "samples_missing": str(self.samples_missing),
            "unusable_messages": str(sum(self.unusable.values())),
            "last_unusable": self.last_unusable,
            "clock_faults": str(self.clock_faults),
            "late_blocks": str(self.late_blocks),
            "h_min_over_C0": f"{self.values.get('h_min_over_C0', math.nan):.6g}",
            **seal_values(self.seal_parameters()),
            "seal_mismatch": self.seal_mismatch,
            "film_source": self.settings.film_source,
            **{f"{name}_status": status for name, status in self.probe_status.items()},
        }
        for name, ch in self.channels.items():
            vals[name] = f"{self.values.get(name, math.nan):.6g}"
            vals[f"{name}_level"] = LEVEL_NAMES[ch.level]
        return Status(self.overall_level, self.overall_message, self.t, vals)

    def indicator_status(self, name: str) -> Status:
        """The status of one indicator (STALE when the data are)."""
        ch = self.channels[name]
        level = STALE if self.overall_level == STALE else ch.level
        msg = self.quality if level == STALE else ch.describe()
        spec = INDICATORS[name]
        sp = ch.setpoints
        vals = {
            "value": f"{self.values.get(name, math.nan):.6g}",
            "unit": spec.unit,
            "alert": f"{sp.alert:g}",
            "danger": f"{sp.danger:g}",
            "onset_time_s": f"{ch.onset_t:.6f}",
            "enabled": str(self.settings.enabled(name)).lower(),
        }
        return Status(level, msg, self.t, vals)


class _LazyShear:
    """A frame's film shear integral (:func:`film_shear_integral`), formed when first read."""

    __slots__ = ("_args", "_value")

    def __init__(self, s: MonitorSettings, u_z: float, h_mean: float, coning: float) -> None:
        # the means, not the frame's arrays: 200 frames are kept for late meter rows
        self._args = (s, u_z, h_mean, coning)
        self._value: float | None = None

    def value(self) -> float:
        if self._value is None:
            self._value = film_shear_integral(*self._args)
        return self._value


def film_shear_integral(
    s: MonitorSettings, u_z: float, h_min: float, coning: float, n_theta: int = 64
) -> float:
    """J = int int r^3 / max(h, sigma) dr dtheta (m^2) of the plane film with these u_z, h_min.

    The film of Eq. 12: h = C0 + u_z + beta (r - r_i) + r g sin theta, the relative tilt g
    found from h_min (h_min = C0 + u_z + min(-r_i g, beta (r_o - r_i) - r_o g)); the viscous
    torque is mu n J (docs/model.md), so T / (n J) is the film's apparent viscosity.
    """
    ri, ro, c0, sig = s.inner_radius, s.outer_radius, s.clearance, s.surface_sigma
    base = c0 + u_z
    g = max((base - h_min) / ri, 0.0)
    if g > coning:  # thinnest at the outer radius
        g = max((base + coning * (ro - ri) - h_min) / ro, 0.0)
    x, w, sin_th = _shear_rule(n_theta)
    r = ri + 0.5 * (ro - ri) * (x + 1.0)
    h = base + coning * (r[None, :] - ri) + r[None, :] * g * sin_th[:, None]
    inner = np.sum(0.5 * (ro - ri) * w * r**3 / np.maximum(h, sig), axis=1)
    return float(2.0 * math.pi * np.mean(inner))


@functools.lru_cache(maxsize=4)
def _shear_rule(n_theta: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights (12) on [-1, 1] and sin of the uniform theta grid."""
    x, w = np.polynomial.legendre.leggauss(12)
    return x, w, np.sin(2.0 * math.pi * np.arange(n_theta) / n_theta)


def _median5(x: np.ndarray) -> np.ndarray:
    """Running median of 5 samples, mirrored at the ends of the block.

    Mirroring (x2 x1 | x0 x1 x2 ...) keeps the edge samples filtered too: a one-sample spike at
    a block's edge (an instrument spike, not a contact: those last many samples) is removed
    like one inside it.
    """
    return np.asarray(ndimage.median_filter(x, size=5, mode="mirror"))
