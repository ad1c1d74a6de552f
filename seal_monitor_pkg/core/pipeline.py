"""The monitor's check stages, composed: blocks in, checked frames out.

:class:`CheckedFrames` runs, for every block, the stages that decide whether and how a frame is
analysed, in order:

1. :class:`~seal_monitor_pkg.core.assembler.FrameAssembler`: the blocks joined into frames
   (late and lost blocks, the waits, clock faults, two sources);
2. :class:`~seal_monitor_pkg.core.checks.QualityCheck`: the frame's data quality, gaps, stuck
   channels;
3. :class:`~seal_monitor_pkg.core.tracking.ShaftAngle`: the shaft angle and revolutions (a lost
   keyphasor);
4. :class:`~seal_monitor_pkg.core.checks.ProbeCheck`: the film from the probes, their health;
5. :class:`~seal_monitor_pkg.core.meters.MeterPairing`: the meter rows read against their
   frames (the torque and temperature indicators; the coning the probe check reads);

and yields a :class:`CheckedFrame` per frame (STALE with its reason, or the frame's
data-only indicators and its :class:`~seal_monitor_pkg.core.tracking.AngleTrack`), a
:class:`ClockStale` per clock fault and the frames dropped, in order. What it yields is all
the analysis after it needs (:class:`~seal_monitor_pkg.core.analyser.SealAnalyser`: order
tracking, spectra, alarms), so it runs either in the analyser's process (live) or in the reader
process beside it (offline, :mod:`seal_monitor_pkg.core.reader`): the same stages on the same
blocks, so live and offline agree by construction. Plain numpy, no ROS.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .assembler import ClockFault, Dropped, FrameAssembler, MeterBlock, Ready
from .checks import ProbeCheck, QualityCheck
from .frame import Frame
from .meters import MeterPairing, ShearIntegral
from .settings import MonitorSettings
from .tracking import AngleTrack, ShaftAngle

__all__ = [
    "Checked",
    "CheckedFrame",
    "CheckedFrames",
    "ClockStale",
    "FrameDropped",
    "FrontCounts",
]


class FrontCounts(NamedTuple):
    """The check stages' counts as of one frame (what the status reports of them)."""

    frames: int
    frames_incomplete: int
    late_blocks: int
    clock_faults: int
    unusable: dict[str, int]
    last_unusable: str
    data_gaps: int
    samples_missing: int
    revolutions: int
    shaft_speed: float
    meter_blocks: int


@dataclass(slots=True)
class CheckedFrame:
    """A frame through the check stages: STALE with its reason, or what to analyse."""

    t_end: float  #: data time of its last sample (s)
    problem: str | None  #: why it is not analysed (the monitor is STALE for it), or None
    film_problem: str | None = None  #: why the film margin cannot be measured, or None
    probe_status: dict[str, str] | None = None  #: per probe: "ok" or why not
    #: contact_force, torque_rise, temperature_rate (NaN: unset)
    values: tuple[float, float, float] | None = None
    #: the shaft angle to resample the tilts at, with the film the film margin is read from
    track: AngleTrack | None = None
    counts: FrontCounts | None = None  #: the counts as of this frame (when snapshots are kept)
    #: the frame itself (in the process that joined it; not handed to another process)
    frame: Frame | None = None
    #: why a meter reading is not OK (:mod:`.meter_checks`), None while they are
    meter_problem: str | None = None

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # to another process: its fields as a tuple (a dataclass's pickling costs 3x)
        counts = None if self.counts is None else tuple(self.counts)
        fields = (self.t_end, self.problem, self.film_problem, self.probe_status, self.values)
        return (_checked_frame, (*fields, self.track, counts, self.frame, self.meter_problem))


def _checked_frame(
    t_end: float,
    problem: str | None,
    film_problem: str | None,
    probe_status: dict[str, str] | None,
    values: tuple[float, float, float] | None,
    track: AngleTrack | None,
    counts: tuple[Any, ...] | None,
    frame: Frame | None,
    meter_problem: str | None,
) -> CheckedFrame:
    """A :class:`CheckedFrame` from its pickled fields (the counts as a tuple)."""
    got = None if counts is None else FrontCounts(*counts)
    return CheckedFrame(
        t_end, problem, film_problem, probe_status, values, track, got, frame, meter_problem
    )


@dataclass(slots=True)
class ClockStale:
    """The data clock went back or repeated: STALE with ``message``; the tracking restarts."""

    message: str
    counts: FrontCounts | None = None


@dataclass(slots=True)
class FrameDropped:
    """A frame dropped (its tilt or film block never came): the tracking restarts after it."""

    key: float  #: its data time (s)
    counts: FrontCounts | None = None


Checked = CheckedFrame | ClockStale | FrameDropped

#: the data-only indicators a checked frame carries, in its ``values``' order
FRAME_VALUES = ("contact_force", "torque_rise", "temperature_rate")


class CheckedFrames:
    """The check stages over a block stream (see the module docstring).

    ``snapshots``: each frame carries the counts as of it (:class:`FrontCounts`), for an analysis
    in another process; in the same process the analysis reads them here.
    """

    def __init__(
        self, settings: MonitorSettings, use_contact_channel: bool = True, snapshots: bool = False
    ) -> None:
        self.settings = settings
        self.snapshots = snapshots
        self.assembler = FrameAssembler(settings, use_contact_channel)
        self._new_stages()

    def _new_stages(self) -> None:
        s = self.settings
        self.quality = QualityCheck(s)
        self.shaft = ShaftAngle(s.samples_per_revolution)
        self.probes = ProbeCheck(s)
        self.meters = MeterPairing(s)

    def reset(self) -> None:
        """Forget the data (every stage's state); the caller's clock is kept."""
        self.assembler.reset()
        self._new_stages()

    def configure(self, settings: MonitorSettings) -> None:
        """New settings from the next block on (the stages' states kept)."""
        self.settings = settings
        for stage in (self.assembler, self.quality, self.probes, self.meters):
            stage.settings = settings

    # ------------------------------------------------------------------ counts
    @property
    def frames(self) -> int:
        """Frames analysed (STALE ones included)."""
        return self.assembler.frames

    @property
    def frames_incomplete(self) -> int:
        """Frames dropped: their tilt or film block never came."""
        return self.assembler.frames_incomplete

    @property
    def late_blocks(self) -> int:
        """Blocks that came after their frame went on without them."""
        return self.assembler.late_blocks

    @property
    def clock_faults(self) -> int:
        """Data-clock faults (a restarted source, two sources)."""
        return self.assembler.clock_faults

    @property
    def unusable(self) -> dict[str, int]:
        """Messages that could not be used, per stream kind."""
        return self.assembler.unusable

    @property
    def last_unusable(self) -> str:
        """Why the last unusable message could not be used."""
        return self.assembler.last_unusable

    @property
    def data_gaps(self) -> int:
        """Breaks in the sample clock between analysed frames."""
        return self.quality.state.data_gaps

    @property
    def samples_missing(self) -> int:
        """The samples those breaks cover."""
        return self.quality.state.samples_missing

    @property
    def revolutions(self) -> int:
        """Revolutions tracked."""
        return self.shaft.revolutions

    @property
    def shaft_speed(self) -> float:
        """Shaft speed over the last tracked frame (rad/s)."""
        return self.shaft.shaft_speed

    @property
    def meter_blocks(self) -> int:
        """Meter blocks read into the indicators."""
        return self.meters.blocks

    def counts(self) -> FrontCounts:
        """The counts now, as a value."""
        a = self.assembler
        q = self.quality.state
        return FrontCounts(
            a.frames,
            a.frames_incomplete,
            a.late_blocks,
            a.clock_faults,
            dict(a.unusable),
            a.last_unusable,
            q.data_gaps,
            q.samples_missing,
            self.shaft.revolutions,
            self.shaft.shaft_speed,
            self.meters.blocks,
        )

    # ------------------------------------------------------------------ the stages
    def feed(
        self,
        kind: str,
        channels: tuple[str, ...],
        rows: np.ndarray,
        wall_time_s: float | None = None,
    ) -> Iterator[Checked]:
        """One block through the stages: what it completes, drops or faults (a generator)."""
        for ev in self.assembler.feed(kind, channels, rows, wall_time_s):
            out = self._take(ev)
            if out is not None:
                yield out

    def flush(self) -> Iterator[Checked]:
        """The end of a recording: the frames still waiting that have tilt and film."""
        for ev in self.assembler.flush():
            out = self._take(ev)
            if out is not None:
                yield out

    def reject(self, kind: str, reason: str) -> None:
        """Count a message that cannot be used (one the caller could not unpack)."""
        self.assembler.reject(kind, reason)

    def _take(self, ev: Ready | Dropped | ClockFault | MeterBlock) -> Checked | None:
        if isinstance(ev, Ready):
            return self._check(ev)
        if isinstance(ev, MeterBlock):
            self.meters.add_block(ev.channels, ev.rows, self.assembler.last_end)
            return None
        self.shaft.restart()
        if isinstance(ev, ClockFault):
            self.meters.restart()
            return ClockStale(ev.message, self.counts() if self.snapshots else None)
        return FrameDropped(ev.key, self.counts() if self.snapshots else None)

    def _check(self, ready: Ready) -> CheckedFrame:
        """One frame through the check stages."""
        s = self.settings
        fr = ready.frame
        t = fr.t
        t0, t_end = float(t[0]), float(t[-1])
        verdict = self.quality.check(fr, ready.previous_end)
        if verdict.gap:
            self.shaft.restart()  # a missing block: spectra and Poincare restart
        problem = ready.clock_fault if ready.clock_fault is not None else verdict.problem
        track = None
        if problem is None:
            track = self.shaft.track(
                t, fr.shaft_angle, fr.gamma_xi, fr.gamma_eta, fr.angle_increments()
            )
            # the order tracking restarts when the keyphasor returns: a revolution across the
            # gap would be resampled from a wrong angle and show as harmonics
            problem = self.shaft.keyphasor_lost(t_end, s.keyphasor_timeout_s)
        if problem is not None:
            self.shaft.restart()  # after bad data
            self.meters.take_frame(t0, t_end, None)  # a bad frame: its meter rows not read
            if self.snapshots:
                return CheckedFrame(t_end, problem, counts=self.counts())
            return CheckedFrame(t_end, problem, frame=fr)
        # the face's coning as the meter stream reports it (thermal coning), else the setting
        beta = s.coning if self.meters.coning is None else self.meters.coning
        probes = self.probes.check(fr, beta)
        # with the film from the probes, probes that cannot give it leave the film margin out;
        # the other indicators go on (a contact the contact channel sees is still alarmed)
        from_probes = s.film_source == "probes"
        film_problem = probes.problem if from_probes else None
        h = probes.h if from_probes else fr.h_min
        shear = None
        if h is not None and film_problem is None:
            uz = fr.u_z
            if uz is None:
                uz = np.zeros(h.size)
            # the means as sums over the count: np.mean's own operations, without its overhead
            u_sum, h_sum = float(np.add.reduce(uz)), float(np.add.reduce(h))  # .sum()
            shear = ShearIntegral(s, u_sum / uz.size, h_sum / h.size, beta)
            assert track is not None  # a frame that passed its checks was tracked
            track.samples[3, track.overlap :] = h  # the film margin is the analysis's
        contact = fr.contact
        # the largest f_z: its column's maximum as the quality test formed it (Block.extremes)
        contact_force = (
            contact.extremes()[1][contact.columns["f_z"]] if contact is not None else math.nan
        )
        self.meters.take_frame(t0, t_end, shear)
        torque_rise, temperature_rate = self.meters.values_at(t_end)
        return CheckedFrame(
            t_end,
            None,
            film_problem,
            self.probes.status,
            (contact_force, torque_rise, temperature_rate),
            track,
            self.counts() if self.snapshots else None,
            None if self.snapshots else fr,
            self.meters.problem,
        )
