"""Streams for the monitor's frame-by-frame tests, the same bits on every machine, and records.

The cases feed a SealAnalyser the way the rig and its faults do -- a whirling seal whose film
thins into contact, seen by the tilt, film (h_min and three probes consistent with u_z and the
tilts), contact and meter streams in 10 ms blocks -- with hostile input (non-finite values, lost,
late and repeated blocks, stuck channels, a double keyphasor trigger, probes out of range or off
the others, standstill and reverse rotation, a restarted source, two sources), the meter stream
before and after its frames, live timing (a silent contact stream, the stale timeout) and the
node's calls (alarm reset, settings changed at run time, the seal's report). The signals are
formed with + - * / and rint only (:func:`dsin`: no libm, whose last bit varies with the CPU), so
the streams are the same bits everywhere.

:func:`run_case` replays a case through an analyser and returns its record: after every frame,
the data time, the indicators, every channel's level and onset, the overall level, message and
data quality and the status values that changed; after every call, its result.
tests/data/monitor_frames.json.gz holds the records of the analyser of before the monitor became
a pipeline of stages (``bench/monitor_equivalence.py store``); tests/test_monitor_frames.py
requires the same records of today's.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from seal_sim_pkg.core.rig import block_rows

FS = 20480.0
BLOCK = 205  # samples per block: 10 ms
SIGMA, C0 = 7e-7, 5e-6
TILT = ("t", "shaft_angle", "gamma_xi", "gamma_eta", "u_z")
FILM = ("t", "h_min", "probe_0", "probe_1", "probe_2")
CONTACT = ("t", "f_z", "m_xi", "m_eta")
METERS = ("t", "shaft_speed", "friction_torque", "face_temperature", "coning")
TWO_PI = 2.0 * math.pi
#: the monitor's defaults the signals are made for
RI, RO, BETA = 0.03, 0.04, 1.0e-4
PROBE_ANGLES = (0.0, 120.0, 240.0)


def dsin(x: np.ndarray) -> np.ndarray:
    """sin(x) to about 1e-15, by reduction to [-pi, pi] and a Taylor polynomial: + - * only."""
    x = np.asarray(x, dtype=float)
    r = x - TWO_PI * np.rint(x / TWO_PI)
    r2 = r * r
    acc = np.zeros_like(r)
    for k in range(25, 0, -1):  # sum of (-1)^k r^(2k+1) / (2k+1)!, Horner in r^2
        acc = 1.0 - r2 * acc / ((2 * k) * (2 * k + 1))
    return r * acc


def dcos(x: np.ndarray) -> np.ndarray:
    """cos(x) by :func:`dsin`."""
    return dsin(np.asarray(x, dtype=float) + 0.5 * math.pi)


def wrap(angle: np.ndarray) -> np.ndarray:
    """An angle wrapped to [0, 2 pi) as the keyphasor gives it (exact operations only)."""
    w = angle - TWO_PI * np.floor(angle / TWO_PI)
    return np.where(w >= TWO_PI, w - TWO_PI, w)


def seal_blocks(
    seconds: float,
    speed: float = 1000.0,
    thin_from_s: float = math.inf,
    force_from_s: float = math.inf,
    t0: float = 0.0,
    whirl: float = 0.0,
) -> list[dict[str, np.ndarray]]:
    """10 ms blocks of a whirling seal: tilt, film (h_min and 3 probes), contact, meters rows.

    The tilts (50 urad) whirl at order 1 (and ``whirl`` x 10 urad at 0.47 orders,
    non-synchronous), the film is 10
    sigma thick (3.5 sigma from ``thin_from_s``, 1.5 sigma from 0.4 s after), the faces press
    with 60 N from ``force_from_s``; the probes see the plane of u_z and the tilts (a rotor
    run-out of 2e-5 rad on top), as the monitor's consistency check expects.
    """
    n_blocks = round(seconds / 0.01)
    out = []
    for b in range(n_blocks):
        k = np.arange(b * BLOCK + 1, (b + 1) * BLOCK + 1)
        t = t0 + k / FS
        tt = t - t0
        psi = speed * tt
        gxi = 5e-5 * dcos(psi) + whirl * 1e-5 * dcos(0.47 * psi)
        geta = 5e-5 * dsin(psi) + whirl * 1e-5 * dsin(0.47 * psi)
        h_level = np.where(tt < thin_from_s, 10.0, np.where(tt < thin_from_s + 0.4, 3.5, 1.5))
        h = SIGMA * h_level * (1.0 + 0.01 * dsin(3.0 * psi))
        # h_min = C0 + u_z - r_i g, g the tilt (thinnest at the inner radius)
        uz = h + RI * 5e-5 - C0
        runout = 2e-5
        probes = []
        for th_deg in PROBE_ANGLES:
            th = th_deg * math.pi / 180.0
            sin_th, cos_th = math.sin(th), math.cos(th)
            base = C0 + uz + BETA * (RO - RI)
            gap = base + RO * (gxi * sin_th - geta * cos_th) - runout * RO * dsin(th - psi)
            probes.append(gap)
        f = np.where(tt < force_from_s, 0.0, 60.0 * (1.0 + 0.1 * dsin(psi)))
        m = k % 10 == 0
        torque = 0.2 * (1.0 + 0.002 * dsin(7.0 * tt)) * np.where(tt < force_from_s, 1.0, 1.6)
        temp = 300.0 + 2.0 * tt + np.where(tt < force_from_s, 0.0, 40.0 * (tt - force_from_s))
        out.append(
            {
                "tilt": block_rows(
                    TILT, t=t, shaft_angle=wrap(psi), gamma_xi=gxi, gamma_eta=geta, u_z=uz
                ),
                "film": block_rows(
                    FILM, t=t, h_min=h, **{f"probe_{i}": g for i, g in enumerate(probes)}
                ),
                "contact": block_rows(CONTACT, t=t, f_z=f, m_xi=0.01 * f, m_eta=-0.01 * f),
                "meters": block_rows(
                    METERS,
                    t=t[m],
                    shaft_speed=speed,
                    friction_torque=torque[m],
                    face_temperature=temp[m],
                    coning=BETA,
                ),
            }
        )
    return out


LAYOUT = {"tilt": TILT, "film": FILM, "contact": CONTACT, "meters": METERS}


def feeds(
    blocks: list[dict[str, np.ndarray]], order: tuple[str, ...] = ("tilt", "film", "contact")
) -> list[tuple[Any, ...]]:
    """The ``feed`` calls of the blocks, each block's streams in ``order``."""
    return [
        ("feed", (kind, LAYOUT[kind], blk[kind]))
        for blk in blocks
        for kind in order
        if kind in blk and blk[kind].shape[0]
    ]


# ---------------------------------------------------------------------- the cases
def _whirl_into_contact() -> list[tuple[Any, ...]]:
    return feeds(seal_blocks(1.4, thin_from_s=0.5, force_from_s=1.0, whirl=1.0))


def inject_faults(blocks: list[dict[str, np.ndarray]]) -> list[dict[str, np.ndarray]]:
    """A fault every 5 blocks from the 10th to the 130th, of the kinds the monitor must survive.

    ``blocks``: per 10 ms, each stream's rows (the layouts :data:`TILT`, :data:`FILM`,
    :data:`CONTACT`), changed in place (a lost block: its stream's key deleted); returned.
    """
    for i, blk in enumerate(blocks):
        if not 10 <= i < 130:
            continue
        tilt, film = blk["tilt"], blk["film"]
        case, j = (i // 5) % 16, i % 5
        if case == 0 and j == 0:
            tilt[50, 2] = math.nan  # a non-finite tilt
        elif case == 1 and j == 1:
            del blk["tilt"]  # a lost tilt block: the frame is dropped, tracking restarts
        elif case == 2:
            film[:, 1] = 4.0e-6  # h_min stuck for 5 frames
        elif case == 3 and j == 3:
            tilt[100:, 1] = wrap(tilt[100:, 1] + 1.0)  # a double trigger
        elif case == 4:
            film[:, 3] = 0.0  # probe_1 out of its range
        elif case == 5:
            film[:, 4] += 2e-7  # probe_2 off what the others and u_z imply
        elif case == 6:
            tilt[:, 1] = tilt[0, 1]  # standstill (the keyphasor is lost), then the linear pieces
        elif case == 7 and j < 3:
            tilt[:, 1] = wrap(-tilt[:, 1])  # reverse rotation
        elif case == 8 and j == 2:
            del blk["contact"]  # a lost contact block
        elif case == 9 and j == 4:
            film[:, 2:] = math.nan  # no probe readings
        elif case == 10:
            film[:, 3] = 5.0e-6  # a stuck probe
        elif case == 11 and j == 1:
            tilt[20, 3] = 0.2  # gamma_eta outside the transducer's range
        elif case == 12 and j == 2:
            film[:, 2] = film[0, 2]  # a stuck probe for one frame, another not OK
            film[:, 4] = math.nan
        elif case == 13 and j == 0:
            del blk["film"]  # a lost film block
        elif case == 14 and j == 1:
            blk["contact"][7, 1] = math.inf  # a non-finite contact force
        elif case == 15 and j == 2:
            film[3, 1] = math.nan  # a non-finite h_min (its source or not)
    return blocks


def _hostile() -> list[tuple[Any, ...]]:
    blocks = inject_faults(seal_blocks(1.6, thin_from_s=1.2))
    ops = feeds(blocks)
    k = 3 * len(ops) // 4 // 3 * 3  # the clock goes back (a restarted source), then on again
    return ops[:k] + feeds(blocks[10:14]) + ops[k:]


def _late_and_lost() -> list[tuple[Any, ...]]:
    """Streams out of step: a burst ahead, blocks lost, late, repeated; unusable messages."""
    blocks = seal_blocks(1.5, thin_from_s=0.9)
    ops: list[tuple[Any, ...]] = []
    for i in range(0, 30):  # the tilt stream 30 blocks ahead, then the others
        ops += feeds([blocks[i]], ("tilt",))
    for i in range(0, 30):
        ops += feeds([blocks[i]], ("contact", "film"))
    i = 30
    while i < len(blocks):
        blk = blocks[i]
        if i == 40:  # tilt 40 lost: the frame is dropped once tilt 41 comes; contact 40 late
            ops += feeds([blk], ("film",)) + feeds([blocks[41]], ("tilt", "film"))
            ops += feeds([blk], ("contact",)) + feeds([blocks[41]], ("contact",))
            i += 2
            continue
        if i == 55:  # film 55 lost: dropped once film 56 comes
            ops += feeds([blk], ("tilt", "contact"))
        elif i == 70:  # the same tilt block twice (two sources?)
            ops += feeds([blk], ("tilt", "tilt", "film", "contact"))
        elif i == 90:  # unusable messages between
            ops += [("feed", ("film", ("t", "gap"), blk["film"][:, :2]))]
            ops += [("feed", ("tilt", TILT, blk["tilt"][:0]))]
            ops += [("reject", ("tilt", "tilt: malformed block: a test"))]
            ops += feeds([blk], ("film", "tilt", "contact"))
        else:
            ops += feeds([blk], ("film", "tilt", "contact"))
        i += 1
    return ops


def _meters_around_their_frames() -> list[tuple[Any, ...]]:
    """The meter stream before, after and between its frames; a bad meter block."""
    blocks = seal_blocks(2.4, force_from_s=1.6)
    ops: list[tuple[Any, ...]] = []
    for i, blk in enumerate(blocks):
        met = blk["meters"].copy()
        met[:, 4] = BETA * (1.0 + 0.2 * i / len(blocks))  # thermal coning grows
        if i == 60:
            met[1, 2] = math.nan  # a bad meter block: ignored
        if i % 3 == 0:
            ops += [("feed", ("meters", METERS, met)), *feeds([blk])]
        elif i % 3 == 1:
            ops += [*feeds([blk]), ("feed", ("meters", METERS, met))]
        else:
            ops += [*feeds([blk], ("tilt",)), ("feed", ("meters", METERS, met))]
            ops += feeds([blk], ("film", "contact"))
    return ops


def _two_sources_then_one() -> list[tuple[Any, ...]]:
    blocks = seal_blocks(1.6)
    other = seal_blocks(0.5, t0=500.0)
    ops = feeds(blocks[:40])
    for i in range(40, 90):
        ops += feeds([blocks[i]])
        if i - 40 < len(other):
            ops += feeds([other[i - 40]])
    return ops + feeds(blocks[90:])


def _live_timing() -> list[tuple[Any, ...]]:
    """Wall times: the contact stream falls silent, then the data stop (the stale timeout)."""
    blocks = seal_blocks(1.6)
    ops: list[tuple[Any, ...]] = []
    for i, blk in enumerate(blocks):
        order = ("tilt", "film") if 30 <= i < 110 else ("contact", "tilt", "film")
        ops += [("feed", (k, LAYOUT[k], blk[k], i * 0.01)) for k in order]
        ops += [("check_stale", (i * 0.01,))]
    for k in range(1, 20):  # nothing comes: STALE after the timeout
        ops += [("check_stale", (len(blocks) * 0.01 + 0.1 * k,))]
    return ops


def _node_calls() -> list[tuple[Any, ...]]:
    """Latching alarms reset, settings changed at run time, the seal's report, changes taken."""
    from seal_monitor_pkg.core.settings import MonitorSettings

    blocks = seal_blocks(2.0, thin_from_s=0.4, force_from_s=0.6)
    ops = [*feeds(blocks[:70]), ("take_changes", ()), ("reset_alarms", ())]
    seal = {"surface_sigma_m": repr(2 * SIGMA), "clearance_m": repr(C0)}
    ops += [("note_seal", (seal,))]
    ops += [*feeds(blocks[70:110]), ("reset_alarms", ())]
    base = {"surface_sigma": SIGMA, "clearance": C0, "latching": True}
    ops += [("configure", (MonitorSettings(**base, film_source="probes"),))]
    ops += [*feeds(blocks[110:150]), ("take_changes", ())]
    ops += [("configure", (MonitorSettings(**base, samples_per_revolution=48),))]
    return ops + feeds(blocks[150:]) + [("flush", ()), ("take_changes", ())]


#: name -> (settings keywords, use_contact_channel, the calls)
CASES: dict[str, tuple[dict[str, Any], bool, Callable[[], list[tuple[Any, ...]]]]] = {
    "whirl_into_contact": ({}, True, _whirl_into_contact),
    "whirl_into_contact_probes": ({"film_source": "probes"}, True, _whirl_into_contact),
    "hostile": (
        {"stuck_time_s": 0.03, "keyphasor_timeout_s": 0.03, "clock_fault_hold_s": 0.05},
        True,
        _hostile,
    ),
    "hostile_probes": (
        {
            "film_source": "probes",
            "stuck_time_s": 0.03,
            "keyphasor_timeout_s": 0.03,
            "clock_fault_hold_s": 0.05,
        },
        True,
        _hostile,
    ),
    "late_and_lost": ({}, True, _late_and_lost),
    "meters": ({"temperature_rate_window_s": 0.2}, True, _meters_around_their_frames),
    "two_sources": ({"clock_fault_hold_s": 0.1}, True, _two_sources_then_one),
    "live_timing": ({}, True, _live_timing),
    "without_contact_channel": ({}, False, _whirl_into_contact),
    "node_calls": ({"latching": True}, True, _node_calls),
}


# ---------------------------------------------------------------------- records
def _plain(value: Any) -> Any:
    """A call's result as JSON values (events, statuses)."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if hasattr(value, "indicator"):  # an AlarmEvent
        e = value
        return [e.t, e.indicator, e.level, e.previous, e.onset_t, e.value, e.reason]
    if hasattr(value, "level") and hasattr(value, "values"):  # a Status
        return [value.level, value.message, value.t, dict(value.values)]
    return repr(value)


def run_case(name: str, analyser_class: type) -> dict[str, Any]:
    """Replay case ``name`` through ``analyser_class``; its record (JSON values)."""
    from seal_monitor_pkg.core.settings import MonitorSettings

    kwargs, use_contact, make = CASES[name]
    settings = MonitorSettings(surface_sigma=SIGMA, clearance=C0, **kwargs)
    frames: list[list[Any]] = []
    last_status: dict[str, str] = {}

    def record(an: Any) -> None:
        status = an.status().values
        changed = {k: v for k, v in status.items() if last_status.get(k) != v}
        last_status.clear()
        last_status.update(status)
        frames.append(
            [
                an.t,
                dict(an.values),
                {n: [c.level, c.live_level, c.onset_t] for n, c in an.channels.items()},
                [an.overall_level, an.overall_message, an.quality],
                changed,
            ]
        )

    an = _observed(analyser_class, record)(settings, use_contact_channel=use_contact)
    calls = [[op, _plain(getattr(an, op)(*args))] for op, args in make()]
    final = [an.frames, an.frames_incomplete, an.late_blocks, an.clock_faults, dict(an.unusable)]
    return {"frames": frames, "calls": calls, "final": final}


def _observed(analyser_class: type, record: Callable[[Any], None]) -> type:
    """``analyser_class`` calling ``record(analyser)`` after every analysed frame."""

    class Observed(analyser_class):  # type: ignore[misc, valid-type]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            if hasattr(self, "on_frame"):
                self.on_frame = record

        if not hasattr(analyser_class, "analyse"):  # the analyser of before: its frame method

            def _frame(self, *args: Any) -> Any:
                out = super()._frame(*args)
                record(self)
                return out

    return Observed


def differences(a: Any, b: Any, where: str = "", rel: float = 0.0) -> Iterator[str]:
    """Where records ``a`` and ``b`` differ: floats within ``rel`` (NaN equal NaN), else equal."""
    if isinstance(a, float) and isinstance(b, float):
        if not ((math.isnan(a) and math.isnan(b)) or a == b or abs(a - b) <= rel * abs(b)):
            yield f"{where}: {a!r} != {b!r}"
    elif isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            yield f"{where}: keys {sorted(set(a) ^ set(b))}"
        for k in a.keys() & b.keys():
            yield from differences(a[k], b[k], f"{where}.{k}", rel)
    elif isinstance(a, list | tuple) and isinstance(b, list | tuple):
        if len(a) != len(b):
            yield f"{where}: {len(a)} != {len(b)} items"
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            yield from differences(x, y, f"{where}[{i}]", rel)
    elif a != b:
        yield f"{where}: {a!r} != {b!r}"
