"""The shipped parameter files and the ROS 2 parameter-file format (no ROS needed).

Presets and the monitor's settings are ROS 2 parameter YAML files (``node: ros__parameters:``
or ``/**: ros__parameters:``), read by the nodes through rclpy and by the offline tools here,
so both see the same values.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from .paramspec import ParameterError

__all__ = [
    "RosYamlLoader",
    "config_dir",
    "load_ros_parameters",
    "output_dir",
    "parse_value",
    "preset_path",
]


class RosYamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader with YAML 1.2 numbers, as ROS's parameter parser reads them.

    PyYAML follows YAML 1.1, where ``1e-7`` and ``1.0e5`` (no sign, or no dot) are strings;
    rcl's parser and every ROS user read them as numbers.
    """


RosYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def parse_value(text: str) -> Any:
    """A command-line value (``--set NAME=VALUE``) as ROS types it: number, bool, list, string."""
    try:
        return yaml.load(text, Loader=RosYamlLoader)
    except yaml.YAMLError:
        return text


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
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"parameter file '{path}' does not exist")
    try:
        with path.open() as fh:
            doc = yaml.load(fh, Loader=RosYamlLoader) or {}
    except yaml.YAMLError as exc:
        raise ParameterError(f"parameter file '{path}' is not valid YAML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"parameter file '{path}' cannot be read: {exc}") from None
    if not isinstance(doc, Mapping):
        raise ParameterError(
            f"parameter file '{path}' holds a {type(doc).__name__}, not node sections: a ROS 2 "
            "parameter file maps node names (or '/**') to 'ros__parameters:'"
        )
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


def output_dir(path: str | Path, what: str = "--out") -> Path:
    """Create the output folder ``path`` (and its parents), or say clearly why it cannot be.

    Raises :class:`ParameterError` naming ``what``, the path and the reason: an existing file,
    a parent that is not a folder, no permission, a read-only file system.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ParameterError(f"{what} '{p}' exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(f"{what} '{p}' cannot be created: {exc.strerror or exc}") from None
    if not os.access(p, os.W_OK | os.X_OK):
        raise ParameterError(f"{what} '{p}' is not writable")
    return p
