"""What the monitor reports: its overall status, an indicator's status, the seal it is set for.

The statuses (the alarm topic's and /diagnostics' key-value pairs, docs/alarms.md) are formed
from the analyser's stages at the moment they are asked for: the overall level and message
(:class:`~seal_monitor_pkg.core.alarm_logic.AlarmLogic`), the check stages' counts, the
indicators' values and levels, the probes' health and the seal's parameters. Plain Python, no
ROS.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Protocol

from seal_sim_pkg.interface.seal import parse_seal_values, seal_mismatches, seal_values

from .alarm_logic import Status
from .alarms import LEVEL_NAMES, STALE, AlarmChannel
from .settings import INDICATORS, MonitorSettings

__all__ = [
    "Analysed",
    "Counts",
    "indicator_status",
    "overall_status",
    "seal_mismatch",
    "seal_parameters",
]


class Counts(Protocol):
    """The check stages' counts, live (the stages) or as of a frame (:class:`FrontCounts`)."""

    @property
    def frames(self) -> int:
        """Frames analysed (STALE ones included)."""
        ...

    @property
    def frames_incomplete(self) -> int:
        """Frames dropped: their tilt or film block never came."""
        ...

    @property
    def late_blocks(self) -> int:
        """Blocks that came after their frame went on."""
        ...

    @property
    def clock_faults(self) -> int:
        """Data-clock faults."""
        ...

    @property
    def unusable(self) -> dict[str, int]:
        """Unusable messages per stream kind."""
        ...

    @property
    def last_unusable(self) -> str:
        """Why the last unusable message was."""
        ...

    @property
    def data_gaps(self) -> int:
        """Breaks in the sample clock between analysed frames."""
        ...

    @property
    def samples_missing(self) -> int:
        """The samples those breaks cover."""
        ...

    @property
    def revolutions(self) -> int:
        """Revolutions tracked."""
        ...

    @property
    def shaft_speed(self) -> float:
        """Shaft speed over the last tracked frame (rad/s)."""
        ...

    @property
    def meter_blocks(self) -> int:
        """Meter blocks read into the indicators."""
        ...


class Analysed(Protocol):
    """What the statuses read of the analyser (:class:`.analyser.SealAnalyser`)."""

    settings: MonitorSettings
    quality: str
    t: float
    values: dict[str, float]
    seal_mismatch: str
    probe_status: dict[str, str]

    @property
    def overall_level(self) -> int:
        """The overall level."""
        ...

    @property
    def overall_message(self) -> str:
        """Its message."""
        ...

    @property
    def channels(self) -> dict[str, AlarmChannel]:
        """The indicators' alarm channels."""
        ...

    def onset_t(self) -> float:
        """When the condition behind the overall level began."""
        ...


def seal_parameters(s: MonitorSettings) -> dict[str, Any]:
    """The shared seal parameters the monitor is set for (probe radius made explicit)."""
    return {
        "surface_sigma": s.surface_sigma,
        "clearance": s.clearance,
        "inner_radius": s.inner_radius,
        "outer_radius": s.outer_radius,
        "coning": s.coning,
        "probe_angles_deg": list(s.probe_angles_deg),
        "probe_radius": s.probe_radius or s.outer_radius,
    }


def seal_mismatch(s: MonitorSettings, reported: Mapping[str, str]) -> str:
    """How the seal its simulator reports (its status values) differs from the settings ('')."""
    return "; ".join(seal_mismatches(seal_parameters(s), parse_seal_values(reported)))


def overall_status(an: Analysed, c: Counts) -> Status:
    """The overall contact status (what the alarm topic carries), with the stages' counts ``c``."""
    vals = {
        "level": LEVEL_NAMES[an.overall_level],
        "data_quality": an.quality,
        "onset_time_s": f"{an.onset_t():.6f}",
        "data_time_s": f"{an.t:.6f}",
        "shaft_speed_rad_s": f"{c.shaft_speed:.6g}",
        "revolutions": str(c.revolutions),
        "frames_incomplete": str(c.frames_incomplete),
        "data_gaps": str(c.data_gaps),
        "samples_missing": str(c.samples_missing),
        "unusable_messages": str(sum(c.unusable.values())),
        "last_unusable": c.last_unusable,
        "clock_faults": str(c.clock_faults),
        "late_blocks": str(c.late_blocks),
        "h_min_over_C0": f"{an.values.get('h_min_over_C0', math.nan):.6g}",
        **seal_values(seal_parameters(an.settings)),
        "seal_mismatch": an.seal_mismatch,
        "film_source": an.settings.film_source,
        **{f"{name}_status": status for name, status in an.probe_status.items()},
    }
    for name, ch in an.channels.items():
        vals[name] = f"{an.values.get(name, math.nan):.6g}"
        vals[f"{name}_level"] = LEVEL_NAMES[ch.level]
    return Status(an.overall_level, an.overall_message, an.t, vals)


def indicator_status(an: Analysed, name: str) -> Status:
    """The status of one indicator (STALE when the data are)."""
    ch = an.channels[name]
    level = STALE if an.overall_level == STALE else ch.level
    msg = an.quality if level == STALE else ch.describe()
    spec = INDICATORS[name]
    sp = ch.setpoints
    vals = {
        "value": f"{an.values.get(name, math.nan):.6g}",
        "unit": spec.unit,
        "alert": f"{sp.alert:g}",
        "danger": f"{sp.danger:g}",
        "onset_time_s": f"{ch.onset_t:.6f}",
        "enabled": str(an.settings.enabled(name)).lower(),
    }
    return Status(level, msg, an.t, vals)
