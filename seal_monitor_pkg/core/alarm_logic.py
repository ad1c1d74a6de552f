"""The last stage of the monitor: the indicators' alarm channels and the overall contact level.

:class:`AlarmLogic` owns one :class:`~seal_monitor_pkg.core.alarms.AlarmChannel` per indicator
(setpoints, delays, deadband, latching), the overall level and its message (the worst
channel's; STALE with the reason when the data cannot be used), the events of both, and the
level changes not yet taken by the publisher. Plain Python, no ROS.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from .alarms import DANGER, OK, STALE, AlarmChannel, AlarmEvent, ChannelState, describe_state
from .settings import INDICATORS, MonitorSettings

__all__ = ["AlarmLogic", "Status"]


@dataclass
class Status:
    """A level with its message, data time and key-value pairs (as a DiagnosticStatus has them)."""

    level: int
    message: str
    t: float
    values: dict[str, str] = field(default_factory=dict)


class AlarmLogic:
    """The alarm channels, the overall level, their events and the changes to publish.

    ``status_of()`` forms the full status at a level change (the analyser's, with its counts
    and values), kept for :meth:`take_changes`.
    """

    #: level changes kept for :meth:`take_changes` between two calls
    MAX_KEPT_CHANGES = 100

    def __init__(self, settings: MonitorSettings, status_of: Callable[[], Status]) -> None:
        self.settings = settings
        self._status_of = status_of
        self.channels = {
            name: AlarmChannel(name, settings.setpoints(name), INDICATORS[name].unit)
            for name in INDICATORS
        }
        self.events: list[AlarmEvent] = []
        self.overall_events: list[tuple[float, int, int, str]] = []  # (t, level, previous, message)
        self._changes: list[Status] = []  # statuses of the level changes not yet taken
        self.overall_level = STALE
        self._message = "no data yet"
        #: a message formed when first read: (its first word, the states of the channels it
        #: describes, the notes after them), or None (``_message`` is the message)
        self._message_of: tuple[str, list[ChannelState], list[str]] | None = None
        #: the enabled channels in order, and the settings (the object) they were read from
        self._enabled: list[tuple[str, AlarmChannel]] = []
        self._enabled_of: MonitorSettings | None = None

    @property
    def overall_message(self) -> str:
        """What the overall level says."""
        if self._message_of is not None:
            word, states, notes = self._message_of
            self._message = f"{word}: " + "; ".join([*map(describe_state, states), *notes])
            self._message_of = None
        return self._message

    @overall_message.setter
    def overall_message(self, message: str) -> None:
        self._message, self._message_of = message, None

    def configure(self, settings: MonitorSettings) -> None:
        """New setpoints (the channels' states kept, their delays restart)."""
        self.settings = settings
        for name, ch in self.channels.items():
            ch.configure(settings.setpoints(name))

    def forget_level(self) -> None:
        """Back to 'no data yet' (the data were forgotten), without an event."""
        self.overall_level = STALE
        self.overall_message = "no data yet"

    def update(self, t: float, values: Mapping[str, float]) -> list[AlarmEvent]:
        """Evaluate the enabled channels whose indicator has a value; their level changes."""
        s = self.settings
        if self._enabled_of is not s:  # the enabled channels, formed once per settings
            self._enabled = [(n, ch) for n, ch in self.channels.items() if s.enabled(n)]
            self._enabled_of = s
        events: list[AlarmEvent] = []
        for name, ch in self._enabled:
            val = values.get(name, math.nan)
            if not math.isfinite(val):
                continue
            ev = ch.update(t, val)
            if ev is not None:
                events.append(ev)
                self.events.append(ev)
        return events

    def update_overall(
        self,
        t: float,
        film_margin: float,
        probe_status: Mapping[str, str],
        film_problem: str | None = None,
        meter_problem: str | None = None,
    ) -> None:
        """Set the overall level: the worst indicator's.

        ``meter_problem``: why a meter reading is not OK (a note in an OK message, no alarm).

        When the film cannot be measured (``film_problem``) the film margin is left out: STALE
        unless another indicator alarms (its message then says why the film margin is missing).
        """
        channels = [
            ch for n, ch in self.channels.items() if film_problem is None or n != "film_margin"
        ]
        worst = max([ch.level for ch in channels], default=OK)
        # the states the message describes (their words formed when the message is read: a
        # consumer reads a few a second, the analyser forms one a frame)
        states = [ch.state() for ch in channels if ch.level == worst and worst > OK]
        notes = []
        if film_problem is not None:
            if worst == OK:
                self.set_overall(t, STALE, film_problem)
                return
            notes.append(f"film margin not measured ({film_problem})")
        word = "heavy contact / instability" if worst == DANGER else "contact suspected"
        if worst > OK and worst == self.overall_level:  # no change: what set_overall does then
            self._message_of = (word, states, notes)
            return
        if worst == OK:
            msg = f"no contact: film margin {film_margin:.2f} sigma"
            notes = [f"{n} {st}" for n, st in probe_status.items() if st != "ok"]
            if meter_problem is not None:
                notes.append(f"meters not OK: {meter_problem}")
            if notes:
                msg += " (" + "; ".join(notes) + ")"
        else:
            msg = f"{word}: " + "; ".join([*map(describe_state, states), *notes])
        self.set_overall(t, worst, msg)

    def set_overall(self, t: float, level: int, message: str) -> Status | None:
        """The overall level and message; the status at a change (also kept), else None."""
        changed = level != self.overall_level
        prev = self.overall_level
        self.overall_level = level
        self.overall_message = message
        if changed:
            self.overall_events.append((t, level, prev, message))
            st = self._status_of()
            if len(self._changes) < self.MAX_KEPT_CHANGES:  # bounded (offline nobody takes
                self._changes.append(st)  # them); the first changes, the trip among them, kept
            return st
        return None

    def reset(self, t: float) -> list[AlarmEvent]:
        """Clear latched alarms whose condition has gone (the overall level is the caller's)."""
        out = []
        for ch in self.channels.values():
            ev = ch.reset(t)
            if ev is not None:
                out.append(ev)
                self.events.append(ev)
        return out

    def onset_t(self) -> float:
        """Data time the condition behind the current overall level began (nan if OK)."""
        lv = [
            ch.onset_t
            for ch in self.channels.values()
            if ch.level == self.overall_level and ch.level > OK
        ]
        return min(lv) if lv else math.nan

    @property
    def changes_pending(self) -> bool:
        """Level changes not yet taken (:meth:`take_changes`)."""
        return bool(self._changes)

    def take_changes(self) -> list[Status]:
        """The statuses of the overall level changes since the last call, oldest first."""
        out, self._changes = self._changes, []
        return out
