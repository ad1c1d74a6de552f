"""What the seal_rig nodes and their ``main()`` entry points share."""

from __future__ import annotations

import importlib
import sys
import time
from collections.abc import Callable
from typing import Any

import rclpy
import rclpy.exceptions
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from ..interface.contract import SHARED_SEAL_PARAMETERS
from ..interface.paramspec import ParamSpec
from . import shutdown

__all__ = [
    "accept_integers_for_doubles",
    "descriptor",
    "message_class",
    "run_node",
    "time_msg",
    "unknown_parameters",
    "warn_unknown_overrides",
]

#: rclpy's own parameters and ROS conventions every node takes without declaring them itself
_ROS_OWN = ("use_sim_time", "start_type_description_service")
_ROS_OWN_PREFIXES = ("qos_overrides.",)


def _as_double(p: Parameter) -> Parameter:
    if p.type_ == Parameter.Type.INTEGER:
        return Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
    if p.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(p.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in p.value])
    return p


def accept_integers_for_doubles(node: Node, double_names: set[str]) -> None:
    """Let users type whole numbers for double parameters (``shaft_speed: 1500``, ``:=1500``).

    ROS types ``1500`` as an integer and refuses it for a double parameter; a user means 1500.0.
    Call before declaring: converts this node's start-up overrides (rclpy has no public hook for
    them) and registers a pre-set callback that converts run-time changes
    (``ros2 param set /simulator shaft_speed 1500``).
    """
    overrides = getattr(node, "_parameter_overrides", None)
    if isinstance(overrides, dict):
        for name in double_names & set(overrides):
            overrides[name] = _as_double(overrides[name])

    def convert(params: list[Parameter]) -> list[Parameter]:
        return [_as_double(p) if p.name in double_names else p for p in params]

    node.add_pre_set_parameters_callback(convert)


def unknown_parameters(node: Node, params: list[Parameter]) -> list[str]:
    """Names in a run-time change that the node does not have.

    Nodes created with ``allow_undeclared_parameters=True`` reject them in their own callback,
    by name (rclpy's refusal of undeclared parameters names none).
    """
    return [p.name for p in params if not node.has_parameter(p.name)]


def warn_unknown_overrides(node: Node) -> None:
    """Log start-up parameters the node does not have (a typo in a params file is not silent).

    The seal's shared parameters (``/**`` section of a preset) and ROS's own are expected.
    """
    overrides = getattr(node, "_parameter_overrides", None)
    if not isinstance(overrides, dict):
        return
    unknown = sorted(
        name
        for name in overrides
        if not node.has_parameter(name)
        and name not in SHARED_SEAL_PARAMETERS
        and name not in _ROS_OWN
        and not name.startswith(_ROS_OWN_PREFIXES)
    )
    if unknown:
        node.get_logger().warning(
            f"ignoring parameter(s) this node does not have: {', '.join(unknown)} "
            "(see docs/parameters.md)"
        )


#: longest wait of the spin loop (s): how soon it sees a stop asked for by a signal at the latest
SPIN_PERIOD_S = 0.1


def run_node(
    factory: Callable[[], Node],
    name: str,
    config_errors: tuple[type[BaseException], ...],
    args: list[str] | None = None,
    before_destroy: Callable[[Any], None] | None = None,
    executor_factory: Callable[[], Any] = SingleThreadedExecutor,
) -> int:
    """Init rclpy, build the node, spin until SIGINT / SIGTERM, shut down; returns the exit code.

    ``executor_factory``: the executor the node spins on (rclpy's single-threaded one by
    default; the monitor spins on the events executor, a third of the CPU per message).

    A configuration error (bad parameter) is reported on stderr as ``<name>: error: <message>``
    before anything runs (exit code 2). The stop signals are this process's own
    (:mod:`.shutdown`; rclpy installs no handler): the first SIGINT or SIGTERM ends the spin
    loop, every later one is ignored, so the shutdown below -- ``before_destroy`` (the
    recorder's last split), ``destroy_node``, the context -- always runs to its end, and the
    exit code is 0 (or the node's ``exit_code`` when it lost data on the way).
    """
    stop = shutdown.install(name)
    try:
        rclpy.init(
            args=args if args is not None else sys.argv,
            signal_handler_options=SignalHandlerOptions.NO,
        )
    except Exception as exc:  # rcl refuses the command line: say so in one line
        print(f"{name}: error: bad command line (--ros-args): {exc}", file=sys.stderr)
        return 2
    refused: tuple[type[BaseException], ...] = (
        *config_errors,
        rclpy.exceptions.InvalidParameterValueException,
        rclpy.exceptions.InvalidParameterTypeException,
    )
    node = None
    executor = executor_factory()
    code = 0
    try:
        node = factory()
        executor.add_node(node)
        # a stop signal wakes the spin (both executors' wake(): the events executor takes no
        # guard condition of the node's)
        stop.running(wake=executor.wake)
        while not stop.requested.is_set():
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    except ExternalShutdownException:  # the context was shut down from elsewhere
        pass
    except refused as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        code = 2
    finally:
        stop.stopping()
        if node is not None:
            if before_destroy is not None:
                before_destroy(node)
            # a node that lost data on the way says so in its exit code (``exit_code``)
            code = code or int(getattr(node, "exit_code", 0))
            if stop.received:  # on the console and in the node's log file (ROS_LOG_DIR)
                took = time.monotonic() - stop.first_at
                node.get_logger().info(
                    f"stopped ({stop.signal_name()}) in {took:.2f} s, exit code {code}"
                )
        # what is left holds no data: should it hang, the process ends itself with its code
        watchdog = stop.exit_if_teardown_hangs(code)
        if node is not None:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
        if watchdog is not None:
            watchdog.cancel()
        # the node is done, the process only exits now: a late signal must not kill it on the
        # way (at exit Python gives the signals back their default action, which is to die)
        shutdown.ignore_from_now_on()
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
