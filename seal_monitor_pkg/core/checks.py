"""The check stages of the monitor: a frame's data quality and the probes' film and health.

Each check is a pure function of a frame, the settings and an explicit state carried from frame
to frame: :func:`check_quality` over a :class:`QualityState` (the data clock's gaps, channels
stuck), on :func:`frame_quality` (sample times, non-finite values, transducer ranges, keyphasor
jumps: the frame's data alone), and :func:`probe_film` over a :class:`ProbeState` (the rotor
run-out estimate, probes stuck). :class:`QualityCheck` and :class:`ProbeCheck` are the stages
that hold those states. They run wherever the frames are joined: in the analyser's process live
(:class:`~seal_monitor_pkg.core.analyser.SealAnalyser`) and in the reader process offline
(:mod:`seal_monitor_pkg.core.reader`), the same code on the same frames. Plain numpy, no ROS.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .frame import Frame
from .settings import MonitorSettings

__all__ = [
    "ProbeCheck",
    "ProbeFilm",
    "ProbeState",
    "QualityCheck",
    "QualityState",
    "QualityVerdict",
    "check_quality",
    "frame_quality",
    "probe_film",
    "probe_layout",
]

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class QualityState:
    """What the data-quality check carries from frame to frame."""

    #: per channel tested for sticking: (data time it has been constant since, its value)
    stuck_since: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    #: breaks in the sample clock between analysed frames (whole frames missing)
    data_gaps: int = 0
    #: the samples those breaks cover
    samples_missing: int = 0


@dataclass(frozen=True)
class QualityVerdict:
    """What :func:`check_quality` finds in a frame."""

    problem: str | None  #: why the frame's data cannot be analysed, or None
    gap: bool  #: the frame does not continue the one before it (the tracking restarts)
    state: QualityState  #: the state the next frame starts from


def check_quality(
    s: MonitorSettings, frame: Frame, previous_end: float | None, state: QualityState
) -> QualityVerdict:
    """The frame's data quality: :func:`frame_quality`, a gap before it, channels stuck.

    ``previous_end``: the data time the frame before it on this clock ended (None: no frame
    before). A gap (more than 1.5 sample spacings) counts the samples it covers; a tilt (or the
    film's h_min, when it is the film margin's source) constant for ``stuck_time_s`` is stuck.
    """
    t = frame.t
    gap = False
    gaps, missing = state.data_gaps, state.samples_missing
    if previous_end is not None:
        jump = float(t[0]) - previous_end
        # dt is the median sample spacing; it is at least the smallest, so a gap within 1.5
        # of the smallest is none (the median, 15 us, formed only when that does not decide)
        d_t = t[1:] - t[:-1]
        if t.size > 1 and jump > 1.5 * float(np.minimum.reduce(d_t)):
            dt = float(np.median(np.diff(t)))
            if dt > 0 and jump > 1.5 * dt:
                gap = True  # a missing block: spectra and Poincare restart
                gaps += 1
                missing += round(jump / dt) - 1
    problem, extremes = frame_quality(s, frame)
    stuck_since = state.stuck_since
    if problem is None:
        problem, stuck_since = _stuck(s, t, extremes, stuck_since)
    if stuck_since is state.stuck_since and (gaps, missing) == (
        state.data_gaps,
        state.samples_missing,
    ):  # nothing changed: the same (frozen) state on
        return QualityVerdict(problem, gap, state)
    return QualityVerdict(problem, gap, QualityState(stuck_since, gaps, missing))


def _stuck(
    s: MonitorSettings,
    t: np.ndarray,
    extremes: Mapping[str, tuple[float, float]],
    stuck_since: Mapping[str, tuple[float, float]],
) -> tuple[str | None, Mapping[str, tuple[float, float]]]:
    """A channel constant for ``stuck_time_s`` (its message), and the constant channels since."""
    checked = ("gamma_xi", "gamma_eta", "h_min") if s.film_source == "h_min" else _TILTS
    if not any(chan in stuck_since or extremes[chan][0] == extremes[chan][1] for chan in checked):
        return None, stuck_since  # none constant, none was: nothing to note (no copy)
    t_end = float(t[-1])
    since = dict(stuck_since)
    for chan in checked:
        lo, hi = extremes[chan]
        prev = since.get(chan)
        if lo == hi and prev is not None and prev[1] == lo:
            if t_end - prev[0] >= s.stuck_time_s:
                return f"stuck channel {chan}: constant {lo:.6g} for {t_end - prev[0]:.2f} s", since
        elif lo == hi:
            since[chan] = (float(t[0]), lo)
        else:
            since.pop(chan, None)
    return None, since


_TILTS = ("gamma_xi", "gamma_eta")


class QualityCheck:
    """The data-quality stage: :func:`check_quality` with its :class:`QualityState`."""

    def __init__(self, settings: MonitorSettings) -> None:
        self.settings = settings
        self.state = QualityState()

    def check(self, frame: Frame, previous_end: float | None) -> QualityVerdict:
        """The frame's verdict; the state moves on to the frame's."""
        verdict = check_quality(self.settings, frame, previous_end, self.state)
        self.state = verdict.state
        return verdict


def frame_quality(
    s: MonitorSettings, frame: Frame
) -> tuple[str | None, dict[str, tuple[float, float]]]:
    """Why the frame's data cannot be analysed (None if it can), and channels' extremes.

    The extremes: each tested channel's (min, max) over the frame (what the stuck-channel test
    reads). The tests in turn: the film and contact blocks on the tilt block's sample times,
    finite values in the channels used, every transducer within its range, no jump of the shaft
    angle (a double keyphasor trigger). The tests that need earlier frames (gaps, stuck
    channels) are :func:`check_quality`'s.
    """
    t = frame.t
    tc, tilt = frame.tilt.channels, frame.tilt.rows
    fc, film = frame.film.channels, frame.film.rows
    cc, contact = (
        (frame.contact.channels, frame.contact.rows) if frame.contact is not None else ((), None)
    )
    extremes: dict[str, tuple[float, float]] = {}
    for name, arr in (("film", film), ("contact", contact)):
        # (np.count_nonzero of the unequal, not .all() of the equal: the same test, a NaN
        # unequal to all, 0.2 us where .all() takes 0.8)
        if arr is not None and (arr.shape[0] != t.size or np.count_nonzero(arr[:, 0] != t)):
            return (
                f"the {name} block of the frame at t = {t[0]:.6f} s has other sample times",
                extremes,
            )
    # each channel's extremes, once (Block.extremes, which the probe check reads too): a column
    # is finite when both are (min and max carry a NaN through, and an infinity is an extreme);
    # they serve the range and stuck tests too
    for name, block, (used, tested) in (
        ("tilt", frame.tilt, _tilt_plan(tc)),
        ("film", frame.film, _film_plan(fc, s.film_source)),
        ("contact", frame.contact, _contact_plan(cc)),
    ):
        if block is None:
            continue
        lo, hi = block.extremes()
        bad = [c for c, j in used if not (math.isfinite(lo[j]) and math.isfinite(hi[j]))]
        if bad:
            return f"non-finite values in {name} channel(s) {', '.join(bad)}", extremes
        for c, j in tested:
            extremes[c] = (lo[j], hi[j])
    not_ok = _transducer_not_ok(s, tc, tilt, fc, film, cc, contact, extremes)
    if not_ok is not None:
        return not_ok, extremes
    if t.size > 2:
        d = frame.angle_increments()  # the wrap at 2 pi undone
        # |d - median(d)| <= max(d) - min(d): within 0.25 rad there is no jump, whatever
        # the median (formed, 15 us, only when that does not decide)
        if float(np.maximum.reduce(d) - np.minimum.reduce(d)) > 0.25:
            step = float(np.median(d))
            jump = np.abs(d - step)
            if float(jump.max()) > max(0.25, 10.0 * abs(step)):
                k = int(np.argmax(jump))
                return (
                    f"keyphasor not OK: the shaft angle jumps by {float(d[k]):+.3f} rad in "
                    f"one sample at t = {float(t[k + 1]):.6f} s (a double trigger?)"
                ), extremes
    return None, extremes


def _transducer_not_ok(
    s: MonitorSettings,
    tc: tuple[str, ...],
    tilt: np.ndarray,
    fc: tuple[str, ...],
    film: np.ndarray,
    cc: tuple[str, ...],
    contact: np.ndarray | None,
    extremes: dict[str, tuple[float, float]],
) -> str | None:
    """A channel outside its transducer's range (a not-OK transducer never raises an alarm).

    ``extremes``: each checked channel's (min, max) over the frame.
    """
    for name, lo, hi, unit in _transducer_limits(s, contact is not None):
        c_lo, c_hi = extremes[name]
        if c_lo < lo or c_hi > hi:  # some sample is outside: the first of them (the column
            # read only then)
            rows, chans = (
                (contact, cc) if name == "f_z" else (film, fc) if name == "h_min" else (tilt, tc)
            )
            assert rows is not None
            col = rows[:, chans.index(name)]
            v = float(col[np.argmax((col < lo) | (col > hi))])
            return f"transducer not OK: {name} = {v:.6g} {unit} outside [{lo:.6g}, {hi:.6g}] {unit}"
    return None


#: the settings (the object) the transducer limits were last formed for, and the limits
_LIMITS_OF: list[tuple[MonitorSettings, bool, list[tuple[str, float, float, str]]]] = []


def _transducer_limits(s: MonitorSettings, contact: bool) -> list[tuple[str, float, float, str]]:
    """(channel, lo, hi, unit) of each transducer range tested, formed once per settings.

    The same for every frame of one settings object and contact layout (the settings are
    frozen): formed once, not per frame (3 us a frame).
    """
    for of, with_contact, limits in _LIMITS_OF:
        if of is s and with_contact == contact:
            return limits
    c0 = s.clearance
    limits = [
        ("shaft_angle", -1e-9, TWO_PI + 1e-9, "rad"),
        ("gamma_xi", -s.tilt_ok_max_rad, s.tilt_ok_max_rad, "rad"),
        ("gamma_eta", -s.tilt_ok_max_rad, s.tilt_ok_max_rad, "rad"),
    ]
    if s.film_source == "h_min":
        limits.append(("h_min", s.gap_ok_min_C0 * c0, s.gap_ok_max_C0 * c0, "m"))
    if contact:
        limits.append(("f_z", -1.0, s.contact_force_ok_max_N, "N"))
    _LIMITS_OF[:] = [*_LIMITS_OF[-3:], (s, contact, limits)]
    return limits


_Plan = tuple[tuple[tuple[str, int], ...], tuple[tuple[str, int], ...]]


@functools.lru_cache(maxsize=64)
def _tilt_plan(tc: tuple[str, ...]) -> _Plan:
    """The tilt block's channels tested for finite values and those whose extremes are kept."""
    col = _column_of(tc)
    return tuple((c, col[c]) for c in tc), tuple(
        (c, col[c]) for c in ("shaft_angle", "gamma_xi", "gamma_eta")
    )


@functools.lru_cache(maxsize=64)
def _film_plan(fc: tuple[str, ...], film_source: str) -> _Plan:
    """The film block's channels tested for finite values and those whose extremes are kept.

    The probes are checked one by one (a probe without a reading is left out of the film
    estimate, never the frame); h_min only when it is the film margin's source.
    """
    col = _column_of(fc)
    used = tuple(
        (c, col[c])
        for c in fc
        if not c.startswith("probe_") and (c != "h_min" or film_source == "h_min")
    )
    return used, (("h_min", col["h_min"]),) if film_source == "h_min" else ()


@functools.lru_cache(maxsize=64)
def _contact_plan(cc: tuple[str, ...]) -> _Plan:
    """The contact block's (all its channels tested, f_z kept)."""
    col = _column_of(cc)
    return tuple((c, col[c]) for c in cc), (("f_z", col["f_z"]),) if cc else ()


@dataclass(frozen=True)
class ProbeState:
    """What the probe check carries from frame to frame."""

    #: the rotor run-out estimate of the last frame that fitted one (rad)
    runout: float | None = None
    #: per probe constant so far: (data time since, value)
    stuck_since: Mapping[str, tuple[float, float]] = field(default_factory=dict)


@dataclass(frozen=True)
class ProbeFilm:
    """What :func:`probe_film` finds in a frame."""

    h: np.ndarray | None  #: minimum film thickness per sample from the probes (m), or None
    problem: str | None  #: why the film cannot be measured from the probes, or None
    status: dict[str, str]  #: per probe: "ok" or why it is not OK
    state: ProbeState  #: the state the next frame starts from


@functools.lru_cache(maxsize=16)
def probe_layout(
    fc: tuple[str, ...], probe_angles_deg: tuple[float, ...]
) -> tuple[list[str], list[int], np.ndarray, np.ndarray, np.ndarray]:
    """The probe channels of a film layout, their columns, the probes' angles, sin and cos.

    The same for every frame: formed once per layout and settings.
    """
    names = [c for c in fc if c.startswith("probe_")]
    th = np.radians(np.asarray(probe_angles_deg))
    return names, [fc.index(n) for n in names], th, np.sin(th), np.cos(th)


def probe_film(s: MonitorSettings, beta: float, state: ProbeState, frame: Frame) -> ProbeFilm:
    """The minimum film thickness as a rig measures it, and the health of every probe.

    The probes see the gap h = C0 + u_z + beta (r_p - r_i) + r_p (a sin th - b cos th) at
    their stator-fixed angles th (Eq. 12 at the probe radius r_p): the plane through the
    gaps gives (C0 + u_z, a, b), and h_min = C0 + u_z + min(-r_i g, beta (r_o - r_i) - r_o g),
    g = |(a, b)|, over the dam with the known coning. A probe is not OK when out of its range,
    stuck, or inconsistent with the other channels: the axial channel u_z and the tilts give
    every probe's gap once the rotor run-out gamma_r (a = gamma_xi - gamma_r cos psi, ...)
    is fitted over the frame; a probe farther than ``probe_consistency_C0`` from that is not
    OK and is left out (two probes and u_z still give the plane). Returns (h_min per sample
    or None, a reason the film cannot be measured or None) with the probes' health and the state
    the next frame starts from; ``beta`` is the face's coning (rad), ``state`` is not changed.
    """
    t = frame.t
    tc, tilt = frame.tilt.channels, frame.tilt.rows
    fc, film = frame.film.channels, frame.film.rows
    runout = state.runout
    names, cols, th, sin_th, cos_th = probe_layout(fc, s.probe_angles_deg)
    const = dict(state.stuck_since)
    if not names:
        return ProbeFilm(
            None, "no probe channels in the film stream", {}, ProbeState(runout, const)
        )
    if len(names) != len(s.probe_angles_deg):
        return ProbeFilm(
            None,
            f"the film stream has {len(names)} probes, the monitor is set for "
            f"{len(s.probe_angles_deg)} (probe_angles_deg)",
            {},
            ProbeState(runout, const),
        )
    c0, ri, ro = s.clearance, s.inner_radius, s.outer_radius
    rp = s.probe_radius or ro
    # the probes' gaps as rows (probe, sample): each probe's tests, fits and deviations run
    # along a row, a contiguous one (on the columns of film numpy's reductions cost 3-5x)
    # (a slice of the rows when the probes' columns follow one another: a view, not a copy)
    first = cols[0]
    contiguous = cols == list(range(first, first + len(cols)))
    g_rows = film.T[first : first + len(cols)] if contiguous else film.T[cols]
    g = g_rows.T
    lo, hi = frame.film.extremes()  # the probes' extremes, as frame_quality formed them
    status = _probe_readings(
        s, names, g_rows, t, const, ([lo[j] for j in cols], [hi[j] for j in cols])
    )
    # consistency with u_z and the tilts (gamma_r fitted over the frame): per probe j and
    # sample i, y = g - (C0 + u_z + beta (r_p - r_i)) - r_p (gamma_xi sin th - gamma_eta cos th)
    # and x = -r_p sin(th - psi)
    uz = tilt[:, tc.index("u_z")]
    gx, ge = tilt[:, tc.index("gamma_xi")], tilt[:, tc.index("gamma_eta")]
    psi = tilt[:, tc.index("shaft_angle")]
    base = c0 + uz + beta * (rp - ri)
    # y = g - base - rp (gx sin th - ge cos th), x = -rp sin(th - psi); the later steps in place
    y_rows = g_rows - base
    tilt_gap = gx * sin_th[:, None]
    tilt_gap -= ge * cos_th[:, None]
    tilt_gap *= rp
    y_rows -= tilt_gap
    x_rows = th[:, None] - psi[None, :]
    np.sin(x_rows, out=x_rows)
    x_rows *= -rp
    xy, xx = x_rows * y_rows, x_rows * x_rows
    ok = [status[n] == "ok" for n in names]
    good = [k for k, n in enumerate(names) if status[n] == "ok"]
    tol = s.probe_consistency_C0 * c0

    def fit(use: list[int]) -> float:  # least-squares run-out over the frame
        # the sums over the probes' rows in turn: the order numpy summed the (sample, probe)
        # columns in, so the fit is equal to the last bit (rows by take and the sums as
        # methods: 1 us each, 4.6 us as np.sum(xy[mask])); all the rows: the arrays as they
        # are (the same C-order rows a take of all would copy)
        if len(use) == len(names):
            return float(xy.sum() / max(float(xx.sum()), 1e-300))
        return float(xy.take(use, axis=0).sum() / max(float(xx.take(use, axis=0).sum()), 1e-300))

    def deviations(runouts: list[float]) -> list[list[float]]:
        """Per run-out, each probe's largest deviation from the gap it implies."""
        if len(runouts) == 1:  # the same products and differences, without the broadcast
            return [np.maximum.reduce(np.abs(y_rows - runouts[0] * x_rows), axis=1).tolist()]
        r = np.asarray(runouts)[:, None, None]
        return np.abs(y_rows[None] - r * x_rows[None]).max(axis=2).tolist()

    dev: list[float] | None = None  # of the run-out estimate
    col_psi = frame.tilt.columns["shaft_angle"]
    psi_lo, psi_hi = frame.tilt.extremes()[0][col_psi], frame.tilt.extremes()[1][col_psi]
    if psi.size > 1 and good and _whole_revolution(psi, frame.angle_increments(), psi_lo, psi_hi):
        # a whole revolution: the run-out is well determined
        estimate = fit(good)
        dev = deviations([estimate])[0]
        if len(good) >= 3 and sum(1 for i in good if dev[i] > tol) > 1:
            # one bad probe pulls the fit of all: fit without each probe in turn and keep the
            # one fit the others agree with
            ests = [fit([j for j in good if j != i]) for i in good]
            found = [
                (est_k, dev_k)
                for i, est_k, dev_k in zip(good, ests, deviations(ests), strict=True)
                if dev_k[i] > tol and all(dev_k[j] <= tol for j in good if j != i)
            ]
            if len(found) == 1:
                estimate, dev = found[0]
        runout = estimate
    elif runout is not None:
        dev = deviations([runout])[0]
    if dev is not None:
        bad = [k for k in range(len(names)) if ok[k] and dev[k] > tol]
        if len(bad) == 1:
            k = bad[0]
            status[names[k]] = (
                f"not OK: {dev[k] * 1e6:.3g} um from what u_z, the tilts and the other probes imply"
            )
        elif len(bad) > 1:
            return ProbeFilm(
                None,
                "probes disagree with the axial and tilt channels ("
                + ", ".join(names[k] for k in bad)
                + f" by more than {tol * 1e6:.3g} um): the film cannot be measured",
                {n: (st if st != "ok" else "unverified") for n, st in status.items()},
                ProbeState(runout, const),
            )
    return _film_plane(s, beta, status, ProbeState(runout, const), g, base, uz, sin_th, cos_th)


def _probe_readings(
    s: MonitorSettings,
    names: list[str],
    g_rows: np.ndarray,
    t: np.ndarray,
    const: dict[str, tuple[float, float]],
    extremes: tuple[list[float], list[float]] | None = None,
) -> dict[str, str]:
    """Each probe's range and stuck tests (``const``, the probes constant since, updated).

    On each probe's extremes (``extremes``: their minima and maxima, when formed already; else
    formed here for all at once). Returns per probe "ok" or why not.
    """
    c0 = s.clearance
    status = dict.fromkeys(names, "ok")
    lo, hi = s.gap_ok_min_C0 * c0, s.gap_ok_max_C0 * c0
    t_end = float(t[-1])
    # a row is finite when its extremes are (min and max carry a NaN through, and an infinity
    # is an extreme)
    if extremes is None:
        extremes = g_rows.min(axis=1).tolist(), g_rows.max(axis=1).tolist()
    g_lo, g_hi = extremes
    for k, name in enumerate(names):
        if not (math.isfinite(g_lo[k]) and math.isfinite(g_hi[k])):
            status[name] = "not OK: no reading (non-finite values)"
            const.pop(name, None)
            continue
        c_lo, c_hi = g_lo[k], g_hi[k]
        if c_lo < lo or c_hi > hi:
            col = g_rows[k]
            v = float(col[np.argmax((col < lo) | (col > hi))])
            status[name] = f"not OK: {v:.4g} m outside its range [{lo:.3g}, {hi:.3g}] m"
            continue
        prev = const.get(name)
        if c_lo == c_hi and prev is not None and prev[1] == c_lo:
            if t_end - prev[0] >= s.stuck_time_s:
                status[name] = f"not OK: stuck at {c_lo:.4g} m for {t_end - prev[0]:.2f} s"
        elif c_lo == c_hi:
            const[name] = (float(t[0]), c_lo)
        else:
            const.pop(name, None)
    return status


def _film_plane(
    s: MonitorSettings,
    beta: float,
    status: dict[str, str],
    state: ProbeState,
    g: np.ndarray,
    base: np.ndarray,
    uz: np.ndarray,
    sin_th: np.ndarray,
    cos_th: np.ndarray,
) -> ProbeFilm:
    """The film from the probes that are OK: the plane through three or more, or two and u_z.

    ``g``: the probes' gaps (sample, probe); ``base``: C0 + u_z + beta (r_p - r_i) per sample.
    """
    c0, ri, ro = s.clearance, s.inner_radius, s.outer_radius
    rp = s.probe_radius or ro
    names = list(status)
    n_ok = list(status.values()).count("ok")
    if n_ok >= 3 and s.film_source != "probes":  # the film from h_min: no plane needed
        return ProbeFilm(None, None, status, state)
    ok = np.array([status[n] == "ok" for n in names])
    if ok.sum() >= 3:  # the plane through the good probes (least squares if more)
        design = np.column_stack((np.ones(int(ok.sum())), rp * sin_th[ok], -rp * cos_th[ok]))
        coef, *_ = np.linalg.lstsq(design, g[:, ok].T, rcond=None)
        h0, a, b = coef[0] - beta * (rp - ri), coef[1], coef[2]
    elif ok.sum() == 2:  # two probes and the axial channel
        design = np.column_stack((rp * sin_th[ok], -rp * cos_th[ok]))
        coef = np.linalg.solve(design, (g[:, ok] - base[:, None]).T)
        h0, a, b = c0 + uz, coef[0], coef[1]
    else:
        bad_names = ", ".join(n for n in names if status[n] != "ok")
        return ProbeFilm(
            None,
            f"fewer than two probes OK ({bad_names} not OK): the film cannot be measured",
            status,
            state,
        )
    gam = np.hypot(a, b)
    h = h0 + np.minimum(-ri * gam, beta * (ro - ri) - ro * gam)
    return ProbeFilm(np.asarray(h, dtype=float), None, status, state)


@functools.lru_cache(maxsize=64)
def _column_of(channels: tuple[str, ...]) -> dict[str, int]:
    """Channel name -> column of a block layout, formed once per layout."""
    return {c: j for j, c in enumerate(channels)}


def _whole_revolution(psi: np.ndarray, steps: np.ndarray, lo: float, hi: float) -> bool:
    """``_unwrapped_span(psi) >= 2 pi``, read off the wrapped increments when far from equal.

    ``steps``: psi's n increments wrapped to [-pi, pi) (Frame.angle_increments); ``lo``, ``hi``:
    psi's extremes. With psi within [-2 pi, 4 pi] they are the increments np.unwrap adds up
    (unless one is -pi: then np.unwrap may take +pi), each to 1e-15 of it, and their running
    sums span what np.unwrap's values span to within the rounding of two running sums of n
    terms of at most 4 pi (< 2e-15 n^2: the classic bound n u sum |x|) and of n increments:
    decided on those (4 numpy calls, 3 us) unless within 1e-9 + 4e-15 n^2 of a revolution,
    where (and for anything else) the span itself decides (12 calls, 7 us; measured on this
    machine).
    """
    n = steps.size
    if n and lo >= -TWO_PI and hi <= 2 * TWO_PI and float(np.minimum.reduce(steps)) > -math.pi:
        run = steps.cumsum()  # the angle from psi[0] on
        span = max(float(np.maximum.reduce(run)), 0.0) - min(float(np.minimum.reduce(run)), 0.0)
        if abs(span - TWO_PI) > 1e-9 + 4e-15 * n * n:
            return span > TWO_PI
    return _unwrapped_span(psi) >= TWO_PI


def _unwrapped_span(psi: np.ndarray) -> float:
    """``float(np.ptp(np.unwrap(psi)))`` of a 1-D array of 2 or more angles, written out.

    The same operations as np.unwrap's with its default period 2 pi: 45 us there, 12 us here.
    np.unwrap corrects only the increments of pi or more (the wraps: a few a frame) and adds the
    running sum of the corrections, constant between wraps; so the span is read per piece
    between wraps, the piece's extremes plus its correction (rounding is monotonic: the
    extreme of psi + c is the extreme of psi, plus c), the corrections formed and summed in
    np.unwrap's order on Python floats (whose % is np.mod's). Anything not finite: np.unwrap's
    operations themselves (:func:`_unwrapped_span_whole`).
    """
    dd = psi[1:] - psi[:-1]
    wraps = (np.abs(dd) >= math.pi).nonzero()[0]  # np.flatnonzero, without its wrappers
    starts = [0, *(wraps + 1).tolist()]
    hi_of, lo_of = np.maximum.reduceat(psi, starts).tolist(), np.minimum.reduceat(psi, starts)
    lo_of = lo_of.tolist()
    hi, lo, c = hi_of[0], lo_of[0], 0.0
    for j, d in enumerate(dd.take(wraps).tolist(), 1):
        ddmod = (d + math.pi) % TWO_PI - math.pi
        if ddmod == -math.pi and d > 0:
            ddmod = math.pi
        c = c + (ddmod - d)
        hi, lo = max(hi, hi_of[j] + c), min(lo, lo_of[j] + c)
    span = hi - lo
    # (Python's max and min drop a NaN in some orders: every extreme and correction tested)
    if math.isfinite(span + c + sum(hi_of) + sum(lo_of)):
        return span
    return _unwrapped_span_whole(psi)


def _unwrapped_span_whole(psi: np.ndarray) -> float:
    """``float(np.ptp(np.unwrap(psi)))``: np.unwrap's operations on the whole array."""
    dd = psi[1:] - psi[:-1]
    ddmod = np.mod(dd + math.pi, TWO_PI) - math.pi
    ddmod[(ddmod == -math.pi) & (dd > 0)] = math.pi
    ph_correct = ddmod - dd
    ph_correct[np.abs(dd) < math.pi] = 0
    up = psi.copy()
    up[1:] = psi[1:] + ph_correct.cumsum()
    return float(up.max() - up.min())


class ProbeCheck:
    """The probe stage: :func:`probe_film` with its :class:`ProbeState`."""

    def __init__(self, settings: MonitorSettings) -> None:
        self.settings = settings
        self.state = ProbeState()
        #: per probe: "ok" or why its transducer is not OK, as of the last frame checked (the
        #: same dict while it does not change)
        self.status: dict[str, str] = {}

    def check(self, frame: Frame, coning: float) -> ProbeFilm:
        """The frame's film from the probes and their health, with the face's ``coning`` (rad)."""
        found = probe_film(self.settings, coning, self.state, frame)
        self.state = found.state
        if found.status != self.status:
            self.status = found.status
        return found
