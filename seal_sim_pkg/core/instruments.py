"""Instrument faults: what a real bench's transducers and links do wrong, applied to what is sent.

The model is never touched: a fault changes the samples of a channel (a probe drops out, sticks,
drifts, ...) or the publication of blocks (lost, late, slower, stalled), so that consumers can be
tested against a seal that behaves like a real one with a bench that does not. Ground truth comes
from the model's clean samples (docs/alarm_testing.md).

A fault is a mapping (from a scenario file or the simulator's ``instrument_faults`` parameter)::

    {type: stuck, channel: probe_0, at: 2.0, duration: 3.0}
    {type: bias, channel: h_min, at: 1.0, offset: 5.0e-7}
    {type: lost_blocks, at: 4.0, duration: 1.0, probability: 0.3, streams: [tilt]}

``at`` is the data time (s) the fault begins, ``duration`` (s) how long it lasts (none: for the
rest of the run). :func:`parse_faults` validates everything before anything runs and refuses an
unknown type, an unknown channel or a setting out of range with a message naming it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..interface.contract import (
    CONTACT_CHANNELS,
    METER_CHANNELS,
    STREAM_KINDS,
    TILT_CHANNELS,
    film_channels,
)
from ..interface.paramspec import ParameterError, ParamSpec

__all__ = [
    "CHANNEL_FAULTS",
    "FAULT_SETTINGS",
    "STREAM_FAULTS",
    "Fault",
    "FaultSet",
    "parse_faults",
    "stream_channels",
]

#: faults that change the samples of one channel
CHANNEL_FAULTS = (
    "dropout",
    "stuck",
    "bias",
    "drift",
    "spikes",
    "noise",
    "clip",
    "keyphasor_loss",
    "double_trigger",
)
#: faults that change the publication of blocks
STREAM_FAULTS = ("lost_blocks", "late_blocks", "rate_drop", "stall")

#: the streams a stream fault acts on unless it names them: the three block streams (the meter
#: stream, ``meters``, only when named)
_STREAMS = ("tilt", "film", "contact")

#: Bound of the size settings (offset, rate, amplitude, std) in the channel's own SI unit: wide
#: enough for every channel (a temperature in K, a power in W as much as a gap in m), a check
#: against garbage, not a physical limit.
FAULT_SIZE_LIMIT = 1.0e6

#: every setting of every fault type, beyond type, channel, at and duration (defaults: None =
#: required)
FAULT_SETTINGS: dict[str, dict[str, tuple[ParamSpec, Any]]] = {
    "dropout": {
        "value": (
            ParamSpec(
                "unit of the channel", "value the channel reads (default NaN)", -1.0e9, 1.0e9
            ),
            math.nan,
        )
    },
    "stuck": {
        "value": (
            ParamSpec(
                "unit of the channel",
                "value it sticks at (default: the last value before the fault)",
                -1.0e9,
                1.0e9,
            ),
            math.nan,
        )
    },
    "bias": {
        "offset": (
            ParamSpec(
                "unit of the channel",
                "step added to the channel",
                -FAULT_SIZE_LIMIT,
                FAULT_SIZE_LIMIT,
            ),
            None,
        )
    },
    "drift": {
        "rate": (
            ParamSpec(
                "unit of the channel per s",
                "ramp added from the fault's start",
                -FAULT_SIZE_LIMIT,
                FAULT_SIZE_LIMIT,
            ),
            None,
        )
    },
    "spikes": {
        "amplitude": (
            ParamSpec(
                "unit of the channel",
                "spike height (sign random)",
                0.0,
                FAULT_SIZE_LIMIT,
                low_inclusive=False,
            ),
            None,
        ),
        "rate_hz": (
            ParamSpec("Hz", "mean spikes per second", 0.0, 1.0e5, low_inclusive=False),
            100.0,
        ),
    },
    "noise": {
        "std": (
            ParamSpec(
                "unit of the channel",
                "Gaussian noise added",
                0.0,
                FAULT_SIZE_LIMIT,
                low_inclusive=False,
            ),
            None,
        )
    },
    "clip": {
        "low": (
            ParamSpec("unit of the channel", "lower end of the transducer's range", -1.0e9, 1.0e9),
            -math.inf,
        ),
        "high": (
            ParamSpec("unit of the channel", "upper end of the transducer's range", -1.0e9, 1.0e9),
            math.inf,
        ),
    },
    "keyphasor_loss": {},
    "double_trigger": {
        "angle": (
            ParamSpec(
                "rad",
                "shaft angle of the extra trigger mark",
                0.0,
                2.0 * math.pi,
                low_inclusive=False,
                high_inclusive=False,
            ),
            2.0,
        )
    },
    "lost_blocks": {
        "probability": (
            ParamSpec("-", "chance a block is not published", 0.0, 1.0, low_inclusive=False),
            1.0,
        )
    },
    "late_blocks": {
        "max_delay_s": (
            ParamSpec(
                "s", "blocks held back by up to this (order kept)", 0.0, 10.0, low_inclusive=False
            ),
            0.2,
        )
    },
    "rate_drop": {
        "factor": (
            ParamSpec(
                "-",
                "the stream's pace falls to this fraction",
                0.0,
                1.0,
                low_inclusive=False,
                high_inclusive=False,
            ),
            0.5,
        )
    },
    "stall": {},
}
_TIME_SPECS = {
    "at": ParamSpec("s", "data time the fault begins", 0.0, 1.0e7),
    "duration": ParamSpec("s", "how long the fault lasts", 0.0, 1.0e7, low_inclusive=False),
}


def stream_channels(n_probes: int) -> dict[str, tuple[str, ...]]:
    """The channels (``t`` excluded) of each stream kind, as the simulator publishes them.

    Every one of them can be faulted, the meter stream's as the others.
    """
    return {
        "tilt": TILT_CHANNELS[1:],
        "film": film_channels(n_probes)[1:],
        "contact": CONTACT_CHANNELS[1:],
        "meters": METER_CHANNELS[1:],
    }


@dataclass
class Fault:
    """One validated fault; its state (stuck value, delay queue) lives with it."""

    type: str
    at: float
    duration: float | None
    channel: str | None = None
    stream: str | None = None  #: the stream of ``channel``
    streams: tuple[str, ...] = _STREAMS  #: the streams a stream fault acts on
    settings: dict[str, float] = field(default_factory=dict)
    index: int = 0
    #: a stall served; the value a stuck channel holds
    served: bool = False
    _held: float | None = None

    @property
    def name(self) -> str:
        """``type:channel`` or ``type:streams`` (what the ground truth lists)."""
        target = self.channel if self.channel else "+".join(self.streams)
        return f"{self.type}:{target}"

    @property
    def end(self) -> float:
        """Data time the fault ends (inf when it lasts the run)."""
        return math.inf if self.duration is None else self.at + self.duration

    def active(self, t: float) -> bool:
        """Whether the fault acts at data time ``t``."""
        return self.at <= t < self.end

    def describe(self) -> dict[str, Any]:
        """The fault as a mapping (as given, with defaults filled in)."""
        out: dict[str, Any] = {"type": self.type, "at": self.at}
        if self.duration is not None:
            out["duration"] = self.duration
        if self.channel:
            out["channel"] = self.channel
        elif self.type in STREAM_FAULTS:
            out["streams"] = list(self.streams)
        out.update(self.settings)
        return out


def _check(spec: ParamSpec, label: str, value: Any) -> float:
    if isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    spec.check(label, value)
    return float(value)


def parse_faults(specs: Sequence[Mapping[str, Any]] | None, n_probes: int = 3) -> list[Fault]:
    """Validate fault specifications (see the module docstring); refuse what is not understood.

    Errors name the fault (its position and type), the setting, the value and the allowed range.
    """
    channels = stream_channels(n_probes)
    out: list[Fault] = []
    for i, raw in enumerate(specs or []):
        where = f"fault {i + 1}"
        if not isinstance(raw, Mapping):
            raise ParameterError(f"{where}: {raw!r} is not a mapping like {{type: stuck, ...}}")
        kind = raw.get("type")
        if kind not in FAULT_SETTINGS:
            raise ParameterError(
                f"{where}: unknown fault type {kind!r}; known: {', '.join(FAULT_SETTINGS)}"
            )
        where = f"fault {i + 1} ({kind})"
        allowed = {"type", "at", "duration", *FAULT_SETTINGS[kind]}
        allowed |= {"channel"} if kind in CHANNEL_FAULTS else {"streams"}
        unknown = sorted(set(raw) - allowed)
        if unknown:
            raise ParameterError(
                f"{where}: unknown setting(s) {', '.join(unknown)}; "
                f"allowed: {', '.join(sorted(allowed))}"
            )
        at = _check(_TIME_SPECS["at"], f"{where} 'at'", raw.get("at", 0.0))
        duration = raw.get("duration")
        if duration is not None:
            duration = _check(_TIME_SPECS["duration"], f"{where} 'duration'", duration)
        elif kind == "stall":
            raise ParameterError(f"{where}: a stall needs a 'duration' (s)")
        fault = Fault(kind, at, duration, index=i)
        if kind in CHANNEL_FAULTS:
            channel = raw.get("channel")
            if kind in ("keyphasor_loss", "double_trigger"):
                channel = channel or "shaft_angle"
                if channel != "shaft_angle":
                    raise ParameterError(
                        f"{where}: acts on the keyphasor, channel 'shaft_angle', not {channel!r}"
                    )
            stream = next((s for s, chans in channels.items() if channel in chans), None)
            if stream is None:
                known = ", ".join(c for chans in channels.values() for c in chans)
                raise ParameterError(f"{where}: unknown channel {channel!r}; channels: {known}")
            fault.channel, fault.stream = str(channel), stream
        else:
            streams = raw.get("streams", list(_STREAMS))
            if isinstance(streams, str):
                streams = [streams]
            bad = [s for s in streams if s not in STREAM_KINDS]
            if bad or not streams:
                raise ParameterError(
                    f"{where}: streams {streams!r} must be some of {', '.join(STREAM_KINDS)}"
                )
            fault.streams = tuple(streams)
        for name, (spec, default) in FAULT_SETTINGS[kind].items():
            if name in raw:
                fault.settings[name] = _check(spec, f"{where} '{name}'", raw[name])
            elif default is None:
                raise ParameterError(
                    f"{where}: setting '{name}' ({spec.description}, {spec.unit}) is required: "
                    f"{spec.range_text()}"
                )
            else:
                fault.settings[name] = float(default)
        if kind == "clip" and not fault.settings["low"] < fault.settings["high"]:
            raise ParameterError(f"{where}: 'low' must be below 'high'")
        out.append(fault)
    return out


class FaultSet:
    """The faults of a run, applied block by block to what is published (never to the model)."""

    def __init__(self, faults: Sequence[Fault], seed: int = 0) -> None:
        self.faults = list(faults)
        self._rng = np.random.default_rng(seed)

    def __bool__(self) -> bool:
        return bool(self.faults)

    def active_names(self, t0: float, t1: float) -> list[str]:
        """Names of the faults acting anywhere in the data-time span [t0, t1].

        A stall holds the stream in wall time, not data time: it is named in the block it
        interrupts (the one holding its ``at``).
        """
        out = []
        for f in self.faults:
            end = f.at if f.type == "stall" else f.end
            if f.at <= t1 and (t0 < end or (f.type == "stall" and t0 <= f.at)):
                out.append(f.name)
        return out

    def apply(self, stream: str, channels: tuple[str, ...], rows: np.ndarray) -> np.ndarray:
        """The block's rows (column 0 is ``t``) as the faulty instruments read them (a copy)."""
        if not rows.shape[0]:
            return rows
        t = rows[:, 0]
        out = rows
        for f in self.faults:
            if f.type in STREAM_FAULTS or f.stream != stream or f.channel not in channels:
                continue
            mask = (t >= f.at) & (t < f.end)
            if not mask.any():
                if f.type == "stuck" and t[-1] < f.at:
                    f._held = float(rows[-1, channels.index(f.channel)])
                continue
            if out is rows:
                out = rows.copy()
            self._apply_one(f, channels.index(f.channel), t, out, mask)
        return out

    def _apply_one(
        self, f: Fault, j: int, t: np.ndarray, rows: np.ndarray, mask: np.ndarray
    ) -> None:
        col = rows[:, j]
        s = f.settings
        if f.type == "dropout":
            col[mask] = s["value"]
        elif f.type in ("stuck", "keyphasor_loss"):
            value = s.get("value", math.nan)
            if math.isnan(value):
                if f._held is None:
                    first = int(np.argmax(mask))
                    f._held = float(col[first - 1]) if first > 0 else float(col[first])
                value = f._held
            col[mask] = value
        elif f.type == "bias":
            col[mask] += s["offset"]
        elif f.type == "drift":
            col[mask] += s["rate"] * (t[mask] - f.at)
        elif f.type == "spikes":
            dt = float(t[1] - t[0]) if t.size > 1 else 1.0
            hit = mask & (self._rng.random(t.size) < s["rate_hz"] * dt)
            col[hit] += s["amplitude"] * self._rng.choice([-1.0, 1.0], int(hit.sum()))
        elif f.type == "noise":
            col[mask] += self._rng.normal(0.0, s["std"], int(mask.sum()))
        elif f.type == "clip":
            col[mask] = np.clip(col[mask], s["low"], s["high"])
        elif f.type == "double_trigger":
            # an extra trigger mark at ``angle``: the keyphasor-derived angle restarts there too
            a = s["angle"]
            late = mask & (col >= a)
            col[late] -= a

    # ------------------------------------------------------------------ publication
    def dropped(self, stream: str, t0: float) -> bool:
        """Whether the block of ``stream`` starting at data time ``t0`` is lost."""
        for f in self.faults:
            lost = f.type == "lost_blocks" and stream in f.streams and f.active(t0)
            if lost and self._rng.random() < f.settings["probability"]:
                return True
        return False

    def delay_s(self, stream: str, t0: float) -> float:
        """Wall-time delay of the block's publication (late/jittered blocks)."""
        delay = 0.0
        for f in self.faults:
            if f.type == "late_blocks" and stream in f.streams and f.active(t0):
                delay = max(delay, float(self._rng.uniform(0.0, f.settings["max_delay_s"])))
        return delay

    def pace_factor(self, t0: float) -> float:
        """Factor on the stream's pace at data time ``t0`` (a publication-rate drop)."""
        factor = 1.0
        for f in self.faults:
            if f.type == "rate_drop" and f.active(t0):
                factor = min(factor, f.settings["factor"])
        return factor

    def stall(self, t0: float) -> Fault | None:
        """The stall fault starting at or before data time ``t0`` and not yet served, if any."""
        for f in self.faults:
            if f.type == "stall" and f.at <= t0 and not f.served:
                return f
        return None
