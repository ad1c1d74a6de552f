"""Parameter specifications shared by every configurable part of the rig (no ROS, no physics).

One :class:`ParamSpec` per parameter gives its unit, meaning and allowed range; it validates
values (errors name the parameter, the value and the range), and the ROS nodes build their
parameter descriptors and docs/parameters.md its tables from the same objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["ParamSpec", "ParameterError"]


class ParameterError(ValueError):
    """A parameter value outside its allowed range (names parameter, value, range)."""


@dataclass(frozen=True)
class ParamSpec:
    """Unit, meaning and allowed range of one parameter."""

    unit: str
    description: str
    low: float | None = None
    high: float | None = None
    low_inclusive: bool = True
    high_inclusive: bool = True
    choices: tuple[str, ...] | None = None
    integer: bool = False
    #: a switch (true / false); ``low``, ``high`` and ``choices`` do not apply
    boolean: bool = False

    def range_text(self) -> str:
        """The allowed range as users read it, e.g. ``(0, 0.001] m`` or ``one of 'a', 'b'``."""
        if self.boolean:
            return "true or false"
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        lb = "[" if (self.low is not None and self.low_inclusive) else "("
        hb = "]" if (self.high is not None and self.high_inclusive) else ")"
        kind = "integer in " if self.integer else ""
        return f"{kind}{lb}{lo}, {hi}{hb}" + (f" {self.unit}" if self.unit not in ("", "-") else "")

    def check(self, name: str, value: Any) -> None:
        """Raise :class:`ParameterError` naming ``name``, ``value`` and the range if not allowed."""
        if self.boolean:
            if not isinstance(value, (bool, np.bool_)):
                raise ParameterError(
                    f"parameter '{name}' = {value!r} is not a switch: must be {self.range_text()}"
                )
            return
        if self.choices is not None:
            if value not in self.choices:
                raise ParameterError(
                    f"parameter '{name}' = {value!r} is not allowed: must be {self.range_text()}"
                )
            return
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ParameterError(
                f"parameter '{name}' = {value!r} is not a number: must be {self.range_text()}"
            )
        v = float(value)
        if not math.isfinite(v):
            raise ParameterError(
                f"parameter '{name}' = {value!r} is not finite: must be {self.range_text()}"
            )
        if self.integer and v != int(v):
            raise ParameterError(
                f"parameter '{name}' = {value!r} is not an integer: must be {self.range_text()}"
            )
        bad = False
        if self.low is not None:
            bad |= v < self.low if self.low_inclusive else v <= self.low
        if self.high is not None:
            bad |= v > self.high if self.high_inclusive else v >= self.high
        if bad:
            raise ParameterError(
                f"parameter '{name}' = {value!r} is out of range: must be {self.range_text()}"
            )
