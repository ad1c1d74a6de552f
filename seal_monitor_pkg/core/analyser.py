"""Streaming seal analyser: order tracking, spectra, Poincare sampling, contact indicators, alarms.

Plain numpy/scipy, no ROS. Fed with the simulator's blocks (docs/interfaces.md), in any
interleaving of the three streams, :class:`SealAnalyser` is a pipeline of stages, each with its
own state (docs/architecture.md, "The monitor pipeline"):

* the check stages (:class:`~seal_monitor_pkg.core.pipeline.CheckedFrames`): the blocks joined
  into frames (:mod:`~seal_monitor_pkg.core.assembler`), each frame's data quality and the
  probes' film (:mod:`~seal_monitor_pkg.core.checks`), the shaft angle and a lost keyphasor
  (:class:`~seal_monitor_pkg.core.tracking.ShaftAngle`), the meter stream paired with the frames
  (:mod:`~seal_monitor_pkg.core.meters`). A frame is analysed once its tilt and film blocks (and
  the contact block, when that channel is in use) are all in, so the result depends on the data
  only, never on arrival order: a bag analysed offline gives the live monitor's events. Bad
  data never raises a contact alarm: the indicators are not updated and the status is STALE.
* :class:`~seal_monitor_pkg.core.tracking.OrderTracker`: the tilts resampled to
  ``samples_per_revolution`` points per revolution (speed changes handled), their order spectra
  (one-sided and full: positive orders forward whirl, negative reverse), the once-per-revolution
  (Poincare) points, and the indicators from them;
* :class:`~seal_monitor_pkg.core.alarm_logic.AlarmLogic`: the indicators' alarm channels
  (seal_monitor_pkg.settings.INDICATORS) and the overall level.

Offline, the reader process runs the check stages beside the analyser and hands it their
frames (:meth:`SealAnalyser.analyse`; :mod:`seal_monitor_pkg.core.reader`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import numpy as np

from seal_sim_pkg.interface.seal import parse_seal_values, seal_mismatches, seal_values

from .alarm_logic import AlarmLogic, Status
from .alarms import LEVEL_NAMES, STALE, AlarmChannel, AlarmEvent
from .assembler import FrameAssembler
from .frame import REQUIRED_CHANNELS, block_problem
from .meters import film_shear_integral
from .numerics import min_of_median5
from .pipeline import FRAME_VALUES, Checked, CheckedFrame, CheckedFrames, ClockStale
from .settings import INDICATORS, MonitorSettings
from .spectra import Spectrum, harmonic_count, nonsync_fraction, order_spectra, poincare_scatter
from .tracking import OrderTracker

__all__ = [
    "REQUIRED_CHANNELS",
    "SealAnalyser",
    "Spectrum",
    "Status",
    "block_problem",
    "film_shear_integral",
    "harmonic_count",
    "nonsync_fraction",
    "order_spectra",
    "poincare_scatter",
]

_SIZES = ("samples_per_revolution", "spectrum_revolutions", "spectrum_averages", "poincare_points")


class Counts(Protocol):
    """The check stages' counts, live or as of a frame."""

    @property
    def frames(self) -> int: ...
    @property
    def frames_incomplete(self) -> int: ...
    @property
    def late_blocks(self) -> int: ...
    @property
    def clock_faults(self) -> int: ...
    @property
    def unusable(self) -> dict[str, int]: ...
    @property
    def last_unusable(self) -> str: ...
    @property
    def data_gaps(self) -> int: ...
    @property
    def samples_missing(self) -> int: ...
    @property
    def revolutions(self) -> int: ...
    @property
    def shaft_speed(self) -> float: ...
    @property
    def meter_blocks(self) -> int: ...


def _counted(name: str) -> property:
    """An analyser attribute that reads the check stages' count ``name``."""
    return property(lambda self: getattr(self._counts, name), doc=f"The check stages' {name}.")


class SealAnalyser:
    """Streaming analyser and alarm logic of the seal monitor (see module docstring)."""

    MAX_PENDING_FRAMES = FrameAssembler.MAX_PENDING_FRAMES
    CONTACT_WAITING_FRAMES = FrameAssembler.CONTACT_WAITING_FRAMES
    CONTACT_SILENT_S = FrameAssembler.CONTACT_SILENT_S
    MAX_KEPT_CHANGES = AlarmLogic.MAX_KEPT_CHANGES

    def __init__(
        self, settings: MonitorSettings | None = None, use_contact_channel: bool = True
    ) -> None:
        self.settings = settings or MonitorSettings()
        self.use_contact_channel = use_contact_channel
        self.alarms = AlarmLogic(self.settings, self.status)
        self.checks = CheckedFrames(self.settings, use_contact_channel)
        #: called after every analysed frame with the analyser (an observer: records, tests)
        self.on_frame: Callable[[SealAnalyser], None] | None = None
        self.reset_state()

    def reset_state(self) -> None:
        """Forget the data (buffers, tracking, indicators); alarm channels and events are kept."""
        self.checks.reset()
        self.tracker = OrderTracker(self.settings)
        self._counts: Counts = self.checks  # the check stages' counts (live, or as received)
        self.quality = "no data"
        self.values: dict[str, float] = dict.fromkeys(INDICATORS, math.nan)
        self.t = math.nan
        #: the seal's sigma and C0 as its simulator reports them, when they differ from the settings
        self.seal_mismatch = ""
        #: per proximity probe: "ok" or why its transducer is not OK (in the status values)
        self.probe_status: dict[str, str] = {}
        self.alarms.forget_level()

    def configure(self, settings: MonitorSettings) -> None:
        """New settings at run time (alarm states kept; buffers restart if their sizes change)."""
        old, self.settings = self.settings, settings
        self.alarms.configure(settings)
        self.checks.configure(settings)
        self.tracker.settings = settings
        if any(getattr(old, k) != getattr(settings, k) for k in _SIZES):
            self.reset_state()

    # ------------------------------------------------------------------ input
    def feed(
        self,
        topic: str,
        channels: tuple[str, ...],
        rows: np.ndarray,
        wall_time_s: float | None = None,
    ) -> list[AlarmEvent]:
        """Feed one block: topic is 'tilt', 'film', 'contact' or 'meters'. Returns alarm events.

        Never raises on data: a block that cannot be used is counted (:attr:`unusable`) and
        ignored, and the STALE timeout of :meth:`check_stale` runs on, as for silence.
        ``wall_time_s`` (the caller's clock) stamps the frames it completes for that timeout.
        """
        out: list[AlarmEvent] = []
        for checked in self.checks.feed(topic, channels, rows, wall_time_s):
            out += self.analyse(checked)
        return out

    def flush(self) -> list[AlarmEvent]:
        """The end of a recording: analyse the frames still waiting that have tilt and film."""
        out: list[AlarmEvent] = []
        for checked in self.checks.flush():
            out += self.analyse(checked)
        return out

    def analyse(self, checked: Checked) -> list[AlarmEvent]:
        """What the check stages yield for a frame (here, or in a reader process): alarm events."""
        if checked.counts is not None:  # formed in another process: its counts as of it
            self._counts = checked.counts
        if isinstance(checked, CheckedFrame):
            return self._frame(checked)
        self.tracker.restart()
        if isinstance(checked, ClockStale):
            self.quality = checked.message
            self.alarms.set_overall(self.t, STALE, checked.message)
        return []

    def _film_margin(self, h: np.ndarray | None) -> tuple[float, float]:
        """(film margin in sigma, h_min / C0) of a frame's film (NaN: not measured, None).

        The minimum of the 5-sample running median (mirrored at the ends: a one-sample spike,
        an instrument's, is no contact), formed without the filter (numerics.min_of_median5).
        """
        s = self.settings
        if h is None:
            return math.nan, math.nan
        h_low = min_of_median5(h) if h.size >= 5 else float(h.min())
        return h_low / s.surface_sigma, h_low / s.clearance

    def take_counts(self, counts: Counts) -> None:
        """The check stages' counts, from another process (after its last frame)."""
        self._counts = counts

    def _frame(self, cf: CheckedFrame) -> list[AlarmEvent]:
        t = self.t = cf.t_end
        events: list[AlarmEvent] = []
        if cf.problem is not None or cf.track is None or cf.values is None:
            self.tracker.restart()
            self.quality = cf.problem or "no data"
            self.alarms.set_overall(t, STALE, self.quality)
        else:
            self.tracker.add(cf.track)
            self.probe_status = cf.probe_status or {}
            self.quality = "ok" if cf.film_problem is None else cf.film_problem
            v = self.values
            film = cf.track.film if cf.film_problem is None else None
            v["film_margin"], v["h_min_over_C0"] = self._film_margin(film)
            v.update(zip(FRAME_VALUES, cf.values, strict=True))
            v.update(self.tracker.indicators(t))
            events = self.alarms.update(t, v)
            self.alarms.update_overall(t, v["film_margin"], self.probe_status, cf.film_problem)
        if self.on_frame is not None:
            self.on_frame(self)
        return events

    # ------------------------------------------------------------------ the stages' state
    frames = _counted("frames")
    frames_incomplete = _counted("frames_incomplete")
    late_blocks = _counted("late_blocks")
    clock_faults = _counted("clock_faults")
    unusable = _counted("unusable")
    last_unusable = _counted("last_unusable")
    data_gaps = _counted("data_gaps")
    samples_missing = _counted("samples_missing")
    revolutions = _counted("revolutions")
    shaft_speed = _counted("shaft_speed")
    meter_blocks = _counted("meter_blocks")

    @property
    def last_block_problem(self) -> str | None:
        """block_problem of the last block fed (None: usable); the offline digest reads it."""
        return self.checks.assembler.last_block_problem

    @property
    def last_frame_wall_s(self) -> float | None:
        """Wall time (the caller's clock) of the last analysed frame, for the STALE timeout."""
        return self.checks.assembler.last_frame_wall_s

    @property
    def channels(self) -> dict[str, AlarmChannel]:
        """The alarm channel of each indicator."""
        return self.alarms.channels

    @property
    def events(self) -> list[AlarmEvent]:
        """The channels' level changes so far."""
        return self.alarms.events

    @property
    def overall_events(self) -> list[tuple[float, int, int, str]]:
        """The overall level's changes so far: (data time, level, previous level, message)."""
        return self.alarms.overall_events

    @property
    def overall_level(self) -> int:
        """The overall contact level (OK, WARN, ERROR, STALE)."""
        return self.alarms.overall_level

    @property
    def overall_message(self) -> str:
        """What the overall level says."""
        return self.alarms.overall_message

    @property
    def spectrum(self) -> Spectrum | None:
        """The last order spectrum formed (None before the buffer holds a segment)."""
        return self.tracker.spectrum

    @property
    def changes_pending(self) -> bool:
        """Level changes not yet taken (:meth:`take_changes`)."""
        return self.alarms.changes_pending

    def take_changes(self) -> list[Status]:
        """The statuses of the overall level changes since the last call, oldest first.

        Each as it was at the frame that changed the level (its data time, message and values):
        one block can complete many frames (a stream catching up), and a consumer must see each
        change with the data time it happened, not only the level after the batch.
        """
        return self.alarms.take_changes()

    def poincare_points(self) -> np.ndarray:
        """The kept once-per-revolution tilt points (gamma_xi, gamma_eta), shape (K, 2)."""
        return self.tracker.poincare_points()

    def orbit_size(self) -> float | None:
        """Peak-to-peak extent of the order-domain tilt orbit in the buffer (rad), None if empty."""
        return self.tracker.orbit_size()

    def onset_t(self) -> float:
        """Data time the condition behind the current overall level began (nan if OK)."""
        return self.alarms.onset_t()

    # ------------------------------------------------------------------ the node's calls
    def reset_alarms(self) -> list[AlarmEvent]:
        """Clear latched alarms whose condition has gone (the alarm_reset service)."""
        out = self.alarms.reset(self.t)
        if self.overall_level != STALE:
            self.alarms.update_overall(self.t, self.values["film_margin"], self.probe_status)
        return out

    def reject(self, kind: str, reason: str) -> None:
        """Count a message that cannot be used (the node calls it for what it cannot unpack)."""
        self.checks.reject(kind, reason)

    def check_stale(self, now_s: float, last_data_s: float | None = None) -> Status | None:
        """Called with the node's clock: STALE when no frame was analysed for ``stale_timeout_s``.

        ``last_data_s``: the clock reading of the last data; default the ``wall_time_s`` of the
        last frame :meth:`feed` analysed. Unusable messages do not count as data.
        """
        last = self.last_frame_wall_s if last_data_s is None else last_data_s
        if last is None:
            return None
        age, timeout = now_s - last, self.settings.stale_timeout_s
        if age <= timeout:
            return None
        msg = f"no data for {age:.2f} s (stale timeout {timeout:g} s)"
        unusable = self.checks.assembler.unusable_since_frame
        if unusable:
            msg = (
                f"no usable data for {age:.2f} s (stale timeout {timeout:g} s): {unusable} "
                f"unusable message(s), the last: {self.last_unusable}"
            )
        self.quality = msg
        return self.alarms.set_overall(self.t, STALE, msg)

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

    # ------------------------------------------------------------------ statuses
    def status(self) -> Status:
        """The overall contact status (what the alarm topic carries)."""
        c = self._counts
        vals = {
            "level": LEVEL_NAMES[self.overall_level],
            "data_quality": self.quality,
            "onset_time_s": f"{self.onset_t():.6f}",
            "data_time_s": f"{self.t:.6f}",
            "shaft_speed_rad_s": f"{c.shaft_speed:.6g}",
            "revolutions": str(c.revolutions),
            "frames_incomplete": str(c.frames_incomplete),
            "data_gaps": str(c.data_gaps),
            "samples_missing": str(c.samples_missing),
            "unusable_messages": str(sum(c.unusable.values())),
            "last_unusable": c.last_unusable,
            "clock_faults": str(c.clock_faults),
            "late_blocks": str(c.late_blocks),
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
