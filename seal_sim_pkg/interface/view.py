"""What the rig's live view shows, reduced from its streams: numpy only, no ROS, no viewer.

:class:`ViewReducer` takes the rig's blocks (tilt, film, contact, meters), the ground truth,
the monitor's alarm and the seal's report as they come (from a live graph or a bag) and gives,
on :meth:`ViewReducer.take`, a :class:`ViewBatch`: everything the viewer draws since the last
take, under the entity names of :data:`SERIES_ENTITIES` and the others below. The same
reducer feeds the live view (``seal-rig view``), a bag played into the viewer
(``seal-rig view --bag``) and the ``recording.rrd`` of every report
(:mod:`seal_sim_pkg.interface.recording` sends the batches to Rerun), so the three hold the
same entities.

* **Time series** are every block's samples with their own sample times, decimated for display
  by min/max envelopes: each bin of ``k`` consecutive samples of a channel gives its least and
  its greatest sample at their own times (in time order), so no peak is ever dropped; ``k``
  makes about ``bins_per_second`` bins a second of data (512: 1024 points a second and
  channel, some ten points per pixel of a 10 s window; bins of 40 samples at the default
  20480 Hz). A bin may span two blocks: the
  leftover samples of a block wait for the next.
* **Orbit**: the tilt pair (gamma_xi, gamma_eta) over the last ``orbit_revolutions``
  revolutions, with the once-per-revolution (keyphasor) points marked: the tilt interpolated at
  the instant the shaft angle passes 2 pi k. Sent once every ``period_s`` of data time.
* **Order spectrum**: the full spectrum of gamma_xi + i gamma_eta (positive orders forward
  whirl, negative reverse) over the last ``spectrum_revolutions`` revolutions, the tilts
  resampled at 64 points a revolution from the keyphasor (linear interpolation: a display, not
  the monitor's cubic order tracking, which attenuates order k by about (2 pi k / 64)^2 / 8),
  Hann window, amplitude scaling (a whirl of amplitude A shows A). Formed when a revolution has
  completed, at most once every ``period_s`` of data time.
* **States**: the monitor's overall level and each indicator's level, and the truth's contact,
  as state changes at their data times (only changes are sent).

Data time (the samples' ``t``, s) is the one time axis of everything.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .contract import CONTACT_CHANNELS, LEVEL_NAMES, METER_CHANNELS, TILT_CHANNELS

__all__ = [
    "ALARM_LOG_ENTITY",
    "ALARM_OVERALL_ENTITY",
    "FOUR_SIGMA_ENTITY",
    "ORBIT_PATH_ENTITY",
    "ORBIT_REVOLUTION_ENTITY",
    "SERIES_ENTITIES",
    "SPECTRUM_ENTITY",
    "THREE_SIGMA_ENTITY",
    "TIMELINE",
    "TRUTH_CONTACT_ENTITY",
    "Orbit",
    "Spectrum",
    "ViewBatch",
    "ViewReducer",
    "alarm_entity",
    "envelope",
    "series_entity",
]

#: the one timeline: data time (the samples' ``t``), in seconds
TIMELINE = "data_time"

#: (stream, channel) -> the entity of its time series; the probe gaps follow as film/probe_<k>
SERIES_ENTITIES: dict[tuple[str, str], str] = {
    ("tilt", "gamma_xi"): "tilt/gamma_xi",
    ("tilt", "gamma_eta"): "tilt/gamma_eta",
    ("tilt", "u_z"): "tilt/u_z",
    ("film", "h_min"): "film/h_min",
    ("contact", "f_z"): "contact/f_z",
    ("meters", "shaft_speed"): "meters/shaft_speed",
    ("meters", "leakage"): "meters/leakage",
    ("meters", "friction_torque"): "meters/friction_torque",
    ("meters", "face_temperature"): "meters/face_temperature",
}
THREE_SIGMA_ENTITY = "film/three_sigma"
FOUR_SIGMA_ENTITY = "film/four_sigma"
ORBIT_PATH_ENTITY = "orbit/path"
ORBIT_REVOLUTION_ENTITY = "orbit/once_per_revolution"
SPECTRUM_ENTITY = "spectrum/whirl"
ALARM_OVERALL_ENTITY = "alarm/overall"
ALARM_LOG_ENTITY = "alarm/log"
TRUTH_CONTACT_ENTITY = "truth/contact"

_STREAM_CHANNELS = {
    "tilt": TILT_CHANNELS,
    "contact": CONTACT_CHANNELS,
    "meters": METER_CHANNELS,
}
#: order-domain samples a revolution of the spectrum's resampling
_ORDER_SAMPLES = 64
#: the orbit buffer holds at most this many samples (the last revolutions at low speed)
_ORBIT_SAMPLES = 32768
#: an orbit path is drawn with at most this many points (every k-th sample beyond it)
_ORBIT_POINTS = 2048


def series_entity(stream: str, channel: str) -> str | None:
    """The entity of a channel's time series (None for a channel the view does not draw)."""
    name = SERIES_ENTITIES.get((stream, channel))
    if name is None and stream == "film" and channel.startswith("probe_"):
        name = f"film/{channel}"
    return name


def alarm_entity(indicator: str) -> str:
    """The entity of an indicator's level (states)."""
    return f"alarm/{indicator}"


def envelope(t: np.ndarray, y: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Min/max envelope of ``y`` in bins of ``k`` samples: (times, values, samples used).

    Each whole bin gives its least and its greatest sample, at their own times and in time
    order (one point when they are the same sample); the samples after the last whole bin are
    not used (the count says how many were). ``k`` = 1 returns the samples themselves.
    """
    n = (t.size // k) * k
    if k <= 1:
        return t, y, t.size
    if n == 0:
        return t[:0], y[:0], 0
    yb = y[:n].reshape(-1, k)
    base = np.arange(0, n, k)
    i_lo = base + np.argmin(yb, axis=1)
    i_hi = base + np.argmax(yb, axis=1)
    first = np.minimum(i_lo, i_hi)
    second = np.maximum(i_lo, i_hi)
    idx = np.column_stack((first, second)).ravel()
    keep = np.ones(idx.size, dtype=bool)
    keep[1::2] = second != first  # a flat bin: one point
    idx = idx[keep]
    return t[idx], y[idx], n


class _Channel:
    """A channel's samples waiting for a whole bin, and the envelope points formed."""

    __slots__ = ("k", "out_t", "out_y", "rest_t", "rest_y")

    def __init__(self, k: int) -> None:
        self.k = k
        self.rest_t = np.empty(0)
        self.rest_y = np.empty(0)
        self.out_t: list[np.ndarray] = []
        self.out_y: list[np.ndarray] = []

    def add(self, t: np.ndarray, y: np.ndarray) -> None:
        if self.rest_t.size:
            t = np.concatenate((self.rest_t, t))
            y = np.concatenate((self.rest_y, y))
        et, ey, used = envelope(t, y, self.k)
        if et.size:
            self.out_t.append(et)
            self.out_y.append(ey)
        self.rest_t, self.rest_y = t[used:].copy(), y[used:].copy()

    def take(self, final: bool) -> tuple[np.ndarray, np.ndarray] | None:
        if final and self.rest_t.size:
            et, ey, _ = envelope(self.rest_t, self.rest_y, self.rest_t.size)
            self.out_t.append(et)
            self.out_y.append(ey)
            self.rest_t, self.rest_y = np.empty(0), np.empty(0)
        if not self.out_t:
            return None
        t = np.concatenate(self.out_t)
        y = np.concatenate(self.out_y)
        self.out_t, self.out_y = [], []
        return t, y


@dataclass(frozen=True)
class Orbit:
    """The orbit at data time ``t``: the tilt path (K, 2) and the once-per-revolution points."""

    t: float
    path: np.ndarray
    revolution_points: np.ndarray


@dataclass(frozen=True)
class Spectrum:
    """The order spectrum at data time ``t``: orders and amplitudes (rad)."""

    t: float
    orders: np.ndarray
    amplitude: np.ndarray


@dataclass
class ViewBatch:
    """What the viewer draws since the last take (see the module docstring)."""

    #: entity -> (data times, values)
    series: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    orbits: list[Orbit] = field(default_factory=list)
    spectra: list[Spectrum] = field(default_factory=list)
    #: entity -> [(data time, state)], in time order
    states: dict[str, list[tuple[float, str]]] = field(default_factory=dict)
    #: (data time, level name, message) of the overall alarm's changes
    log: list[tuple[float, str, str]] = field(default_factory=list)

    def empty(self) -> bool:
        """Whether the batch holds nothing to send."""
        return not (self.series or self.orbits or self.spectra or self.states or self.log)

    def points(self) -> int:
        """Time-series points in the batch."""
        return sum(t.size for t, _ in self.series.values())


class ViewReducer:
    """The rig's streams -> what the view draws (see the module docstring).

    Feed it with :meth:`add_block`, :meth:`add_truth`, :meth:`add_alarm` (or, from a report's
    events, :meth:`add_level`) and :meth:`add_seal`; take the batches with :meth:`take`.
    """

    def __init__(
        self,
        bins_per_second: float = 512.0,
        orbit_revolutions: int = 8,
        spectrum_revolutions: int = 8,
        max_order: float = 10.0,
        period_s: float = 0.1,
    ) -> None:
        checks = (
            ("bins_per_second", bins_per_second, 1.0, 1e6),
            ("orbit_revolutions", orbit_revolutions, 1, 1000),
            ("spectrum_revolutions", spectrum_revolutions, 1, 1000),
            ("max_order", max_order, 1.0, 32.0),
            ("period_s", period_s, 1e-3, 60.0),
        )
        for name, value, low, high in checks:
            if not (math.isfinite(value) and low <= value <= high):
                raise ValueError(f"{name} = {value!r} is out of range: must be in [{low}, {high}]")
        self.bins_per_second = float(bins_per_second)
        self.orbit_revolutions = int(orbit_revolutions)
        self.spectrum_revolutions = int(spectrum_revolutions)
        self.max_order = float(max_order)
        self.period_s = float(period_s)
        self.surface_sigma: float | None = None
        #: the latest data time of any block (s)
        self.t = -math.inf
        #: blocks taken, by stream
        self.blocks: dict[str, int] = {}
        #: blocks that were missing between two taken ones (a gap in a stream's sample clock)
        self.blocks_missed = 0
        self._channels: dict[str, _Channel] = {}
        #: blocks waiting for the next take: (stream, channels) -> rows
        self._pending: dict[tuple[str, tuple[str, ...]], list[np.ndarray]] = {}
        self._last_block_t: dict[str, tuple[float, float]] = {}  # stream -> (t_last, dt)
        self._film_span: tuple[float, float] | None = None
        self._states: dict[str, str] = {}
        self._batch = ViewBatch()
        self._restart_tracking()

    # ------------------------------------------------------------------ input
    def add_block(self, stream: str, channels: tuple[str, ...], rows: np.ndarray) -> None:
        """A block of ``stream`` (tilt, film, contact or meters): its (N, C) rows, ``t`` first.

        The rows are kept as they are (not copied: the caller must not change them) until the
        next :meth:`take` reduces them: the work is done on a take's worth of blocks at once.
        """
        if rows.ndim != 2 or rows.shape[0] == 0 or channels[:1] != ("t",):
            return
        t = rows[:, 0]
        t0, t1 = float(t[0]), float(t[-1])
        if not (math.isfinite(t0) and math.isfinite(t1)):
            return
        self.blocks[stream] = self.blocks.get(stream, 0) + 1
        self._note_gap(stream, t)
        self.t = max(self.t, t1)
        self._pending.setdefault((stream, channels), []).append(rows)
        if stream == "film":
            lo = self._film_span[0] if self._film_span else t0
            self._film_span = (lo, t1)

    def _reduce(self, stream: str, channels: tuple[str, ...], blocks: list[np.ndarray]) -> None:
        """The envelopes (and for the tilt stream the orbit and spectrum) of waiting blocks."""
        rows = blocks[0] if len(blocks) == 1 else np.concatenate(blocks)
        t = np.ascontiguousarray(rows[:, 0], dtype=np.float64)
        if t.size > 1 and not np.all(np.isfinite(t)):
            keep = np.isfinite(t)
            rows, t = rows[keep], t[keep]
        dt = float(np.median(np.diff(t[:64]))) if t.size > 1 else 0.0
        for i, name in enumerate(channels):
            entity = series_entity(stream, name)
            if entity is None:
                continue
            ch = self._channels.get(entity)
            if ch is None:
                k = max(1, round(1.0 / (dt * self.bins_per_second))) if dt > 0 else 1
                ch = self._channels[entity] = _Channel(k)
            ch.add(t, np.asarray(rows[:, i], dtype=np.float64))
        if stream == "tilt" and set(TILT_CHANNELS) <= set(channels):
            # the shaft angle is followed within runs of samples without a gap
            breaks = np.flatnonzero(np.diff(t) > 1.5 * dt) + 1 if dt > 0 else np.empty(0, int)
            cols = [channels.index(c) for c in ("shaft_angle", "gamma_xi", "gamma_eta")]
            for seg in np.split(np.arange(t.size), breaks):
                if seg.size:
                    r = rows[seg[0] : seg[-1] + 1]
                    self._track(
                        t[seg[0] : seg[-1] + 1], r[:, cols[0]], r[:, cols[1]], r[:, cols[2]]
                    )

    def add_seal(self, values: Mapping[str, str]) -> None:
        """The seal's report (simulator diagnostics or monitor status): sigma for the lines."""
        if self.surface_sigma is not None:
            return
        try:
            sigma = float(values["surface_sigma_m"])
        except (KeyError, ValueError):
            return
        if math.isfinite(sigma) and sigma > 0.0:
            self.surface_sigma = sigma

    def add_truth(self, values: Mapping[str, str]) -> None:
        """A ground-truth record (``seal/truth`` values): the truth's contact as a state."""
        try:
            t = float(values["t_start_s"])
        except (KeyError, ValueError):
            return
        state = "contact" if values.get("contact") == "true" else "no contact"
        self._state(TRUTH_CONTACT_ENTITY, t, state)

    def add_alarm(self, level: int, message: str, values: Mapping[str, str]) -> None:
        """A status of the monitor (``seal/contact_alarm``): the overall and indicator levels."""
        self.add_seal(values)
        try:
            t = float(values.get("data_time_s", "nan"))
        except ValueError:
            t = math.nan
        if not math.isfinite(t):
            if not math.isfinite(self.t):
                return  # no data time yet to put it at
            t = self.t
        self.add_level(t, "overall", LEVEL_NAMES.get(level, str(level)), message)
        for key, value in values.items():
            if key.endswith("_level") and key != "level":
                self.add_level(t, key[: -len("_level")], value)

    def add_level(self, t: float, indicator: str, level: str, message: str = "") -> None:
        """The level (OK, WARN, ERROR, STALE) of ``indicator`` ("overall": the alarm) at ``t``."""
        entity = ALARM_OVERALL_ENTITY if indicator == "overall" else alarm_entity(indicator)
        if self._state(entity, t, level) and indicator == "overall":
            self._batch.log.append((t, level, message))

    # ------------------------------------------------------------------ output
    def take(self, final: bool = False) -> ViewBatch:
        """Everything to draw since the last take; ``final``: the samples waiting for a bin too."""
        pending, self._pending = self._pending, {}
        for (stream, channels), blocks in pending.items():
            self._reduce(stream, channels, blocks)
        if final and self._orbit_blocks:  # the orbit at the very end too
            te = float(self._orbit_blocks[-1][0][-1])
            if te > self._orbit_due - self.period_s:
                ts = np.concatenate([b[0] for b in self._orbit_blocks])
                xy = np.concatenate([b[1] for b in self._orbit_blocks])
                self._emit_orbit(te, ts, xy, self._revs[-self.orbit_revolutions :])
        batch, self._batch = self._batch, ViewBatch()
        for entity, ch in self._channels.items():
            got = ch.take(final)
            if got is not None:
                batch.series[entity] = got
        if self._film_span is not None and self.surface_sigma is not None:
            t = np.array(self._film_span)
            for entity, n in ((THREE_SIGMA_ENTITY, 3.0), (FOUR_SIGMA_ENTITY, 4.0)):
                batch.series[entity] = (t, np.full(2, n * self.surface_sigma))
            self._film_span = (self._film_span[1], self._film_span[1])
        return batch

    # ------------------------------------------------------------------ internals
    def _state(self, entity: str, t: float, state: str) -> bool:
        if self._states.get(entity) == state:
            return False
        self._states[entity] = state
        self._batch.states.setdefault(entity, []).append((t, state))
        return True

    def _note_gap(self, stream: str, t: np.ndarray) -> None:
        last = self._last_block_t.get(stream)
        dt = float(t[1] - t[0]) if t.size > 1 else (last[1] if last else 0.0)
        if last is not None and dt > 0.0:
            gap = float(t[0]) - last[0]
            span = float(t[-1] - t[0]) + dt
            if gap > 1.5 * dt and span > 0.0:
                self.blocks_missed += max(1, round((gap - dt) / span))
        self._last_block_t[stream] = (float(t[-1]), dt)

    def _restart_tracking(self) -> None:
        #: the last tilt sample followed: (t, wrapped angle, unwrapped angle, gamma_xi, gamma_eta)
        self._prev: tuple[float, float, float, float, float] | None = None
        self._orbit_blocks: list[tuple[np.ndarray, np.ndarray]] = []  # (t, (N, 2) tilts)
        self._orbit_n = 0
        self._revs: list[tuple[float, float, float]] = []  # (t, gamma_xi, gamma_eta)
        self._spectrum_rev_t = -math.inf  # the last revolution a spectrum was formed after
        self._orbit_due = -math.inf  # data time of the next frame (orbit, spectrum)
        self._od = np.empty((0, 2))  # order-domain tilts
        self._od_t = np.empty(0)  # and their data times
        self._od_next = 0.0  # the next order-domain angle (rad, unwrapped)

    def _track(self, t: np.ndarray, angle: np.ndarray, gxi: np.ndarray, geta: np.ndarray) -> None:
        """The orbit buffer, the once-per-revolution points and the order-domain tilts."""
        angle = np.asarray(angle, dtype=np.float64)
        gxi = np.asarray(gxi, dtype=np.float64)
        geta = np.asarray(geta, dtype=np.float64)
        prev = self._prev
        if prev is not None:
            dt = float(t[1] - t[0]) if t.size > 1 else float(t[0]) - prev[0]
            if float(t[0]) <= prev[0] or float(t[0]) - prev[0] > 1.5 * max(dt, 1e-12):
                self._restart_tracking()  # a gap or a restarted clock: the angle is lost
                prev = None
        if prev is None:
            a = np.unwrap(angle)
            aa, tt, xx, yy = a, t, gxi, geta
        else:
            # np.unwrap keeps its first value: the previous sample's wrapped angle
            a = np.unwrap(np.concatenate(([prev[1]], angle)))
            a = a[1:] - a[0] + prev[2]
            aa = np.concatenate(([prev[2]], a))
            tt = np.concatenate(([prev[0]], t))
            xx = np.concatenate(([prev[3]], gxi))
            yy = np.concatenate(([prev[4]], geta))
        self._prev = (float(t[-1]), float(angle[-1]), float(a[-1]), float(gxi[-1]), float(geta[-1]))
        self._buffer_orbit(t, np.column_stack((gxi, geta)))
        if aa.size >= 2 and np.all(np.diff(aa) > 0.0):  # else standstill or reverse rotation
            self._revolutions(aa, tt, xx, yy)
        t_end = float(t[-1])
        if not math.isfinite(self._orbit_due):
            self._orbit_due = float(t[0]) + self.period_s
        # the frames of this run of samples: one every period_s of data time
        ts = np.concatenate([b[0] for b in self._orbit_blocks])
        xy = np.concatenate([b[1] for b in self._orbit_blocks])
        rev_t = np.array([r[0] for r in self._revs])
        od_t = np.asarray(self._od_t)
        cap = _ORDER_SAMPLES * self.spectrum_revolutions
        while self._orbit_due <= t_end:
            te = self._orbit_due
            self._orbit_due += self.period_s
            n_rev = int(np.searchsorted(rev_t, te, side="right"))
            self._emit_orbit(te, ts, xy, self._revs[max(0, n_rev - self.orbit_revolutions) : n_rev])
            j = int(np.searchsorted(od_t, te, side="right"))
            new_rev = n_rev > 0 and rev_t[n_rev - 1] > self._spectrum_rev_t
            if j >= cap and new_rev:
                self._spectrum_rev_t = float(rev_t[n_rev - 1])
                self._emit_spectrum(te, self._od[j - cap : j])
        # what the next frames need: 4 N revolutions, the spectrum's order-domain samples
        del self._revs[: -4 * self.orbit_revolutions]
        self._od = self._od[-cap:]
        self._od_t = self._od_t[-cap:]

    def _buffer_orbit(self, t: np.ndarray, xy: np.ndarray) -> None:
        self._orbit_blocks.append((t, xy))
        self._orbit_n += t.size
        while self._orbit_n - self._orbit_blocks[0][0].size >= _ORBIT_SAMPLES:
            self._orbit_n -= self._orbit_blocks.pop(0)[0].size

    def _revolutions(self, aa: np.ndarray, tt: np.ndarray, xx: np.ndarray, yy: np.ndarray) -> None:
        """Once-per-revolution points (the angle passing 2 pi k) and order-domain tilts."""
        two_pi = 2.0 * math.pi
        k0 = math.floor(aa[0] / two_pi) + 1
        k1 = math.floor(aa[-1] / two_pi)
        if k1 >= k0:
            marks = two_pi * np.arange(k0, k1 + 1)
            rt = np.interp(marks, aa, tt)
            rx = np.interp(marks, aa, xx)
            ry = np.interp(marks, aa, yy)
            self._revs.extend(zip(rt.tolist(), rx.tolist(), ry.tolist(), strict=True))
        step = two_pi / _ORDER_SAMPLES
        if self._od.shape[0] == 0 and self._od_next <= aa[0]:
            self._od_next = math.ceil(aa[0] / step) * step
        theta = np.arange(self._od_next, aa[-1] + 1e-12, step)
        if theta.size:
            od = np.column_stack((np.interp(theta, aa, xx), np.interp(theta, aa, yy)))
            self._od = np.concatenate((self._od, od))
            self._od_t = np.concatenate((self._od_t, np.interp(theta, aa, tt)))
            self._od_next = float(theta[-1]) + step

    def _emit_orbit(
        self,
        te: float,
        ts: np.ndarray,
        xy: np.ndarray,
        revs: list[tuple[float, float, float]],
    ) -> None:
        """The orbit at data time ``te``: the path since the first of ``revs`` (or all kept)."""
        hi = int(np.searchsorted(ts, te, side="right"))
        lo = int(np.searchsorted(ts, revs[0][0])) if len(revs) == self.orbit_revolutions else 0
        path = xy[lo:hi]
        if path.shape[0] > _ORBIT_POINTS:
            path = path[:: math.ceil(path.shape[0] / _ORBIT_POINTS)]
        pts = np.array([(x, y) for _, x, y in revs]).reshape(-1, 2)
        if path.shape[0]:
            self._batch.orbits.append(Orbit(te, path.copy(), pts))

    def _emit_spectrum(self, te: float, od: np.ndarray) -> None:
        z = od[:, 0] + 1j * od[:, 1]
        w = np.hanning(z.size)
        amp = np.abs(np.fft.fftshift(np.fft.fft(z * w))) / w.sum()
        orders = np.fft.fftshift(np.fft.fftfreq(z.size, d=1.0 / _ORDER_SAMPLES))
        sel = np.abs(orders) <= self.max_order + 1e-9
        self._batch.spectra.append(Spectrum(te, orders[sel], amp[sel]))
