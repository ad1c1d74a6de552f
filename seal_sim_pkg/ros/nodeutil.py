"""What the seal_rig nodes and their ``main()`` entry points share."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from typing import Any

import rclpy
import rclpy.exceptions
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from ..interface.paramspec import ParamSpec

__all__ = ["descriptor", "message_class", "run_node", "time_msg"]


def run_node(
    factory: Callable[[], Node],
    name: str,
    config_errors: tuple[type[BaseException], ...],
    args: list[str] | None = None,
    before_destroy: Callable[[Any], None] | None = None,
) -> int:
    """Init rclpy, build the node, spin until Ctrl-C / SIGTERM, shut down; returns the exit code.

    A configuration error (bad parameter) is reported on stderr as ``<name>: error: <message>``
    before anything runs (exit code 2); SIGINT and SIGTERM end the node cleanly (exit code 0).
    """
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    code = 0
    try:
        node = factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (
        *config_errors,
        rclpy.exceptions.InvalidParameterValueException,
        rclpy.exceptions.InvalidParameterTypeException,
    ) as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        code = 2
    except Exception:
        # SIGINT shuts the context down from the signal handler; a callback already running
        # (a timer publishing a block) then fails with "publisher's context is invalid".
        # That is the clean end the user asked for, not a crash; anything else is.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            if before_destroy is not None:
                before_destroy(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def descriptor(
    name: str,
    spec: ParamSpec,
    read_only: bool = False,
    array: bool = False,
    description: str | None = None,
) -> ParameterDescriptor:
    """ParameterDescriptor from a ParamSpec.

    Carries the description with its unit, the range text, the numeric range and read-only.
    """
    d = ParameterDescriptor(
        name=name,
        description=description or f"{spec.description} [{spec.unit}]",
        additional_constraints=f"allowed: {spec.range_text()}"
        + ("; read-only at run time" if read_only else ""),
        read_only=read_only,
    )
    if spec.choices is None and not array and spec.low is not None and spec.high is not None:
        if spec.integer:
            d.integer_range = [
                IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)
            ]
        else:
            d.floating_point_range = [
                FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)
            ]
    return d


def time_msg(t_s: float) -> Time:
    """builtin_interfaces/Time of ``t_s`` seconds (for /clock)."""
    ns = round(t_s * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def message_class(type_name: str) -> Any:
    """The Python class of a ROS type name such as ``std_msgs/msg/Float64MultiArray``."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
