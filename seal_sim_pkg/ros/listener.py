"""An in-process rclpy node on a private context, spun in a thread: it records what it hears.

Used by ``seal-rig run`` (status line, alarm events), the benchmarks and the tests.
:meth:`Listener.alarm_history` receives the monitor's alarm history (``seal/alarm_changes``,
``seal/indicator_changes``): every level change in order, its sequence numbers checked, so that
a missed change is counted, never silent (:class:`AlarmHistory`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.srv import SetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

from ..interface.blocks import unpack_block
from ..interface.contract import LEVEL_CODES, TOPIC_ALARM_CHANGES
from .qos import alarm_changes_qos

__all__ = ["AlarmHistory", "HistoryEntry", "Listener", "block_rows", "stacked"]


@dataclass(frozen=True)
class HistoryEntry:
    """One change of the alarm history, as received."""

    sequence: int
    #: the monitor's life it belongs to (a restarted monitor starts a new one at sequence 1)
    stream_id: str
    #: the status's name: ``seal_rig monitor: contact`` (overall) or ``seal_rig monitor: <ind>``
    name: str
    level: int
    #: the level before (None for sequence 1, the monitor's state at start)
    previous: int | None
    #: data time of the change (s; nan when the monitor had no data yet)
    t: float
    message: str
    values: dict[str, str]
    #: when it arrived here (``time.monotonic()``)
    arrived: float


class AlarmHistory:
    """The receiving end of an alarm history topic: every change in order, gaps counted.

    ``entries`` holds the changes as they arrived; a sequence number skipped is a change this
    subscriber never received (``missed``, ``gaps``); a repeated one (a redelivery) is ignored.
    Each monitor life (``stream_id``) is numbered from 1: a first message above 1 means the
    changes before it were no longer in the publisher's history when this subscriber joined.
    Not thread-safe on its own: :meth:`Listener.alarm_history` adds under the listener's lock.
    """

    def __init__(self) -> None:
        self.entries: list[HistoryEntry] = []
        #: changes never received (sequence numbers skipped)
        self.missed = 0
        #: (stream_id, first sequence missing, first sequence received after)
        self.gaps: list[tuple[str, int, int]] = []
        #: the monitor lives seen, in order of their first change here
        self.streams: list[str] = []
        self._last: dict[str, int] = {}

    def add(self, msg: Any, arrived: float) -> HistoryEntry | None:
        """Take one message of the history; returns its entry (None: a repeat, or unreadable)."""
        values = {kv.key: kv.value for kv in msg.values}
        try:
            seq = int(values["sequence"])
        except (KeyError, ValueError):
            return None
        stream = values.get("stream_id", "")
        last = self._last.get(stream)
        if last is None:
            self.streams.append(stream)
            last = 0
        if seq <= last:
            return None
        if seq > last + 1:
            self.missed += seq - last - 1
            self.gaps.append((stream, last + 1, seq))
        self._last[stream] = seq
        level = int(msg.level if isinstance(msg.level, int) else msg.level[0])
        prev = values.get("previous_level", "")
        try:
            t = float(values.get("data_time_s", "nan"))
        except ValueError:
            t = float("nan")
        entry = HistoryEntry(
            sequence=seq,
            stream_id=stream,
            name=str(msg.name),
            level=level,
            previous=LEVEL_CODES.get(prev),
            t=t,
            message=str(msg.message),
            values=values,
            arrived=arrived,
        )
        self.entries.append(entry)
        return entry


class Listener:
    """In-process test node on a private context, spun by a SingleThreadedExecutor in a thread."""

    def __init__(self, name: str = "test_listener", use_sim_time: bool = False) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(
            name,
            context=self.context,
            parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, use_sim_time)],
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.messages: dict[str, list[tuple[float, Any]]] = {}
        #: the subscriptions by topic (``get_publisher_count()``: publishers matched)
        self.subscriptions: dict[str, Subscription] = {}
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._stop = threading.Event()
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # context shut down under us
                if self._stop.is_set():
                    return
                raise

    def subscribe(
        self,
        msg_type: Any,
        topic: str,
        qos: QoSProfile | int,
        transform: Callable[[Any], Any] | None = None,
    ) -> list[tuple[float, Any]]:
        """Subscribe; returns the list that receives (arrival time, message).

        The arrival time is ``time.monotonic()``; the message is ``transform(message)`` when a
        transform is given.
        """
        box: list[tuple[float, Any]] = []
        self.messages[topic] = box

        def cb(msg: Any) -> None:
            item = (time.monotonic(), transform(msg) if transform else msg)
            with self.lock:
                box.append(item)

        self.subscriptions[topic] = self.node.create_subscription(msg_type, topic, cb, qos)
        return box

    def alarm_history(self, topic: str = TOPIC_ALARM_CHANGES) -> AlarmHistory:
        """Subscribe to an alarm history topic (default the overall one) as deep as it is kept.

        Returns the :class:`AlarmHistory` that receives it (read it under :attr:`lock`).
        """
        history = AlarmHistory()

        def cb(msg: DiagnosticStatus) -> None:
            arrived = time.monotonic()
            with self.lock:
                history.add(msg, arrived)

        self.subscriptions[topic] = self.node.create_subscription(
            DiagnosticStatus, topic, cb, alarm_changes_qos()
        )
        return history

    def wait_for(
        self, predicate: Callable[[], bool], timeout: float, what: str = "condition"
    ) -> None:
        """Poll ``predicate`` under the lock until it holds (AssertionError after ``timeout`` s)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.lock:
                if predicate():
                    return
            time.sleep(0.02)
        raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")

    def call(
        self,
        srv_type: Any,
        name: str,
        request: Any,
        timeout: float = 20.0,
        qos: QoSProfile | None = None,
        error: type[Exception] = AssertionError,
    ) -> Any:
        """Call a service and wait for its answer (``error`` if none within ``timeout`` s).

        ``qos``: the client's QoS (rclpy's service default if None).
        """
        client = (
            self.node.create_client(srv_type, name)
            if qos is None
            else self.node.create_client(srv_type, name, qos_profile=qos)
        )
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise error(f"service {name} not available after {timeout:g} s")
            fut = client.call_async(request)
            end = time.monotonic() + timeout
            while not fut.done() and time.monotonic() < end:
                time.sleep(0.01)
            if not fut.done():
                raise error(f"service {name} did not answer within {timeout:g} s")
            return fut.result()
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, node_name: str, **values: Any) -> Any:
        """SetParameters on another node; returns the list of SetParametersResult."""
        req = SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        )
        return self.call(SetParameters, f"/{node_name}/set_parameters", req).results

    def close(self) -> None:
        """Stop the spin thread, destroy the node and shut down the listener's own context."""
        self._stop.set()
        self._thread.join(5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> Listener:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def block_rows(msg: Any) -> np.ndarray:
    """Transform for block subscriptions: the (N, C) array, copied out of the message."""
    return unpack_block(msg)[1].copy()


def stacked(box: list[tuple[float, np.ndarray]]) -> np.ndarray:
    """The rows of every block in a subscription's list, stacked."""
    return np.concatenate([a for _, a in box]) if box else np.empty((0, 0))
