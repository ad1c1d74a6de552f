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
    "DuplicateKeyError",
    "RosYamlLoader",
    "StrictSafeLoader",
    "config_dir",
    "load_ros_parameters",
    "load_yaml",
    "output_dir",
    "parse_value",
    "preset_path",
    "yaml_error_line",
]


class DuplicateKeyError(yaml.constructor.ConstructorError):
    """A mapping gives one key twice (YAML wants keys unique; PyYAML would keep the last)."""


class StrictSafeLoader(yaml.SafeLoader):
    """PyYAML's safe loader refusing a key given twice in one mapping.

    PyYAML (and rcl's parameter parser) silently keep the last of two equal keys, so a
    ``duration:`` written twice, or a ``stale_timeout_s`` set in two places of a section, would
    take the value a reader did not look at. Keys merged in with ``<<`` may be overridden, as
    YAML's merge key allows.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        """The mapping of ``node``; :class:`DuplicateKeyError` at a key's second occurrence."""
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, yaml.Node] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.setdefault(key, key_node)
                except TypeError:  # an unhashable key: the base class says so
                    continue
                if first is not key_node:
                    raise DuplicateKeyError(
                        None,
                        None,
                        f"key {key!r} is given twice (first at line {first.start_mark.line + 1});"
                        " give each key once",
                        key_node.start_mark,
                    )
        return super().construct_mapping(node, deep)


class RosYamlLoader(StrictSafeLoader):
    """PyYAML's safe loader with YAML 1.2 numbers, as ROS's parameter parser reads them.

    PyYAML follows YAML 1.1, where ``1e-7`` and ``1.0e5`` (no sign, or no dot) are strings;
    rcl's parser and every ROS user read them as numbers. A key given twice in one mapping is
    refused (:class:`StrictSafeLoader`).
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


def yaml_error_line(exc: yaml.YAMLError) -> str:
    """A YAML error on one line: where (line, column) and what, with its context.

    PyYAML's own text spans several lines (the offending line quoted, a caret under it).
    """
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        what = exc.problem or exc.context or "invalid YAML"
        context = ""
        if exc.context and exc.problem:
            cm = exc.context_mark
            context = f" ({exc.context}" + (f" at line {cm.line + 1})" if cm else ")")
        return f"{where}{what}{context}"
    return " ".join(str(exc).split())


def load_yaml(path: str | Path, what: str) -> Any:
    """Read the YAML file ``path`` (ROS numbers, keys unique); :class:`ParameterError` if bad.

    ``what`` names the file in the message (``scenario``, ``sweep spec``, ...): one line with
    the file, where in it and what is wrong.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except IsADirectoryError:
        raise ParameterError(f"{what} '{p}' is a folder, not a file") from None
    except FileNotFoundError:
        raise ParameterError(f"{what} '{p}' does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise ParameterError(f"{what} '{p}' cannot be read: {reason}") from None
    try:
        return yaml.load(text, Loader=RosYamlLoader)
    except yaml.YAMLError as exc:
        raise ParameterError(f"{what} '{p}' is not valid YAML: {yaml_error_line(exc)}") from None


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
    """A config file path: an existing path, or a preset name like ``set2_heavy_contact``.

    A path with a folder in it (``/x/set1_no_contact.yaml``, ``./mine.yaml``) names a file: when
    it does not exist that is an error, never the shipped preset of the same name.
    """
    p = Path(name_or_path)
    if p.is_file():
        return p
    if len(p.parts) > 1 or str(name_or_path).startswith("."):
        raise ParameterError(f"config file '{name_or_path}' does not exist")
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
    doc = load_yaml(path, "parameter file") or {}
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
