"""The instrumented rig without ROS: the simulation's samples as the rig's instruments send them.

The chain, block by block (the simulator node publishes what it yields, byte for byte):

1. **samples -> blocks** (:func:`frame_series`): one block of each stream, the rows in the
   channel order of :mod:`seal_sim_pkg.interface.contract` (the one definition of it), each
   column picked by its channel's name: the tilt stream ``t, shaft_angle`` (the keyphasor
   angle wrapped to [0, 2 pi)) ``, gamma_xi, gamma_eta, u_z``; the film stream ``t, h_min,
   probe_0 ...``; the contact stream ``t, f_z, m_xi, m_eta``; the meter stream (the meters' own
   samples, every ``meter_stride``-th sample of the run) ``t, shaft_speed, leakage,
   friction_torque, friction_power, face_temperature, coning``;
2. **instrument noise** (:class:`InstrumentNoise`: Gaussian noise on the gaps and tilts,
   quantisation of the gaps; off by default);
3. **instrument faults** (:class:`.instruments.FaultSet`) on every stream's channels;
4. the **ground truth** of the block (:func:`ground_truth`): what the model says, from the
   clean samples, before any instrument reads them;
5. the **outbox** (:class:`Outbox`): blocks lost (lost-block fault) or held back (late-block
   fault, order kept) on their way out.

:class:`Rig` runs the chain on a :class:`.simulation.Simulation` on the rig's block grid
(:class:`BlockClock`) with the scheduled operating changes (:class:`Schedule`). Tests and
benchmarks that feed a monitor from an offline run frame their samples with
:func:`frame_series` too: no block layout is spelled anywhere else.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from ..interface.contract import (
    CONTACT_CHANNELS,
    CONTACT_FORCE_THRESHOLD_N,
    METER_CHANNELS,
    STREAM_KINDS,
    TILT_CHANNELS,
    film_channels,
)
from .instruments import FaultSet
from .scenario import ScheduleStep
from .simulation import Series, Simulation

__all__ = [
    "BlockClock",
    "InstrumentNoise",
    "Outbox",
    "Rig",
    "RigBlock",
    "Schedule",
    "StreamBlocks",
    "StreamPace",
    "block_rows",
    "frame_series",
    "ground_truth",
    "meter_rows",
]

TWO_PI = 2.0 * math.pi

#: contract channel -> the :class:`Series` quantity it carries, where the names differ
SERIES_QUANTITY = {"f_z": "contact_f_z", "m_xi": "contact_m_xi", "m_eta": "contact_m_eta"}


@dataclass
class StreamBlocks:
    """One block of each stream: N x C rows, column 0 ``t``, in the contract's channel order.

    ``meters`` holds the meters' own samples in the block (it may have no rows).
    """

    tilt: np.ndarray
    film: np.ndarray
    contact: np.ndarray
    meters: np.ndarray
    film_channels: tuple[str, ...]

    def channels(self, kind: str) -> tuple[str, ...]:
        """The channel names of stream ``kind`` (``tilt``, ``film``, ``contact``, ``meters``)."""
        if kind == "film":
            return self.film_channels
        return {"tilt": TILT_CHANNELS, "contact": CONTACT_CHANNELS, "meters": METER_CHANNELS}[kind]

    def rows(self, kind: str) -> np.ndarray:
        """The rows of stream ``kind``."""
        if kind not in STREAM_KINDS:
            raise KeyError(f"no stream {kind!r}; streams: {', '.join(STREAM_KINDS)}")
        rows: np.ndarray = getattr(self, kind)
        return rows

    def set_rows(self, kind: str, rows: np.ndarray) -> None:
        """Replace the rows of stream ``kind`` (same channels)."""
        self.rows(kind)  # a known stream
        setattr(self, kind, rows)

    def feeds(
        self, kinds: Sequence[str] = STREAM_KINDS
    ) -> list[tuple[str, tuple[str, ...], np.ndarray]]:
        """(kind, channels, rows) of the streams ``kinds``, in the simulator's publishing order.

        A meter block without rows is left out, as the node leaves it out.
        """
        out = []
        for kind in STREAM_KINDS:
            if kind in kinds:
                rows = self.rows(kind)
                if kind != "meters" or rows.shape[0]:
                    out.append((kind, self.channels(kind), rows))
        return out

    @property
    def t0(self) -> float:
        """Data time (s) of the block's first sample."""
        return float(self.tilt[0, 0])

    @property
    def t1(self) -> float:
        """Data time (s) of the block's last sample."""
        return float(self.tilt[-1, 0])

    def __len__(self) -> int:
        return int(self.tilt.shape[0])


def _column(series: Series, channel: str, t: np.ndarray) -> np.ndarray:
    """The samples of one contract channel, by its name."""
    if channel == "t":
        return t
    if channel == "shaft_angle":
        return np.mod(series.shaft_angle, TWO_PI)  # the keyphasor angle, wrapped
    if channel.startswith("probe_"):
        return series.probes[:, int(channel[len("probe_") :])]
    return getattr(series, SERIES_QUANTITY.get(channel, channel))


def _rows(series: Series, channels: tuple[str, ...], t: np.ndarray) -> np.ndarray:
    rows = np.empty((t.shape[0], len(channels)))
    for j, c in enumerate(channels):
        rows[:, j] = _column(series, c, t)
    return rows


def block_rows(channels: Sequence[str], **columns: np.ndarray | float) -> np.ndarray:
    """The rows of a block of ``channels`` from its columns by name (a number: every row).

    For blocks made up rather than simulated (tests, benchmarks): the order is the channels',
    the columns are named, so no layout is spelled by position. Every channel needs a column
    and every column a channel.
    """
    missing = [c for c in channels if c not in columns]
    extra = sorted(set(columns) - set(channels))
    if missing or extra or "t" not in columns:
        raise ValueError(
            f"columns for the channels {tuple(channels)}: missing {missing}, not channels {extra}"
        )
    n = np.shape(columns["t"])[0]
    return np.column_stack(
        [np.broadcast_to(np.asarray(columns[c], dtype=np.float64), (n,)) for c in channels]
    )


def meter_rows(
    series: Series, sample_rate: float, meter_stride: int, time_offset: float = 0.0
) -> np.ndarray:
    """The meter stream's rows of ``series``: its samples with k divisible by ``meter_stride``.

    k is the sample's index in its run (t = k / ``sample_rate``); ``time_offset`` is added to t.
    """
    k = np.rint(series.t * sample_rate).astype(np.int64)
    sel = k % meter_stride == 0
    rows = np.empty((int(np.count_nonzero(sel)), len(METER_CHANNELS)))
    rows[:, 0] = series.t[sel] + time_offset
    for j, c in enumerate(METER_CHANNELS[1:], start=1):
        rows[:, j] = getattr(series, c)[sel]  # the same names in the Series
    return rows


def frame_series(
    series: Series, sample_rate: float, meter_stride: int = 1, time_offset: float = 0.0
) -> StreamBlocks:
    """The samples of ``series`` as one block of each stream (what the simulator publishes).

    ``time_offset`` (s) is added to every ``t`` (the node's time base across restarts);
    ``sample_rate`` and ``meter_stride`` (``Simulation.sample_rate``, ``.meter_stride``) select
    the meters' own samples.
    """
    t = series.t + time_offset
    film = film_channels(series.probes.shape[1])
    return StreamBlocks(
        _rows(series, TILT_CHANNELS, t),
        _rows(series, film, t),
        _rows(series, CONTACT_CHANNELS, t),
        meter_rows(series, sample_rate, meter_stride, time_offset),
        film,
    )


@dataclass
class InstrumentNoise:
    """Instrument noise and quantisation of the gaps and tilts (all off: 0).

    ``probe_noise_std`` (m): Gaussian noise on h_min, u_z and the probe gaps;
    ``tilt_noise_std`` (rad) on gamma_xi and gamma_eta; ``probe_resolution`` (m): the gaps and
    u_z rounded to this step (after the noise). The names are the simulator's parameters.
    """

    probe_noise_std: float = 0.0
    tilt_noise_std: float = 0.0
    probe_resolution: float = 0.0

    def apply(self, blocks: StreamBlocks, rng: np.random.Generator) -> None:
        """Add the noise to the block's rows in place (fresh rows, never the core's arrays)."""
        s_gap, s_tilt, q = self.probe_noise_std, self.tilt_noise_std, self.probe_resolution
        tilt, film = blocks.tilt, blocks.film
        n = tilt.shape[0]
        uz = TILT_CHANNELS.index("u_z")
        if s_gap > 0.0:
            film[:, 1] += rng.normal(0.0, s_gap, n)  # h_min
            tilt[:, uz] += rng.normal(0.0, s_gap, n)
            film[:, 2:] += rng.normal(0.0, s_gap, film[:, 2:].shape)  # the probes
        if s_tilt > 0.0:
            tilt[:, 2] += rng.normal(0.0, s_tilt, n)  # gamma_xi
            tilt[:, 3] += rng.normal(0.0, s_tilt, n)  # gamma_eta
        if q > 0.0:
            film[:, 1:] = np.round(film[:, 1:] / q) * q
            tilt[:, uz] = np.round(tilt[:, uz] / q) * q


def ground_truth(
    series: Series,
    t0: float,
    t1: float,
    surface_sigma: float,
    clearance: float,
    faults: Sequence[str],
    step: str,
) -> dict[str, str]:
    """The answer key of a block: what the model says, before any instrument reads it.

    The values of the ``seal/truth`` status (docs/interfaces.md): the block's data-time span
    [``t0``, ``t1``], contact (axial asperity force above ``CONTACT_FORCE_THRESHOLD_N``), its
    time fraction and peak, the film's minimum over sigma and C0, the shaft speed, the
    instrument faults acting in the block (``faults``) and the scenario step in force.
    """
    f_z = series.contact_f_z
    h_min = float(series.h_min.min())
    return {
        "t_start_s": f"{t0:.9f}",
        "t_end_s": f"{t1:.9f}",
        "contact": str(bool(f_z.max() > CONTACT_FORCE_THRESHOLD_N)).lower(),
        "contact_time_fraction": f"{float(np.mean(f_z > CONTACT_FORCE_THRESHOLD_N)):.4f}",
        "contact_force_max_N": f"{float(f_z.max()):.6g}",
        "h_min_over_sigma_min": f"{h_min / surface_sigma:.6g}",
        "h_min_over_C0_min": f"{h_min / clearance:.6g}",
        "shaft_speed_rad_s": f"{float(np.mean(series.shaft_speed)):.6g}",
        "faults": ",".join(faults),
        "scenario_step": step,
    }


class BlockClock:
    """The rig's block grid: blocks of ``block_duration`` on the node's sample grid.

    Block k of a run covers the samples of [k B, (k + 1) B); sample times are node times,
    gapless across restarts: a restarted run starts on the next sample of the node's grid
    (:meth:`restart`).
    """

    def __init__(self, sample_rate: float, block_duration: float) -> None:
        self.sample_rate = float(sample_rate)
        self.block_duration = float(block_duration)
        #: node sample index of the current run's t = 0 (moves on restart)
        self.offset_samples = 0
        #: blocks of the current run so far
        self.run_block = 0

    @property
    def time_offset(self) -> float:
        """Node time (s) of the current run's t = 0: on the node's sample grid."""
        return self.offset_samples / self.sample_rate

    @property
    def node_time(self) -> float:
        """Node time (s) up to which blocks have been made."""
        return self.time_offset + self.run_block * self.block_duration

    def block_end_index(self) -> int:
        """First run sample index after the current block (blocks cover [k B, (k+1) B))."""
        k = self.run_block
        return math.floor((k + 1) * self.block_duration * self.sample_rate - 1e-9) + 1

    def restart(self, next_sample: int) -> None:
        """A new run starts at the node's next sample (``next_sample`` of the run that ends)."""
        self.offset_samples += next_sample
        self.run_block = 0


class Schedule:
    """Scheduled operating changes, taken in data-time order (:func:`.scenario.parse_schedule`).

    ``step_name``: the name of the operating step in force (``start`` until the first).
    """

    def __init__(self, steps: Sequence[ScheduleStep] = ()) -> None:
        self._steps = sorted(steps, key=lambda s: s.at)
        self.step_name = "start"

    def __len__(self) -> int:
        return len(self._steps)

    def take(self, t: float) -> ScheduleStep | None:
        """The next step due at node time ``t``, if any (removed from the schedule).

        The step in force becomes its name, unless it is a hold alone (no operating step).
        """
        if not self._steps or self._steps[0].at > t + 1e-12:
            return None
        step = self._steps.pop(0)
        if step.set or not step.hold:
            self.step_name = step.name
        return step


class StreamPace:
    """The stream's schedule against a steady wall clock (times in s): its pace, where it is due.

    ``real_time_factor``: data seconds per wall second (0: as fast as possible), slowed by a
    publication-rate drop fault (``fault_factor``); once ``ended`` (after the node's
    ``end_time``) the stream holds at wall-clock pace (times the fault factor). A stall fault
    holds it until ``stall_until``, and the schedule starts again from where it stands then.
    """

    def __init__(self, real_time_factor: float) -> None:
        self.real_time_factor = float(real_time_factor)
        self.fault_factor = 1.0
        self.ended = False
        self.stall_until = -math.inf
        self._wall0 = 0.0
        self._data0 = 0.0

    @property
    def pace(self) -> float:
        """Data seconds per wall second now (0: as fast as possible)."""
        if self.ended:
            return self.fault_factor
        if self.fault_factor == 1.0:
            return self.real_time_factor
        return (self.real_time_factor or 1.0) * self.fault_factor

    def rebase(self, now: float, data_time: float) -> None:
        """The schedule starts again: ``data_time`` is due at wall time ``now``."""
        self._wall0 = now
        self._data0 = data_time

    def due_time(self, now: float) -> float:
        """The data time the paced stream should have reached by ``now`` (paced modes only)."""
        return self._data0 + self.pace * (now - self._wall0)

    def stalled(self, now: float, data_time: float) -> bool:
        """Whether a stall holds the stream at ``now``; the schedule rebases when one ends."""
        if now < self.stall_until:
            return True
        if self.stall_until > -math.inf:
            self.stall_until = -math.inf
            self.rebase(now, data_time)
        return False


T = TypeVar("T")


class Outbox(Generic[T]):
    """Blocks on their way out: lost (lost-block fault), held back (late-block fault) or sent.

    Items leave in the order they were sent: once one is held back, those after it wait
    behind it. ``lost``: blocks lost to faults so far. Times are the caller's steady wall
    clock (s).
    """

    def __init__(self) -> None:
        self._held: deque[tuple[float, T]] = deque()
        self.lost = 0

    def __len__(self) -> int:
        return len(self._held)

    def send(self, faults: FaultSet, stream: str, t0: float, item: T, now: float) -> T | None:
        """``item``, the block of ``stream`` starting at data time ``t0``: to publish now, or None.

        None when the faults lose it (counted) or hold it back (:meth:`due` gives it later).
        """
        if faults and faults.dropped(stream, t0):
            self.lost += 1
            return None
        delay = faults.delay_s(stream, t0) if faults else 0.0
        if delay > 0.0 or self._held:
            due = now + delay
            if self._held:
                due = max(due, self._held[-1][0])  # order kept
            self._held.append((due, item))
            return None
        return item

    def due(self, now: float) -> list[T]:
        """The held items due by ``now``, in order (removed)."""
        out = []
        while self._held and self._held[0][0] <= now:
            out.append(self._held.popleft()[1])
        return out


@dataclass
class RigBlock:
    """One block as the instruments send it: the streams' rows and the block's ground truth."""

    blocks: StreamBlocks
    truth: dict[str, str]


class Rig:
    """The instrumented bench: a simulation advanced block by block through the instruments.

    ``noise`` and ``faults`` may be replaced while running (the node's run-time parameters);
    the noise draws from its own generator (``noise_seed``), the faults from theirs.
    """

    def __init__(
        self,
        sim: Simulation,
        block_duration: float,
        noise: InstrumentNoise | None = None,
        noise_seed: int = 0,
        faults: FaultSet | None = None,
        schedule: Sequence[ScheduleStep] = (),
    ) -> None:
        self.sim = sim
        self.clock = BlockClock(sim.sample_rate, block_duration)
        self.noise = noise or InstrumentNoise()
        self._rng = np.random.default_rng(int(noise_seed))
        self.faults = faults if faults is not None else FaultSet([])
        self.schedule = Schedule(schedule)
        self.film_channels = film_channels(len(sim.probe_angles_rad))

    @property
    def node_time(self) -> float:
        """Node time (s) up to which blocks have been made."""
        return self.clock.node_time

    def next_block(self) -> RigBlock | None:
        """Advance the simulation over the next block and send it through the instruments.

        None when the block holds no sample (the solver failed at its start). The clock moves
        on to the next block unless the solver has failed (``sim.failed``: the stream stops
        there until :meth:`restart`).
        """
        sim = self.sim
        series = sim.advance((self.clock.block_end_index() - 1) / sim.sample_rate)
        out = None
        if len(series):
            out = self._instrumented(series)
        if not sim.failed:
            self.clock.run_block += 1
        return out

    def _instrumented(self, series: Series) -> RigBlock:
        sim = self.sim
        blocks = frame_series(series, sim.sample_rate, sim.meter_stride, self.clock.time_offset)
        self.noise.apply(blocks, self._rng)
        faults = self.faults
        if faults:
            for kind in STREAM_KINDS:
                rows = blocks.rows(kind)
                if rows.shape[0]:
                    blocks.set_rows(kind, faults.apply(kind, blocks.channels(kind), rows))
        t0, t1 = float(blocks.tilt[0, 0]), float(blocks.tilt[-1, 0])
        p = sim.params
        truth = ground_truth(
            series,
            t0,
            t1,
            p.surface_sigma,
            p.clearance,
            faults.active_names(t0, t1) if faults else [],
            self.schedule.step_name,
        )
        return RigBlock(blocks, truth)

    def restart(self) -> float:
        """Back to the initial state; the new run starts on the node's next sample.

        Returns its node time (s).
        """
        self.clock.restart(self.sim.next_sample)
        self.sim.reset()
        return self.clock.time_offset

    def take_stall(self, t: float) -> float | None:
        """The duration (wall s) of a stall fault due at data time ``t`` (served once), if any."""
        stall = self.faults.stall(t) if self.faults else None
        if stall is None:
            return None
        stall.served = True
        return float(stall.duration or 0.0)

    def pace_factor(self, t: float) -> float:
        """The factor on the stream's pace at data time ``t`` (a publication-rate drop)."""
        return self.faults.pace_factor(t) if self.faults else 1.0

    def blocks(self, until_s: float) -> Iterator[RigBlock]:
        """The blocks up to node time ``until_s`` (s), as :meth:`next_block` makes them.

        Stops early when the solver fails. Offline, for tests and benchmarks: no wall clock,
        so the outbox's delays and the stream faults' pace do not apply.
        """
        while self.node_time < until_s - 1e-9 and not self.sim.failed:
            block = self.next_block()
            if block is not None:
                yield block
