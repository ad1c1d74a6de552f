"""The shipped parameter files and the ROS 2 parameter-file format (no ROS needed).

Presets and the monitor's settings are ROS 2 parameter YAML files (``node: ros__parameters:``
or ``/**: ros__parameters:``), read by the nodes through rclpy and by the offline tools here,
so both see the same values.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .paramspec import ParameterError

__all__ = ["config_dir", "load_ros_parameters", "preset_path"]

#: a file every config folder of this package holds (to recognise one)
_MARKER = "set1_light_contact.yaml"


def config_dir() -> Path:
    """Folder of the shipped parameter files, whatever the install mode.

    Source tree / editable install: ``<repo>/config``; pip or colcon install:
    ``<prefix>/share/seal_rig/config``.
    """
    here = Path(__file__).resolve().parent
    candidates = [here.parents[1] / "config"]
    prefixes = [
        sys.prefix,
        *(p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p),
    ]
    candidates += [Path(prefix) / "share" / "seal_rig" / "config" for prefix in prefixes]
    for c in candidates:
        if (c / _MARKER).is_file():
            return c
    raise FileNotFoundError(
        "seal_rig config folder not found; looked in: " + ", ".join(map(str, candidates))
    )


def preset_path(name_or_path: str | Path) -> Path:
    """A config file path: an existing path, or a preset name like ``set2_heavy_contact``."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    stem = p.name[:-5] if p.name.endswith(".yaml") else p.name
    cand = config_dir() / f"{stem}.yaml"
    if cand.is_file():
        return cand
    raise ParameterError(
        f"config '{name_or_path}' is neither a file nor a preset in {config_dir()}"
    )


def load_ros_parameters(path: str | Path, node_name: str) -> dict[str, Any]:
    """The ``ros__parameters`` for ``node_name`` in a ROS 2 parameter file, with flat names.

    Sections ``/**``, ``node_name`` and ``/node_name`` apply in that order (a node's own
    section overrides the wildcard, as rclpy does). Nested mappings become dotted names
    (``film_margin: {alert: 4}`` -> ``film_margin.alert``), as ROS declares them.
    """
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"parameter file '{path}' does not exist")
    with path.open() as fh:
        doc = yaml.safe_load(fh) or {}
    out: dict[str, Any] = {}

    def flatten(prefix: str, d: Mapping[str, Any]) -> None:
        for k, v in d.items():
            key = f"{prefix}{k}"
            if isinstance(v, Mapping):
                flatten(key + ".", v)
            else:
                out[key] = v

    found = False
    for key in ("/**", node_name, "/" + node_name):
        sect = doc.get(key)
        if isinstance(sect, Mapping) and isinstance(sect.get("ros__parameters"), Mapping):
            flatten("", sect["ros__parameters"])
            found = True
    if not found:
        raise ParameterError(
            f"parameter file '{path}' has no '{node_name}: ros__parameters:' or "
            "'/**: ros__parameters:' section"
        )
    return out
