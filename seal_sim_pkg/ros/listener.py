"""An in-process rclpy node on a private context, spun in a thread: it records what it hears.

Used by ``seal-rig run`` (status line, alarm events), the benchmarks and the tests.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from types import TracebackType
from typing import Any

import numpy as np
import rclpy
from rcl_interfaces.srv import SetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

from ..interface.blocks import unpack_block

__all__ = ["Listener", "block_rows", "stacked"]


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
        self._stop = False
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # context shut down under us
                if self._stop:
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
        self._stop = True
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
