"""The first stage of the monitor: blocks of the three streams joined into frames.

:class:`FrameAssembler` takes the blocks as they come, in any interleaving of the streams, and
yields what the stages after it act on, in order: a :class:`Ready` frame once its tilt and film
blocks (and its contact block, when that channel is in use) are in, a :class:`Dropped` frame
whose tilt or film block was lost, a :class:`ClockFault` when the data clock went back or two
sources stream onto the topics, and the meter stream's blocks (:class:`MeterBlock`) in their
place among them. So the result depends on the data only, never on arrival order. It owns what
that takes: the frames waiting, each stream's clock, the late and lost blocks, the waits (queue
depth, a silent contact stream), the clock faults and their hold, the data clocks of two sources,
and the counts of unusable messages. Plain numpy, no ROS.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from .frame import Block, Frame, block_problem
from .settings import MonitorSettings

__all__ = ["ClockFault", "Dropped", "FrameAssembler", "MeterBlock", "Ready"]


@dataclass(slots=True)
class Ready:
    """A frame to analyse."""

    frame: Frame
    #: the data time the frame before it on this clock ended (s), None after a clock fault or
    #: at the start (the stages after read the gap from it)
    previous_end: float | None
    #: the clock fault still held (the frame is STALE for it), or None
    clock_fault: str | None


@dataclass(slots=True)
class Dropped:
    """A frame dropped: its tilt or film block never came. The analysis goes on as after a gap."""

    key: float


@dataclass(slots=True)
class ClockFault:
    """The data clock went back or repeated: STALE with ``message`` from now."""

    message: str


@dataclass(slots=True)
class MeterBlock:
    """A usable block of the meter stream (taken as it comes, on its own clock)."""

    channels: tuple[str, ...]
    rows: np.ndarray


Assembled = Ready | Dropped | ClockFault | MeterBlock


class FrameAssembler:
    """Blocks in, frames out (see the module docstring)."""

    #: A frame whose tilt, film or contact block is missing once a later block of that stream
    #: has arrived goes on at once (each stream arrives in order: the block was lost): analysed
    #: without the contact block, dropped without tilt or film. With no later block arrived yet
    #: it waits for up to this many frames (the streams' queue depth): on a loaded machine one
    #: stream's burst can run hundreds of blocks ahead of another's, and a frame dropped or
    #: analysed without its contact force for that would delay or miss the alarms behind it
    MAX_PENDING_FRAMES = 1000
    #: the contact stream has stopped (a rig without the channel, a dead meter) when more than
    #: CONTACT_WAITING_FRAMES frames with tilt and film wait for it and no contact block came for
    #: CONTACT_SILENT_S of the caller's clock: they go on without it (offline: after
    #: MAX_PENDING_FRAMES)
    CONTACT_WAITING_FRAMES = 50
    CONTACT_SILENT_S = 0.5
    #: frames after which a data clock not continued is forgotten
    TRACK_MEMORY_FRAMES = 200
    #: a frame continues a data clock it follows by at most this much (lost blocks between)
    TRACK_WINDOW_S = 2.0

    def __init__(self, settings: MonitorSettings, use_contact_channel: bool = True) -> None:
        self.settings = settings
        self.use_contact_channel = use_contact_channel
        #: the caller's clock at the first block and at the last contact block (None offline)
        self._first_wall_s: float | None = None
        self._contact_wall_s: float | None = None
        self._contact_stopped = False  # the contact stream stopped (until its next block)
        #: block_problem of the last block fed (None: it was usable); the offline digest reuses it
        self.last_block_problem: str | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the data (frames waiting, clocks, counts); the caller's clock is kept."""
        self._pending: dict[float, dict[str, Block]] = {}
        #: the data time the last frame handed on ended (None: none yet on this clock)
        self.last_end: float | None = None
        #: per stream: the start time of its last block (its own clock)
        self._last_key: dict[str, float] = {}
        #: frames handed on (analysed)
        self.frames = 0
        #: blocks that came after their frame was analysed without them (or dropped)
        self.late_blocks = 0
        #: frames dropped because their tilt or film block never came (a subscriber that fell a
        #: whole queue behind loses blocks); the analysis goes on after them as after a gap
        self.frames_incomplete = 0
        # the data time of the last frame dropped: frames are handed on or dropped in data-time
        # order, so a block up to it that comes after all is late, not a new frame (which would
        # be dropped and counted a second time)
        self._dropped_upto: float | None = None
        #: messages that could not be used (bad layout, bad sample clock), per stream kind, and why
        self.unusable: dict[str, int] = {}
        self.last_unusable = ""
        self.unusable_since_frame = 0
        #: data-clock faults (the clock went back or repeated: a restarted source, two sources)
        self.clock_faults = 0
        #: (message, contiguous data time still to run before it clears)
        self._clock_fault: tuple[str, float] | None = None
        #: the data clocks seen lately: [end time of the last frame on it, frame count then];
        #: one normally, two while two sources stream onto the same topics
        self._tracks: list[list[float]] = []
        #: wall time (the caller's clock) of the last frame handed on, for the STALE timeout
        self.last_frame_wall_s: float | None = None

    def reject(self, kind: str, reason: str) -> None:
        """Count a message that cannot be used."""
        self.unusable[kind] = self.unusable.get(kind, 0) + 1
        self.last_unusable = reason
        self.unusable_since_frame += 1

    # ------------------------------------------------------------------ input
    def feed(
        self,
        kind: str,
        channels: tuple[str, ...],
        rows: np.ndarray,
        wall_time_s: float | None = None,
    ) -> Iterator[Assembled]:
        """One block: what it completes, drops or faults, in order (a generator: iterate it).

        A block that cannot be used is counted (:meth:`reject`) and yields nothing.
        """
        problem = self.last_block_problem = block_problem(kind, tuple(channels), rows)
        if problem is not None:
            self.reject(kind, problem)
            return
        channels = tuple(channels)
        if kind == "meters":
            yield MeterBlock(channels, np.asarray(rows, dtype=float))
            return
        key = float(rows[0, 0])
        if wall_time_s is not None:
            if self._first_wall_s is None:
                self._first_wall_s = wall_time_s
            if kind == "contact":
                self._contact_wall_s = wall_time_s
        if kind == "contact":
            self._contact_stopped = False
        prev = self._last_key.get(kind)
        if prev is None or key > prev:
            if (self.last_end is not None and key <= self.last_end) or (
                self._dropped_upto is not None and key <= self._dropped_upto
            ):
                # a late block of a frame already analysed (or dropped): its stream came in
                # behind the others (a repaired sample of a reliable stream under load); the
                # frame went on without it -- not a clock fault
                self._last_key[kind] = key
                self.late_blocks += 1
                return
        else:
            yield self._clock_went_back(self._went_back_message(kind, key, prev, rows))
        self._last_key[kind] = key
        frame = self._pending.setdefault(key, {})
        if kind in frame:
            yield self._clock_went_back(
                f"two {kind} blocks for t = {key:.6f} s (two sources on the topics?)"
            )
            frame = self._pending.setdefault(key, {})
        # a copy in column order (Block)
        frame[kind] = Block(channels, np.array(rows, dtype=float, copy=True, order="F"))
        yield from self._release(wall_time_s)

    def _went_back_message(self, kind: str, key: float, prev: float, rows: np.ndarray) -> str:
        """The fault of a stream whose own clock went back or repeated (forgets a restarted one)."""
        if self._continues_other_track(rows):
            return (
                f"two sources on the topics: data times near {key:.3f} s and "
                f"{prev:.3f} s interleave on {kind} (a second simulator or player "
                "on this ROS domain?)"
            )
        self._tracks.clear()  # a restarted source: its old clock is gone
        return (
            f"data clock went back from {prev:.6f} s to {key:.6f} s on {kind} "
            "(a restarted source, or two sources on the topics?)"
        )

    def _release(self, wall_time_s: float | None) -> Iterator[Assembled]:
        """The waiting frames that can go on now, oldest first; the lost ones dropped."""
        for k in sorted(self._pending):
            fr = self._pending[k]
            core = "tilt" in fr and "film" in fr
            ready = core and (not self.use_contact_channel or "contact" in fr)
            overdue = len(self._pending) > self.MAX_PENDING_FRAMES
            if not ready and core:
                # the contact block is lost (a later one came) or the channel fell silent
                ready = self._passed("contact", k) or overdue or self._contact_silent(wall_time_s)
            if not ready and (
                overdue or any(self._passed(tp, k) for tp in ("tilt", "film") if tp not in fr)
            ):
                # its tilt or film block is lost: without this the frames behind it would wait
                # forever
                del self._pending[k]
                self.frames_incomplete += 1
                self._dropped_upto = k
                yield Dropped(k)
                continue
            if not ready:
                break
            del self._pending[k]
            yield self._hand_on(fr)
            if wall_time_s is not None:
                self.last_frame_wall_s = wall_time_s

    def flush(self) -> Iterator[Assembled]:
        """The end of a recording: the frames still waiting that have tilt and film.

        Offline the frames behind a contact stream that ended early wait for
        :data:`MAX_PENDING_FRAMES`; at the end of the bag they go on without it. A frame
        without tilt or film (the recording stopped inside it) is left out, not counted.
        """
        for k in sorted(self._pending):
            fr = self._pending.pop(k)
            if "tilt" in fr and "film" in fr:
                yield self._hand_on(fr)

    def _contact_silent(self, now_s: float | None) -> bool:
        """The contact stream has stopped (see :data:`CONTACT_WAITING_FRAMES`; never offline)."""
        if self._contact_stopped or now_s is None:
            return self._contact_stopped
        since = self._contact_wall_s if self._contact_wall_s is not None else self._first_wall_s
        if since is None or now_s - since <= self.CONTACT_SILENT_S:
            return False
        waiting = sum(1 for f in self._pending.values() if "tilt" in f and "film" in f)
        # stopped until its next block: the frames after go on at once
        self._contact_stopped = waiting > self.CONTACT_WAITING_FRAMES
        return self._contact_stopped

    def _passed(self, kind: str, key: float) -> bool:
        """A block of ``kind`` later than data time ``key`` has arrived (its block is lost)."""
        last = self._last_key.get(kind)
        return last is not None and last > key

    # ------------------------------------------------------------------ data clocks
    def _hand_on(self, fr: dict[str, Block]) -> Ready:
        """A frame goes on: counted, booked on its data clock, the clock fault's hold run down."""
        frame = Frame(fr["tilt"], fr["film"], fr.get("contact"))
        t = frame.t
        t0, t_end = float(t[0]), float(t[-1])
        self.frames += 1
        self.unusable_since_frame = 0
        dt = float(t[1] - t[0]) if t.size > 1 else 0.0
        other_clock_alive = self._follow_track(t0, t_end)
        last = self.last_end
        if self._clock_fault is not None:
            message, remaining = self._clock_fault
            if last is not None and 0.0 < t0 - last <= 1.5 * dt:  # contiguous
                remaining -= t_end - last
            # cleared once the clock ran forward long enough and no other clock was seen meanwhile
            cleared = remaining <= 0.0 and not other_clock_alive
            self._clock_fault = None if cleared else (message, remaining)
        self.last_end = t_end
        return Ready(frame, last, None if self._clock_fault is None else self._clock_fault[0])

    def _track_of(self, t0: float) -> list[float] | None:
        """The remembered data clock a frame starting at ``t0`` continues (nearest), if any."""
        after = [tr for tr in self._tracks if 0.0 < t0 - tr[0] <= self.TRACK_WINDOW_S]
        return min(after, key=lambda tr: t0 - tr[0]) if after else None

    def _continues_other_track(self, rows: np.ndarray) -> bool:
        """Whether a block continues a data clock other than the current one."""
        current = self._tracks[-1] if self._tracks else None
        track = self._track_of(float(rows[0, 0]))
        return track is not None and track is not current

    def _follow_track(self, t0: float, t_end: float) -> bool:
        """Book the frame on the data clock it continues (or on a new one).

        True while another clock is remembered (continued within ``TRACK_MEMORY_FRAMES``): a
        second source may still stream, however bursty its delivery.
        """
        tracks = self._tracks
        if len(tracks) == 1 and 0.0 < t0 - tracks[0][0] <= self.TRACK_WINDOW_S:
            # the one clock continued (every frame but after a fault): what the general case
            # below does then, without its lists
            tracks[0][0], tracks[0][1] = t_end, float(self.frames)
            return False
        track = self._track_of(t0)
        if track is None:
            track = [t_end, float(self.frames)]
        else:
            self._tracks.remove(track)
            track[0], track[1] = t_end, float(self.frames)
        self._tracks.append(track)  # the current clock last
        self._tracks = [
            tr for tr in self._tracks if self.frames - tr[1] <= self.TRACK_MEMORY_FRAMES
        ][-4:]
        return len(self._tracks) > 1

    def _clock_went_back(self, message: str) -> ClockFault:
        """A data-clock fault: STALE until the clock has run forward for ``clock_fault_hold_s``.

        Forward means contiguous frames: a jump ahead (the other of two sources) starts the
        hold again. The frames waiting are from the other clock: dropped.
        """
        self.clock_faults += 1
        self._last_key.clear()  # every stream starts on the new clock
        self._pending.clear()
        self._dropped_upto = None  # of the old clock: the new one may repeat its data times
        self.last_end = None
        self._clock_fault = (message, self.settings.clock_fault_hold_s)
        return ClockFault(message)
