"""The meter stream paired with the frames: friction torque and face temperature indicators.

The meter stream (friction torque, face temperature, the face's coning; ``meters``) is optional:
its blocks are taken as they come, on their own clock, and each row is read against the film of
the frame that covers it (:class:`MeterPairing`), whatever the order the streams arrive in (the
simulator publishes a frame's meters after its blocks). Its indicators (``torque_rise``,
``temperature_rate``) join the alarm at the next analysed frame. Without it (an old bag, a rig
without the meters) those indicators stay unset and nothing else changes: no frame waits for it.
Plain numpy, no ROS.
"""

from __future__ import annotations

import functools
import math
from collections import deque

import numpy as np

from .meter_checks import TemperatureCheck, coning_stepped, torque_dropped_out
from .settings import MonitorSettings

__all__ = ["MeterPairing", "ShearIntegral", "film_shear_integral"]


class ShearIntegral:
    """A frame's film shear integral (:func:`film_shear_integral`), formed when first read.

    A bag without meters never reads it.
    """

    __slots__ = ("_args", "_value")

    def __init__(self, s: MonitorSettings, u_z: float, h_mean: float, coning: float) -> None:
        # the means, not the frame's arrays: 200 frames are kept for late meter rows
        self._args = (s, u_z, h_mean, coning)
        self._value: float | None = None

    def value(self) -> float:
        """J (m^2)."""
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
    r, r_from_ri, weight, sin_th = _shear_rule(ri, ro, n_theta)
    # h = base + coning (r - r_i) + r g sin theta on the (theta, r) grid, and the rule's sums:
    # the same operations in the same order as the grid formed whole, with what depends on the
    # radii alone formed once (_shear_rule) and the grid's operations in place
    h = sin_th[:, None] * (r * g)  # np.multiply.outer's products, without its overhead
    h += base + coning * r_from_ri
    np.maximum(h, sig, out=h)
    np.divide(weight, h, out=h)
    inner = np.add.reduce(h, axis=1)  # h.sum(axis=1) (numerics' docstring: ufunc methods)
    return float(2.0 * math.pi * (float(np.add.reduce(inner)) / inner.size))


@functools.lru_cache(maxsize=4)
def _shear_rule(
    ri: float, ro: float, n_theta: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The rule of :func:`film_shear_integral` on [r_i, r_o], formed once per layout.

    Its radii, r - r_i, its weights 0.5 (r_o - r_i) w r^3 (Gauss-Legendre, 12 nodes) and sin of
    the uniform theta grid.
    """
    x, w = np.polynomial.legendre.leggauss(12)
    r = ri + 0.5 * (ro - ri) * (x + 1.0)
    weight = 0.5 * (ro - ri) * w * r**3
    sin_th = np.sin(2.0 * math.pi * np.arange(n_theta) / n_theta)
    for a in (r, weight, sin_th):
        a.flags.writeable = False
    return r, r - ri, weight, sin_th


@functools.lru_cache(maxsize=16)
def _meter_columns(channels: tuple[str, ...]) -> tuple[int, int, int, int | None]:
    """The meter layout's columns of shaft_speed, friction_torque, face_temperature, coning.

    Coning None when the stream does not carry it; formed once per layout.
    """
    coning = channels.index("coning") if "coning" in channels else None
    return (
        channels.index("shaft_speed"),
        channels.index("friction_torque"),
        channels.index("face_temperature"),
        coning,
    )


class PointWindow:
    """Points (time, value) appended at the end and dropped from the front, as two arrays.

    The temperature rate's window: its least squares reads the times and the values as arrays
    (views), not formed again from a deque of tuples every meter block.
    """

    __slots__ = ("_hi", "_lo", "_t", "_v")

    def __init__(self, capacity: int = 128) -> None:
        self._t = np.empty(capacity)
        self._v = np.empty(capacity)
        self._lo = self._hi = 0

    def __len__(self) -> int:
        return self._hi - self._lo

    def clear(self) -> None:
        """No points."""
        self._lo = self._hi = 0

    def append(self, t: float, value: float) -> None:
        """A point at the end (the arrays moved up, or grown, when full)."""
        lo, hi = self._lo, self._hi
        if hi == self._t.size:
            n = hi - lo
            size = self._t.size * 2 if 2 * n > self._t.size else self._t.size
            t_new, v_new = np.empty(size), np.empty(size)
            t_new[:n], v_new[:n] = self._t[lo:hi], self._v[lo:hi]
            self._t, self._v, lo, hi = t_new, v_new, 0, n
        self._t[hi] = t
        self._v[hi] = value
        self._lo, self._hi = lo, hi + 1

    def drop_before(self, t_min: float) -> None:
        """Drop the points at the front older than ``t_min``."""
        lo, hi, times = self._lo, self._hi, self._t
        while lo < hi and times[lo] < t_min:
            lo += 1
        self._lo = lo

    def span(self) -> float:
        """The newest point's time less the oldest's (at least one point)."""
        return float(self._t[self._hi - 1] - self._t[self._lo])

    def times(self) -> np.ndarray:
        """The points' times, oldest first (a view)."""
        return self._t[self._lo : self._hi]

    def values(self) -> np.ndarray:
        """The points' values, oldest first (a view)."""
        return self._v[self._lo : self._hi]


class MeterPairing:
    """The meter stream's rows read against their frames' films; its indicators' state.

    Owns the rows waiting for their frame, the spans and shear integrals of the last analysed
    frames (for rows that come after their frame), the meter clock, the torque baseline, the
    temperature window, the indicators' latest values and the face's coning as the stream last
    reported it (which the probe check reads).
    """

    #: below this shaft speed (rad/s) the torque per speed is not formed (a stopped shaft)
    METER_MIN_SPEED = 1.0
    #: data time (s) the torque baseline settles before the rise is formed (or the baseline's
    #: own time constant, if shorter): the first revolutions of a start
    TORQUE_WARMUP_S = 1.0
    #: meter rows kept waiting for their frame at most (about 10 s at the default 2048 Hz)
    MAX_PENDING_METER_ROWS = 20480
    #: analysed frames whose span and shear integral are kept for meter rows that come after
    FRAME_FILMS_KEPT = 200

    def __init__(self, settings: MonitorSettings) -> None:
        self.settings = settings
        #: the face's coning as the stream last reported it (rad; None: never), kept over restarts
        self.coning: float | None = None
        #: meter blocks read into the indicators
        self.blocks = 0
        self._temperature_rows = PointWindow()
        self._temperature_check = TemperatureCheck(settings.stuck_time_s)
        #: torque_rise's alert setpoint, and the settings (the object) it was read from
        self._alert = math.inf
        self._alert_of: MonitorSettings | None = None
        #: why a meter reading is not OK (:mod:`.meter_checks`), None while they are
        self.problem: str | None = None
        self._values: dict[str, float] = {}
        self._pending: list[tuple[tuple[str, ...], np.ndarray]] = []
        #: (t_start, t_end, shear integral or None if unusable) of the last analysed frames
        self._frame_films: deque[tuple[float, float, ShearIntegral | None]] = deque(
            maxlen=self.FRAME_FILMS_KEPT
        )
        self.restart()

    def restart(self) -> None:
        """Forget the meter stream's clock, baseline and temperature window (a clock fault)."""
        #: data time of the last meter row read
        self.t: float | None = None
        self._torque_baseline: float | None = None
        self._baseline_since: float | None = None
        self._temperature_rows.clear()
        self._values.clear()
        self._pending.clear()
        self._frame_films.clear()
        #: the kept frames follow one another in data time (each starts after the last ended)
        self._films_in_order = True
        self._temperature_check.reset()
        self.problem = None

    def values_at(self, t_end: float) -> tuple[float, float]:
        """(torque_rise, temperature_rate) at the frame ending at ``t_end`` (NaN: unset).

        The latest values while the stream keeps up (within the stale timeout of data time).
        """
        fresh = self.t is not None and t_end - self.t <= self.settings.stale_timeout_s
        if not fresh:
            return math.nan, math.nan
        return (
            self._values.get("torque_rise", math.nan),
            self._values.get("temperature_rate", math.nan),
        )

    def add_block(
        self, channels: tuple[str, ...], rows: np.ndarray, last_end: float | None
    ) -> None:
        """A meter block: its rows are read against the film of the frame that covers them.

        Rows of frames already analysed (up to ``last_end``, the data time the last analysed
        frame ended) are read at once against that frame's shear integral (kept for the last
        :data:`FRAME_FILMS_KEPT` frames); the others wait until their frame is analysed
        (:meth:`take_frame`).

        The rows' times increase (:func:`~.frame.block_problem` refuses a block whose do not):
        the rows up to a time are a leading slice, found by bisection, and a frame's rows a
        slice (the rows a mask of the times would select, without the masks).
        """
        t = rows[:, 0]
        n_done = 0 if last_end is None else int(t.searchsorted(last_end, side="right"))
        if n_done:
            # only the frames whose span meets the rows' [t[0], t[n_done - 1]]: the same reads
            # in the same order as trying all FRAME_FILMS_KEPT, without their 200 numpy masks a
            # meter block (docs/performance.md, "The monitor core on set 2")
            for t0, t1, shear in self._films_meeting(float(t[0]), float(t[n_done - 1])):
                i0 = int(t.searchsorted(t0, side="left"))  # the first row at or after t0
                i1 = min(int(t.searchsorted(t1, side="right")), n_done)  # past the last <= t1
                if i1 > i0 and shear is not None:
                    self._read(channels, rows[i0:i1], shear.value())
            rows = rows[n_done:]  # rows of frames not kept, dropped or bad: not analysed
        if not rows.shape[0]:
            return
        self._pending.append((channels, rows))
        total = sum(r.shape[0] for _, r in self._pending)
        while total > self.MAX_PENDING_METER_ROWS and len(self._pending) > 1:
            total -= self._pending.pop(0)[1].shape[0]

    def _films_meeting(
        self, lo: float, hi: float
    ) -> list[tuple[float, float, ShearIntegral | None]]:
        """The kept frames whose span meets [lo, hi], oldest first.

        A copy: reading their rows can restart the pairing and empty the deque.

        The frames are kept in data-time order (:meth:`take_frame` notes whether they still
        are): then the search runs back from the newest and stops at the first frame that ends
        before ``lo``, instead of trying all :data:`FRAME_FILMS_KEPT` of them a meter block.
        """
        films = self._frame_films
        if not self._films_in_order:
            return [f for f in films if not (f[1] < lo or f[0] > hi)]
        found = []
        for f in reversed(films):
            if f[1] < lo:  # it and every frame before it end before the rows
                break
            if f[0] <= hi:
                found.append(f)
        found.reverse()
        return found

    def take_frame(self, t0: float, t_end: float, shear: ShearIntegral | None) -> None:
        """The frame [t0, t_end] is analysed: its waiting meter rows are read against its film.

        ``shear``: its film's shear integral, None when the frame was unusable (its rows are
        then dropped). It is kept for meter rows that are still to come.
        """
        films = self._frame_films
        if films and not t0 >= films[-1][1]:  # out of data-time order (or NaN): search them all
            self._films_in_order = False
        films.append((t0, t_end, shear))
        pending, self._pending = self._pending, []
        for channels, rows in pending:
            k = int(rows[:, 0].searchsorted(t_end, side="right"))  # rows up to t_end: a slice
            if k and shear is not None:
                self._read(channels, rows[:k], shear.value())
            if k < rows.shape[0]:
                self._pending.append((channels, rows[k:]))

    def _read(self, channels: tuple[str, ...], rows: np.ndarray, shear: float) -> None:
        """Update the meter indicators from a meter block (rows older than the last are skipped).

        ``torque_rise`` = x / B - 1, x = T / (n J) the friction torque over the speed and the
        film's shear integral J = int int r^3 / max(h, sigma) dr dtheta of the frame
        (:func:`film_shear_integral`: x is the film's apparent viscosity, which contact raises
        and speed or film changes do not), B its baseline (:meth:`_torque_rise`); the value is
        the largest rise in the block. ``temperature_rate``: the least-squares slope of the face
        temperature over the last ``temperature_rate_window_s``.
        """
        s = self.settings
        t = rows[:, 0]
        if self.t is not None and t[-1] <= self.t:
            # the meter clock went back (a restarted source): its baseline starts again
            self.restart()
        elif self.t is not None:
            rows = rows[int(t.searchsorted(self.t, side="right")) :]  # the rows after self.t
            t = rows[:, 0]
        if not rows.shape[0]:
            return
        # all finite when their sum is (else the test itself: a sum can overflow); one numpy
        # call where np.isfinite(rows).all() takes two
        if not math.isfinite(float(np.add.reduce(rows, axis=None))) and not np.isfinite(rows).all():
            return  # bad meter data: ignored, the other streams decide the data quality
        self.blocks += 1
        j_speed, j_torque, j_temp, j_coning = _meter_columns(channels)
        n, torque, temp = rows[:, j_speed], rows[:, j_torque], rows[:, j_temp]
        if j_coning is not None:
            beta = float(rows[-1, j_coning])
            if coning_stepped(self.coning, beta):
                # another film (meter_checks): the torque's baseline starts again
                self._torque_baseline = None
                self._baseline_since = None
            self.coning = beta
        rise, dropped = self._torque_rise(t, n, torque, shear)
        self.t = float(t[-1])
        self._values["torque_rise"] = rise if math.isfinite(rise) else math.nan
        self._temperature_check.stuck_time_s = s.stuck_time_s
        steps, stuck, why = self._temperature_check.check(t, temp)
        problems = [f"friction_torque dropped out ({dropped} rows)"] if dropped else []
        self.problem = "; ".join([*problems, *([why] if why else [])]) or None
        buf = self._temperature_rows
        stepped = np.count_nonzero(steps) > 0  # steps.any()
        if stepped:  # the rate's window starts again after the (last) step
            buf.clear()
            k = int(steps.size - 1 - np.argmax(steps[::-1]))
            t, temp = t[k:], temp[k:]
        # one point per block (its mean time and temperature): the temperature is smooth over a
        # block, and the window's least squares stays cheap (100 points a second, not 2048)
        # (the means as sums over the count: np.mean's own operations, without its overhead)
        buf.append(float(np.add.reduce(t)) / t.size, float(np.add.reduce(temp)) / temp.size)
        buf.drop_before(float(t[-1]) - s.temperature_rate_window_s)
        if len(buf) >= 3 and buf.span() >= 0.5 * s.temperature_rate_window_s:
            times, temps = buf.times(), buf.values()
            tt = times - float(np.add.reduce(times)) / times.size
            self._values["temperature_rate"] = float(
                np.dot(tt, temps - float(np.add.reduce(temps)) / temps.size) / np.dot(tt, tt)
            )
        if stuck or stepped:
            self._values.pop("temperature_rate", None)  # not OK: withheld

    def _torque_rise(
        self, t: np.ndarray, n: np.ndarray, torque: np.ndarray, shear: float
    ) -> tuple[float, int]:
        """The largest torque rise over the rows, the baseline moved on past them (-inf: none).

        Also the rows whose torque has dropped out (:func:`.meter_checks.torque_dropped_out`:
        no part in the baseline or the rise).

        The baseline B: an exponential average of x with time constant ``torque_baseline_s``
        (data time; the running mean until the baseline is that old, so a start's transient
        fades from it), held while the rise is at or above the alert setpoint once formed (a
        sustained contact stays alarmed); the rise is formed after ``TORQUE_WARMUP_S`` of
        baseline (the running mean of a start's first second).
        """
        s = self.settings
        if self._alert_of is not s:  # the setpoint, read once per settings (the object)
            self._alert, self._alert_of = s.setpoints("torque_rise").alert, s
        alert = self._alert
        rise = -math.inf
        last = self.t
        dropped = 0
        # the state and the settings as locals, the rows as Python floats: the same IEEE double
        # operations in the same order as on numpy's scalars and attributes, at a fraction of the
        # cost per row (this loop is sequential: each row's baseline is the one before it moved
        # on; 20 rows a block at the default 2048 Hz)
        baseline, since = self._torque_baseline, self._baseline_since
        tau = s.torque_baseline_s
        warmup = min(tau, self.TORQUE_WARMUP_S)
        min_speed = self.METER_MIN_SPEED
        exp = math.exp
        dropped_out = torque_dropped_out  # (the module's, read once a block)
        for ti, ni, qi in zip(t.tolist(), n.tolist(), torque.tolist(), strict=True):
            if abs(ni) < min_speed:
                # a stopped shaft or no film estimate yet: the baseline starts again after it
                baseline = since = None
                last = ti
                continue
            x = qi / (abs(ni) * shear)
            b = baseline
            if dropped_out(qi, ni, x, b):
                dropped += 1  # not OK (meter_checks): no part in the baseline or the rise
                continue
            if b is None or b <= 0.0:
                baseline = b = x
                since = ti
            r = x / b - 1.0
            formed = since is not None and ti - since >= warmup
            if formed and r > rise:  # max(rise, r), the builtin's comparison
                rise = r
            if (r < alert or not formed) and last is not None:
                # the running mean while younger than torque_baseline_s, then exponential
                dt = ti - last
                age = ti - since if since is not None else 0.0
                w = dt / age if 0.0 < age < tau else 0.0
                decay = 1.0 - exp(-dt / tau)
                if decay > w:  # max(w, decay) and min(w, 1.0), the builtins' comparisons
                    w = decay
                baseline = b + (x - b) * (1.0 if w > 1.0 else w)
            last = ti
        self._torque_baseline, self._baseline_since = baseline, since
        return rise, dropped
