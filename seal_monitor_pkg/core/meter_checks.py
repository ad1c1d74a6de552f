"""Plausibility of the meter stream: a meter reading that cannot be right is not OK, no contact.

The meters feed two contact indicators (``torque_rise``, ``temperature_rate``); a faulty meter
must not raise them (a channel is OK only if its transducer is; a not-OK channel does not alarm).
The rules, each for what a seal cannot do:

* **the friction torque of a turning seal does not vanish**: a reading of zero while the shaft
  turns (at least ``METER_MIN_SPEED``; below zero turning forward), or an apparent viscosity
  T / (n J) below :data:`TORQUE_FALL_LIMIT` of its baseline (the film and the speed are
  normalised out, so no operating change does that), is a dropped-out torque meter: the row
  takes no part in the baseline or the rise. (Without the rule the baseline follows the dead
  reading down and the meter's return reads as a rise of 100 % and more: ERROR.)
* **the face temperature is a thermal mass**: it does not step by more than
  :data:`TEMPERATURE_STEP_MAX_K` between two meter samples (a dropout to a value, a spike, the
  jump when a stuck reading lets go); at a step the rate's window starts again after it, so the
  step is no rate. A reading exactly constant for ``stuck_time_s`` (the stuck rule of the tilt
  and film channels) is not OK: the rate is withheld while it lasts.
* **the coning a reading implies is the film's**: a coning reading that jumps by more than
  :data:`CONING_STEP_MAX_RAD` starts the torque's baseline again (the indicator normalises by
  the film's shear integral, formed with the reported coning).

What they cannot tell from a real change: a torque or a face temperature that drifts (a rise is
what the indicators measure; the torque's baseline follows a drift slower than its time
constant allows, docs/alarm_testing.md), and a coning reading that drifts.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "CONING_STEP_MAX_RAD",
    "TEMPERATURE_STEP_MAX_K",
    "TORQUE_FALL_LIMIT",
    "TemperatureCheck",
    "coning_stepped",
    "torque_dropped_out",
]

#: an apparent viscosity below this fraction of its baseline's is a torque meter that dropped
#: out (the lowest of the catalogue's clean runs, offline: 0.40, in `flat_face_failure`'s heavy
#: contact)
TORQUE_FALL_LIMIT = 0.2
#: the largest step of the face temperature between two meter samples (K): 2000 K/s at the
#: default 2048 Hz meter rate, far beyond any heating a contact gives (the catalogue: < 6 K/s)
TEMPERATURE_STEP_MAX_K = 1.0
#: the largest change of the reported coning between two meter blocks that is the same film
#: (rad): thermal coning moves it by k_beta dT, 1.4e-6 rad per 10 ms at 10 K/s by default
CONING_STEP_MAX_RAD = 1.0e-5


def torque_dropped_out(torque: float, speed: float, x: float, baseline: float | None) -> bool:
    """Whether a torque reading (N m) at shaft speed ``speed`` (rad/s, turning) has dropped out.

    ``x`` is its apparent viscosity T / (|n| J), ``baseline`` the indicator's (None: not yet).
    """
    if torque == 0.0 or (speed > 0.0 and torque < 0.0):
        return True
    return baseline is not None and baseline > 0.0 and x < TORQUE_FALL_LIMIT * baseline


def coning_stepped(before: float | None, now: float) -> bool:
    """Whether the reported coning jumped from ``before`` to ``now`` (rad): another film."""
    return before is not None and abs(now - before) > CONING_STEP_MAX_RAD


class TemperatureCheck:
    """The face temperature's checks, with what they carry from block to block."""

    def __init__(self, stuck_time_s: float) -> None:
        self.stuck_time_s = float(stuck_time_s)
        self.reset()

    def reset(self) -> None:
        """Forget the stream (a restarted source)."""
        self._last = math.nan
        self._run_since = math.nan  # data time the current run of equal readings began

    def check(self, t: np.ndarray, temp: np.ndarray) -> tuple[np.ndarray, bool, str | None]:
        """The checks of a block of finite rows, in data-time order.

        Returns the rows where the reading steps (the rate's window starts again there),
        whether it is stuck at the block's end, and why it is not OK (None when it is).
        """
        # one pass over the rows as Python floats (20 a block at the default rates): the same
        # IEEE comparisons and differences as numpy's elementwise ones on the arrays, without a
        # dozen numpy calls on 20 elements (docs/performance.md, "The monitor core on set 2")
        prev = self._last
        since = self._run_since
        limit = TEMPERATURE_STEP_MAX_K
        steps: list[bool] = []
        first: tuple[int, float] | None = None  # the first step: its row and the reading before
        times = t.tolist()
        for i, value in enumerate(temp.tolist()):
            stepped = abs(value - prev) > limit  # False against NaN (the first)
            steps.append(stepped)
            if stepped and first is None:
                first = (i, prev)
            if value != prev:  # a new run of equal readings begins here
                since = times[i]
            prev = value
        self._last = prev
        self._run_since = since
        stuck = times[-1] - since >= self.stuck_time_s
        why = None
        if first is not None:
            i, before = first
            step = float(temp[i]) - before
            why = f"face_temperature stepped by {step:.3g} K at t = {times[i]:.3f} s"
        elif stuck:
            why = f"face_temperature stuck for {times[-1] - since:.2f} s"
        return np.array(steps, dtype=bool), stuck, why
