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

import functools
import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from .alarm_logic import AlarmLogic, Status
from .alarms import STALE, AlarmEvent
from .assembler import FrameAssembler
from .frame import REQUIRED_CHANNELS, block_problem
from .meters import film_shear_integral
from .numerics import min_of_median5
from .pipeline import FRAME_VALUES, Checked, CheckedFrame, CheckedFrames, ClockStale
from .settings import INDICATORS, MonitorSettings
from .spectra import Spectrum, harmonic_count, nonsync_fraction, order_spectra, poincare_scatter
from .status import Counts, indicator_status, overall_status, seal_mismatch, seal_parameters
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


def _counted(name: str) -> property:
    """An analyser attribute that reads the check stages' count ``name``."""
    return property(lambda self: getattr(self._counts, name), doc=f"The check stages' {name}.")


def _via(*path: str) -> property:
    """An analyser attribute that reads a stage's (``path``: the stage, ..., the attribute)."""
    return property(
        lambda self: functools.reduce(getattr, path, self), doc=f"{'.'.join(path)} (read only)."
    )


def film_margin(s: MonitorSettings, h: np.ndarray | None) -> tuple[float, float]:
    """(film margin in sigma, h_min / C0) of a frame's film thickness ``h`` (NaN: None).

    The minimum of the 5-sample running median (mirrored at the ends: a one-sample spike, an
    instrument's, is no contact), formed without the filter (numerics.min_of_median5).
    """
    if h is None:
        return math.nan, math.nan
    h_low = min_of_median5(h) if h.size >= 5 else float(h.min())
    return h_low / s.surface_sigma, h_low / s.clearance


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
        #: why a meter reading is not OK (:mod:`.meter_checks`), None while they are
        self.meter_problem: str | None = None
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
            self.meter_problem = cf.meter_problem
            self.quality = "ok" if cf.film_problem is None else cf.film_problem
            v = self.values
            film = cf.track.film if cf.film_problem is None else None
            v["film_margin"], v["h_min_over_C0"] = film_margin(self.settings, film)
            v.update(zip(FRAME_VALUES, cf.values, strict=True))
            v.update(self.tracker.indicators(t))
            events = self.alarms.update(t, v)
            self.alarms.update_overall(
                t, v["film_margin"], self.probe_status, cf.film_problem, self.meter_problem
            )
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

    #: block_problem of the last block fed (None: usable); the offline digest reads it
    last_block_problem = _via("checks", "assembler", "last_block_problem")
    #: wall time (the caller's clock) of the last analysed frame, for the STALE timeout
    last_frame_wall_s = _via("checks", "assembler", "last_frame_wall_s")
    channels = _via("alarms", "channels")  #: the alarm channel of each indicator
    events = _via("alarms", "events")  #: the channels' level changes so far
    #: the overall level's changes so far: (data time, level, previous level, message)
    overall_events = _via("alarms", "overall_events")
    overall_level = _via("alarms", "overall_level")  #: OK, WARN, ERROR or STALE
    overall_message = _via("alarms", "overall_message")  #: what the overall level says
    #: the last order spectrum formed (None before the buffer holds a segment)
    spectrum = _via("tracker", "spectrum")
    changes_pending = _via("alarms", "changes_pending")  #: level changes not yet taken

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
            self.alarms.update_overall(
                self.t, self.values["film_margin"], self.probe_status, None, self.meter_problem
            )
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
        return seal_parameters(self.settings)

    def note_seal(self, reported: Mapping[str, str]) -> bool:
        """Compare the seal's own parameters (as its simulator reports them) with the settings.

        ``reported``: the simulator's status values (``SEAL_REPORT_KEYS``). Sets
        :attr:`seal_mismatch` (shown in the status values; '' when they agree to 0.1 %) and
        returns True when that changed.
        """
        text = seal_mismatch(self.settings, reported)
        changed, self.seal_mismatch = text != self.seal_mismatch, text
        return changed

    # ------------------------------------------------------------------ statuses
    def status(self) -> Status:
        """The overall contact status (what the alarm topic carries)."""
        return overall_status(self, self._counts)

    def indicator_status(self, name: str) -> Status:
        """The status of one indicator (STALE when the data are)."""
        return indicator_status(self, name)
