"""Alarm state machine of one indicator, in the manner of a machinery protection system.

Bently Nevada 3500-style semantics (docs/alarms.md):

* two setpoints, ``alert`` (level ALERT, diagnostics WARN) and ``danger`` (level DANGER,
  diagnostics ERROR), on the high side (``high_is_bad``) or the low side;
* on-delay: a level is entered once its setpoint has been violated continuously for
  ``on_delay_s`` of data time (0 = at the first violating evaluation);
* off-delay with deadband: a level is left once the value has been back inside the
  setpoint by at least ``deadband`` continuously for ``off_delay_s``;
* latching (optional): the level reached is held until :meth:`reset`, which clears it
  only if the condition is gone (an active alarm cannot be reset away).

Time is the data time of the evaluations (the samples' ``t``), so a recorded run
analysed offline gives the same events as the live monitor did.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from seal_sim_pkg.interface.contract import ERROR, LEVEL_NAMES, OK, STALE, WARN

__all__ = [
    "ALERT",
    "DANGER",
    "LEVEL_NAMES",
    "OK",
    "STALE",
    "AlarmChannel",
    "AlarmEvent",
    "Setpoints",
]

#: the protection system's names for the diagnostic levels its setpoints raise
ALERT = WARN
DANGER = ERROR


@dataclass(frozen=True)
class Setpoints:
    """Setpoints and semantics of one alarm channel (validated: danger at least as bad as alert)."""

    alert: float
    danger: float
    high_is_bad: bool = True
    deadband: float = 0.0
    on_delay_s: float = 0.0
    off_delay_s: float = 0.0
    latching: bool = False

    def __post_init__(self) -> None:
        for name in ("alert", "danger", "deadband", "on_delay_s", "off_delay_s"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"setpoint '{name}' = {v!r} is not finite")
        for name in ("deadband", "on_delay_s", "off_delay_s"):
            if getattr(self, name) < 0:
                raise ValueError(f"setpoint '{name}' = {getattr(self, name)!r} must be >= 0")
        worse = self.danger >= self.alert if self.high_is_bad else self.danger <= self.alert
        if not worse:
            side = ">=" if self.high_is_bad else "<="
            raise ValueError(
                f"danger setpoint {self.danger!r} must be {side} alert setpoint {self.alert!r} "
                f"({'high' if self.high_is_bad else 'low'} values are bad)"
            )

    def level_of(self, value: float) -> int:
        """Level the value violates, ignoring delays and deadband."""
        if self.high_is_bad:
            return DANGER if value >= self.danger else ALERT if value >= self.alert else OK
        return DANGER if value <= self.danger else ALERT if value <= self.alert else OK

    def clear_of(self, value: float, level: int) -> bool:
        """True if ``value`` is back inside the setpoint of ``level`` by the deadband."""
        sp = self.danger if level == DANGER else self.alert
        return value < sp - self.deadband if self.high_is_bad else value > sp + self.deadband


@dataclass(frozen=True)
class AlarmEvent:
    """A change of a channel's reported level."""

    t: float  #: data time of the change (s)
    indicator: str
    level: int  #: new level (OK, ALERT, DANGER)
    previous: int
    onset_t: float  #: data time the condition behind the new level began (s)
    value: float
    reason: str


class AlarmChannel:
    """Alarm state of one indicator."""

    def __init__(self, name: str, setpoints: Setpoints, unit: str = "") -> None:
        self.name = name
        self.unit = unit
        self.setpoints = setpoints
        self.live_level = OK  # without latching
        self.level = OK  # reported (latched when latching)
        self.value = math.nan
        self.onset_t = math.nan
        #: per level: data time since its setpoint is violated / since the value is clear of it by
        #: the deadband
        self._violating_since: dict[int, float | None] = {ALERT: None, DANGER: None}
        self._clear_since: dict[int, float | None] = {ALERT: None, DANGER: None}
        self._onsets: dict[int, float] = {ALERT: math.nan, DANGER: math.nan}

    def configure(self, setpoints: Setpoints) -> None:
        """New setpoints from now on (state kept; delays restart)."""
        self.setpoints = setpoints
        self._violating_since = {ALERT: None, DANGER: None}
        self._clear_since = {ALERT: None, DANGER: None}

    def update(self, t: float, value: float) -> AlarmEvent | None:
        """Feed one evaluation; returns the event if the reported level changed."""
        sp = self.setpoints
        self.value = value
        raw = sp.level_of(value)
        # (the state's dicts as locals: a channel per indicator is updated every frame)
        violating, clear = self._violating_since, self._clear_since
        for lvl in (ALERT, DANGER):
            if raw >= lvl:
                if violating[lvl] is None:
                    violating[lvl] = t
                clear[lvl] = None
            else:
                violating[lvl] = None
                if sp.clear_of(value, lvl):
                    if clear[lvl] is None:
                        clear[lvl] = t
                else:
                    clear[lvl] = None
        # raise
        up = OK
        on_by = sp.on_delay_s - 1e-12
        for lvl in (ALERT, DANGER):
            since = violating[lvl]
            if since is not None and t - since >= on_by:
                up = lvl
        new = self.live_level
        if up > new:
            new = up
            for lvl in range(self.live_level + 1, up + 1):
                onset = violating[lvl]  # set: every level up to ``up`` is violated
                self._onsets[lvl] = math.nan if onset is None else onset
        # lower (each level only after its own off-delay with deadband)
        while new > up and new > OK:
            since = clear[new]
            if since is not None and t - since >= sp.off_delay_s - 1e-12:
                new -= 1
            else:
                break
        self.live_level = new
        reported = max(self.level, new) if sp.latching else new
        return self._set(t, reported)

    def reset(self, t: float) -> AlarmEvent | None:
        """Clear a latched level down to the live one (an active condition stays)."""
        return self._set(t, self.live_level, reason_prefix="reset: ")

    def _set(self, t: float, level: int, reason_prefix: str = "") -> AlarmEvent | None:
        if level == self.level:
            return None
        prev = self.level
        self.level = level
        self.onset_t = self._onsets.get(level, math.nan) if level > OK else math.nan
        return AlarmEvent(
            t, self.name, level, prev, self.onset_t, self.value, reason_prefix + self.describe()
        )

    def state(self) -> ChannelState:
        """What :meth:`describe` reads, as a value (the words formed from it later)."""
        return (self.name, self.unit, self.setpoints, self.value, self.level, self.live_level)

    def describe(self) -> str:
        """The state in words, as the alarm message says it."""
        return describe_state(self.state())


#: (name, unit, setpoints, value, level, live level) of a channel (AlarmChannel.state)
ChannelState = tuple[str, str, Setpoints, float, int, int]


def describe_state(state: ChannelState) -> str:
    """A channel's state in words (:meth:`AlarmChannel.describe`)."""
    name, unit, sp, value, level, live_level = state
    v = f"{value:.4g}{(' ' + unit) if unit else ''}"
    rel = ">=" if sp.high_is_bad else "<="
    if level > live_level:
        which = "danger" if level == DANGER else "alert"
        return f"{name} reached {which} (latched; now {v}, awaiting reset)"
    if level > sp.level_of(value) and math.isfinite(value):
        which = "danger" if level == DANGER else "alert"
        return (
            f"{name} {v} back inside {which} {getattr(sp, which):g}, clearing after the off-delay"
        )
    if level == DANGER:
        return f"{name} {v} {rel} danger {sp.danger:g}"
    if level == ALERT:
        return f"{name} {v} {rel} alert {sp.alert:g}"
    return f"{name} {v} normal"
