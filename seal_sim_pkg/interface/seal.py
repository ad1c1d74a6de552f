"""The seal's shared parameters as the nodes report them in their status values.

The simulator reports the seal it simulates (its ``/diagnostics`` values) and the monitor the
seal it is set for (its status values), under the keys of ``SEAL_REPORT_KEYS``: a monitor can
then tell that it is set for another seal, and an offline analysis of a bag takes the seal's
own values instead of guessing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from .contract import SEAL_REPORT_KEYS

__all__ = ["parse_seal_values", "seal_mismatches", "seal_values"]


def seal_values(params: Mapping[str, Any]) -> dict[str, str]:
    """Status values (``SEAL_REPORT_KEYS``) of the shared parameters present in ``params``.

    ``probe_radius`` is the probes' actual radius (0 in a parameter file means the outer one).
    """
    out: dict[str, str] = {}
    for name, key in SEAL_REPORT_KEYS.items():
        if name not in params:
            continue
        value = params[name]
        if name == "probe_angles_deg":
            out[key] = ",".join(repr(float(v)) for v in value)
        elif name == "probe_radius" and not value and "outer_radius" in params:
            out[key] = repr(float(params["outer_radius"]))
        else:
            out[key] = repr(float(value))
    return out


def parse_seal_values(values: Mapping[str, str]) -> dict[str, Any]:
    """The shared parameters found in status values (unreadable ones left out)."""
    out: dict[str, Any] = {}
    for name, key in SEAL_REPORT_KEYS.items():
        text = values.get(key)
        if text is None:
            continue
        try:
            if name == "probe_angles_deg":
                out[name] = [float(v) for v in text.split(",") if v.strip()]
            else:
                out[name] = float(text)
        except ValueError:
            continue
    return out


def seal_mismatches(mine: Mapping[str, Any], theirs: Mapping[str, Any]) -> list[str]:
    """Which shared parameters differ (by more than 0.1 %), each as 'name is X here but Y ...'."""
    out = []
    for name in SEAL_REPORT_KEYS:
        if name not in mine or name not in theirs:
            continue
        a, b = mine[name], theirs[name]
        if name == "probe_angles_deg":
            if len(a) != len(b) or any(abs(x - y) > 1e-6 for x, y in zip(a, b, strict=False)):
                out.append(f"{name} is {_text(a)} here but {_text(b)} for the seal")
            continue
        if name == "probe_radius" and (not a or not b):
            continue  # 0: the outer radius, compared as such by the caller
        a, b = float(a), float(b)
        if math.isfinite(b) and abs(a - b) > 1e-3 * max(abs(b), 1e-300):
            out.append(f"{name} is {a:g} here but {b:g} for the seal")
    return out


def _text(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"
