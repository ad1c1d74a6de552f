"""What the monitor core is fed and what it analyses: blocks, and frames with named columns.

A *block* is one message of a stream (docs/interfaces.md): its channel names (``t`` first) and
its N x C rows. A *frame* is one block time span: the tilt, film and (when the channel is in
use and its block came) contact blocks that start at the same data time, joined by
:class:`~seal_monitor_pkg.core.assembler.FrameAssembler`. :class:`Frame` names the columns the
analysis reads (``frame.gamma_xi``, ``frame.h_min``, ...); the blocks keep every channel they
came with (the data-quality tests read them all). Plain numpy, no ROS.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

__all__ = ["FRAME_KINDS", "REQUIRED_CHANNELS", "Block", "Frame", "block_problem"]

#: the channels each stream kind must carry after ``t`` for the analysis (docs/interfaces.md)
REQUIRED_CHANNELS = {
    "tilt": ("shaft_angle", "gamma_xi", "gamma_eta"),
    "film": ("h_min",),
    "contact": ("f_z",),
    # the meter stream (optional: the analysis of the other streams never waits for it)
    "meters": ("shaft_speed", "friction_torque", "face_temperature"),
}
#: the streams a frame is joined from
FRAME_KINDS = ("tilt", "film", "contact")

TWO_PI = 2.0 * math.pi


def block_problem(kind: str, channels: tuple[str, ...], rows: np.ndarray) -> str | None:
    """Why a block cannot be analysed (its layout or its sample clock), or None if it can.

    Values are judged later, per frame (non-finite, out of the transducer's range, stuck).
    """
    if kind not in REQUIRED_CHANNELS:
        return f"unknown stream kind {kind!r}"
    if not isinstance(rows, np.ndarray) or rows.ndim != 2:
        return f"{kind}: rows are not a 2-D array"
    if rows.shape[0] == 0:
        return f"{kind}: empty block"
    problem = _layout_problem(kind, tuple(channels), rows.shape[1])
    if problem is not None:
        return problem
    if rows.dtype.kind not in "fiu":
        return f"{kind}: values of type {rows.dtype} are not numbers"
    t = rows[:, 0]
    # increasing with finite ends is finite throughout (a NaN or an infinity inside fails the
    # comparisons): the full test only when that does not decide, for its message
    # (np.count_nonzero of the increases, not .all(): the same test, 0.2 us where .all() takes
    # 0.8 us, measured; four blocks a frame)
    increasing = t.size < 2 or np.count_nonzero(t[1:] > t[:-1]) == t.size - 1
    if increasing and math.isfinite(t[0]) and math.isfinite(t[-1]):
        return None
    if not np.isfinite(t).all():
        return f"{kind}: non-finite sample times"
    if not increasing:  # np.diff(t) > 0 for finite t
        return f"{kind}: sample times do not increase"
    return None


@functools.lru_cache(maxsize=64)
def _layout_problem(kind: str, channels: tuple[str, ...], columns: int) -> str | None:
    """The channel-name tests of :func:`block_problem` (the same for every block of a layout)."""
    if len(channels) != columns:
        return f"{kind}: {len(channels)} channel names for {columns} columns"
    if not channels or channels[0] != "t":
        return f"{kind}: the first channel is {channels[:1]!r}, not 't'"
    if len(set(channels)) != len(channels):
        return f"{kind}: repeated channel names {channels}"
    missing = [c for c in REQUIRED_CHANNELS[kind] if c not in channels]
    if missing:
        return f"{kind}: missing channel(s) {', '.join(missing)}"
    return None


@functools.lru_cache(maxsize=64)
def _column_index(channels: tuple[str, ...]) -> dict[str, int]:
    """Channel name -> column, formed once per layout."""
    return {c: j for j, c in enumerate(channels)}


class Block:
    """One stream's block: its channel names and its N x C rows (``t`` first).

    The rows of a frame's blocks are kept in column order (Fortran): the analysis reads them
    channel by channel, and numpy's reductions down a strided column of a row-major block cost 3x.
    """

    __slots__ = ("_extremes", "channels", "columns", "rows")

    def __init__(self, channels: tuple[str, ...], rows: np.ndarray) -> None:
        self.channels = channels  #: channel names, ``t`` first
        self.rows = rows  #: N x C samples (not changed once in a block)
        self.columns = _column_index(channels)  #: channel name -> column of ``rows``
        self._extremes: tuple[list[float], list[float]] | None = None

    def column(self, name: str) -> np.ndarray:
        """The samples of channel ``name`` (a view)."""
        return self.rows[:, self.columns[name]]

    def extremes(self) -> tuple[list[float], list[float]]:
        """Each column's minimum and maximum over the block (two lists), formed once.

        A column's extremes carry a NaN through (and an infinity is one): the data-quality
        test and the probe check both read them (checks.py), one reduction each for the block.
        """
        if self._extremes is None:
            rows = self.rows
            # (ufunc methods: ndarray.min and max pass through numpy's Python wrappers,
            # numerics' docstring)
            lo, hi = np.minimum.reduce(rows, axis=0), np.maximum.reduce(rows, axis=0)
            self._extremes = (lo.tolist(), hi.tolist())
        return self._extremes

    def __reduce__(self) -> tuple[type[Block], tuple[Any, ...]]:
        return (Block, (self.channels, self.rows))


class Frame:
    """One frame: the tilt, film and (optional) contact blocks of one block time span.

    Named columns: ``t`` (the tilt block's sample times, which the other blocks must share),
    ``shaft_angle`` (rad, wrapped to [0, 2 pi)), ``gamma_xi``, ``gamma_eta`` (rad), ``u_z`` (m,
    None when the tilt stream does not carry it), ``h_min`` (m) and ``f_z`` (N, None without a
    contact block).
    """

    __slots__ = ("_increments", "contact", "film", "tilt")

    def __init__(self, tilt: Block, film: Block, contact: Block | None = None) -> None:
        self.tilt = tilt
        self.film = film
        self.contact = contact
        self._increments: np.ndarray | None = None

    def angle_increments(self) -> np.ndarray:
        """The shaft angle's increments from sample to sample, wrapped to [-pi, pi) (N - 1).

        ``(np.diff(a) + pi) % 2 pi - pi``: the data-quality test reads them (a keyphasor's
        jump) and the shaft angle's tracking continues the unwrapped angle with them; formed
        once for the frame.
        """
        if self._increments is None:
            a = self.shaft_angle
            d = a[1:] - a[:-1]  # np.diff
            self._increments = (d + math.pi) % TWO_PI - math.pi
        return self._increments

    @property
    def key(self) -> float:
        """Data time of the frame's first sample (s): the frame's identity."""
        return float(self.tilt.rows[0, 0])

    @property
    def t(self) -> np.ndarray:
        """Sample times (s)."""
        return self.tilt.rows[:, 0]

    @property
    def shaft_angle(self) -> np.ndarray:
        """The keyphasor's shaft angle (rad, wrapped)."""
        return self.tilt.column("shaft_angle")

    @property
    def gamma_xi(self) -> np.ndarray:
        """Stator tilt about xi (rad)."""
        return self.tilt.column("gamma_xi")

    @property
    def gamma_eta(self) -> np.ndarray:
        """Stator tilt about eta (rad)."""
        return self.tilt.column("gamma_eta")

    @property
    def u_z(self) -> np.ndarray | None:
        """Axial stator motion (m), None when the tilt stream does not carry it."""
        j = self.tilt.columns.get("u_z")
        return None if j is None else self.tilt.rows[:, j]

    @property
    def h_min(self) -> np.ndarray:
        """Minimum film thickness as the film stream reports it (m)."""
        return self.film.column("h_min")

    @property
    def f_z(self) -> np.ndarray | None:
        """Axial contact force (N), None without a contact block."""
        return None if self.contact is None else self.contact.column("f_z")

    def __reduce__(self) -> tuple[type[Frame], tuple[Any, ...]]:
        return (Frame, (self.tilt, self.film, self.contact))
