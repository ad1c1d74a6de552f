"""The rig's trends for ROS plotters: each TREND_PERIOD_S of data reduced to a few values.

A 20 kHz block stream plots as one point per message in Foxglove, PlotJuggler or rqt_plot; the
trends give them the rig at 10 points a second in standard stamped messages
(:mod:`seal_sim_pkg.ros.trend` publishes them; docs/interfaces.md, "Trends"). Over each
interval [k P, (k + 1) P) of data time (P = ``TREND_PERIOD_S``, 0.1 s):

* the tilt envelope: least and greatest gamma_xi, gamma_eta (rad) and u_z (m);
* the film: least and greatest h_min (m) and the least h_min over the surface roughness sigma
  (the film margin, before the monitor's 5-point median);
* the contact wrench at the interval's greatest axial asperity force: f_z (N) and the contact
  moments m_xi, m_eta (N m) at that sample;
* the meters' means: shaft speed (rad/s), leakage (m^3/s), friction torque (N m), face
  temperature (K).

No ROS, numpy only: the simulator node feeds it the blocks it publishes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..interface.contract import CONTACT_CHANNELS, METER_CHANNELS, TILT_CHANNELS, TREND_PERIOD_S

__all__ = ["TrendRecord", "TrendReducer"]

_TILT = [TILT_CHANNELS.index(c) for c in ("gamma_xi", "gamma_eta", "u_z")]
_CONTACT = [CONTACT_CHANNELS.index(c) for c in ("f_z", "m_xi", "m_eta")]
_METER_NAMES = ("shaft_speed", "leakage", "friction_torque", "face_temperature")
_METERS = [METER_CHANNELS.index(c) for c in _METER_NAMES]


@dataclass(frozen=True)
class TrendRecord:
    """One interval of the trends (SI units; NaN where the interval had no such samples)."""

    #: data time of the interval's end (s): the messages' stamp
    t: float
    #: least and greatest (gamma_xi, gamma_eta, u_z) over the interval
    tilt_min: tuple[float, float, float]
    tilt_max: tuple[float, float, float]
    #: least h_min, greatest h_min (m), least h_min / sigma
    film: tuple[float, float, float]
    #: (f_z, m_xi, m_eta) at the interval's greatest f_z
    contact: tuple[float, float, float]
    #: means of shaft speed, leakage, friction torque, face temperature (no meter rows: NaN)
    meters: tuple[float, float, float, float]


class TrendReducer:
    """Blocks of the rig's streams -> one :class:`TrendRecord` per ``period_s`` of data time.

    :meth:`add` takes one block of each stream (tilt, film, contact and the meter rows, in the
    contract's channel order, ``t`` first) and returns the records of the intervals the block
    completed (usually none, one every tenth 10 ms block). A block is counted in the interval
    its first sample lies in.
    """

    def __init__(self, surface_sigma: float, period_s: float = TREND_PERIOD_S) -> None:
        if not (math.isfinite(surface_sigma) and surface_sigma > 0.0):
            raise ValueError(f"surface_sigma = {surface_sigma!r} must be > 0 (m)")
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ValueError(f"period_s = {period_s!r} must be > 0 (s)")
        self.surface_sigma = float(surface_sigma)
        self.period_s = float(period_s)
        self._interval: int | None = None
        self._reset()

    def _reset(self) -> None:
        self._t_end = -math.inf
        self._tilt_lo = np.full(3, np.inf)
        self._tilt_hi = np.full(3, -np.inf)
        self._h_lo = math.inf
        self._h_hi = -math.inf
        self._contact = (-math.inf, math.nan, math.nan)
        self._meter_sum = np.zeros(4)
        self._meter_rows = 0

    def add(
        self,
        tilt: np.ndarray,
        film: np.ndarray,
        contact: np.ndarray,
        meters: np.ndarray | None = None,
    ) -> list[TrendRecord]:
        """Take one block of each stream; the records of the intervals it completed."""
        if tilt.shape[0] == 0:
            return []
        out: list[TrendRecord] = []
        k = math.floor(float(tilt[0, 0]) / self.period_s + 1e-9)
        if self._interval is not None and k != self._interval:
            record = self._record()
            if record is not None:
                out.append(record)
            self._reset()
        self._interval = k
        self._t_end = max(self._t_end, float(tilt[-1, 0]))
        tv = tilt[:, _TILT]
        np.minimum(self._tilt_lo, tv.min(axis=0), out=self._tilt_lo)
        np.maximum(self._tilt_hi, tv.max(axis=0), out=self._tilt_hi)
        if film.shape[0]:
            h = film[:, 1]
            self._h_lo = min(self._h_lo, float(h.min()))
            self._h_hi = max(self._h_hi, float(h.max()))
        if contact.shape[0]:
            i = int(np.argmax(contact[:, _CONTACT[0]]))
            if contact[i, _CONTACT[0]] > self._contact[0]:
                f, mx, my = (float(v) for v in contact[i, _CONTACT])
                self._contact = (f, mx, my)
        if meters is not None and meters.shape[0]:
            self._meter_sum += meters[:, _METERS].sum(axis=0)
            self._meter_rows += meters.shape[0]
        return out

    def flush(self) -> list[TrendRecord]:
        """The record of the interval in progress (at the end of a stream)."""
        record = self._record()
        self._reset()
        self._interval = None
        return [record] if record is not None else []

    def _record(self) -> TrendRecord | None:
        if not math.isfinite(self._t_end):
            return None
        nan = math.nan
        lo = _triple(self._tilt_lo)
        hi = _triple(self._tilt_hi)
        h_lo = self._h_lo if math.isfinite(self._h_lo) else nan
        h_hi = self._h_hi if math.isfinite(self._h_hi) else nan
        contact = self._contact if math.isfinite(self._contact[0]) else (nan, nan, nan)
        m = self._meter_sum / self._meter_rows if self._meter_rows else np.full(4, nan)
        means = (float(m[0]), float(m[1]), float(m[2]), float(m[3]))
        return TrendRecord(
            t=self._t_end,
            tilt_min=lo,
            tilt_max=hi,
            film=(h_lo, h_hi, h_lo / self.surface_sigma),
            contact=contact,
            meters=means,
        )


def _triple(v: np.ndarray) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])
