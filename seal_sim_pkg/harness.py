"""Harness for integration tests (ours and users') that start real ROS 2 nodes as processes.

Used by seal_rig's own tests, benchmarks and ``seal-rig run``; users testing their
alarm consumers against the simulator can use it too::

    from seal_sim_pkg.harness import Listener, NodeProcess, ros_env
    env = ros_env(tmp_dir)                       # private domain, localhost only
    with Listener() as L, NodeProcess("simulator", ["--params-file", cfg], env, tmp_dir / "sim.log"):
        ...

* every test gets its own ROS_DOMAIN_ID (no crosstalk with other tests or runs),
  localhost-only discovery, UDP transport (no shared-memory leftovers), logs in a
  temp dir;
* :class:`NodeProcess` starts a console script of this package as a process and
  always stops it (SIGINT, then SIGKILL) -- CI never hangs on a stray node;
* :class:`Listener` is an in-process rclpy node on a private context, spun in a
  thread, that records messages and calls services.
"""

from __future__ import annotations

import itertools
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable

import numpy as np

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[1]  # the source tree (tests only)

_domains = itertools.count(random.Random(os.getpid()).randrange(230))


def ros_env(tmp_path: Path, domain_id: int | None = None) -> dict[str, str]:
    """Environment for one test or run: a fresh domain, localhost discovery, UDP, temp logs."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id if domain_id is not None else 1 + next(_domains) % 230)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
    env["ROS_LOG_DIR"] = str(tmp_path / "ros_log")
    env.setdefault("HOME", str(tmp_path))
    env["PYTHONUNBUFFERED"] = "1"
    return env


#: the variables :func:`ros_env` sets
ROS_ENV_KEYS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTDDS_BUILTIN_TRANSPORTS", "ROS_LOG_DIR", "HOME")


def apply_env(env: dict[str, str]) -> None:
    """Make this process use ``env``'s ROS settings (before creating a context)."""
    for k in ROS_ENV_KEYS:
        os.environ[k] = env[k]


#: console script -> module, for installs where the scripts are not next to the interpreter
NODE_MODULES = {
    "simulator": "seal_sim_pkg.simulator_node",
    "monitor": "seal_monitor_pkg.monitor_node",
    "recorder": "seal_sim_pkg.recorder_node",
}


def node_command(exe: str) -> list[str]:
    """How to start one of this package's executables, whatever the install mode.

    The console script next to the interpreter (venv / pip), else under an
    ``AMENT_PREFIX_PATH`` prefix's ``lib/seal_rig`` (colcon), else ``python -m`` its module.
    """
    candidates = [BIN / exe, Path(sys.argv[0]).resolve().parent / exe]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / "lib" / "seal_rig" / exe)
    for c in candidates:
        if c.is_file() and os.access(c, os.X_OK):
            return [str(c)]
    return [sys.executable, "-m", NODE_MODULES[exe]]


class NodeProcess:
    """A node of this package started as its own process, stopped (SIGINT, then SIGKILL) on exit."""

    def __init__(self, exe: str, ros_args: list[str], env: dict[str, str], log_path: Path, extra_args=()):
        self.name = exe
        self.cmd = [*node_command(exe), *extra_args, "--ros-args", *ros_args]
        self.env = env
        self.log_path = log_path
        self.proc: subprocess.Popen | None = None

    def __enter__(self) -> "NodeProcess":
        self._log = open(self.log_path, "wb")
        # own session: a Ctrl-C at the terminal reaches only the parent, which stops the nodes in order
        self.proc = subprocess.Popen(self.cmd, env=self.env, stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        return self

    def stop(self, sig=signal.SIGINT, timeout: float = 15.0) -> int:
        if self.proc is None:
            return 0
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        return self.proc.returncode

    def __exit__(self, *exc) -> None:
        self.stop()
        self._log.close()

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None


class Listener:
    """In-process test node on a private context, spun by a SingleThreadedExecutor in a thread."""

    def __init__(self, name: str = "test_listener", use_sim_time: bool = False) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        self.rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(
            name, context=self.context,
            parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, use_sim_time)],
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.messages: dict[str, list] = {}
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

    def subscribe(self, msg_type, topic: str, qos, transform: Callable | None = None) -> list:
        box: list = []
        self.messages[topic] = box

        def cb(msg):
            item = (time.monotonic(), transform(msg) if transform else msg)
            with self.lock:
                box.append(item)

        self.node.create_subscription(msg_type, topic, cb, qos)
        return box

    def wait_for(self, predicate: Callable[[], bool], timeout: float, what: str = "condition") -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.lock:
                if predicate():
                    return
            time.sleep(0.02)
        raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")

    def call(self, srv_type, name: str, request, timeout: float = 20.0):
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise AssertionError(f"service {name} not available after {timeout:g} s")
            fut = client.call_async(request)
            end = time.monotonic() + timeout
            while not fut.done() and time.monotonic() < end:
                time.sleep(0.01)
            if not fut.done():
                raise AssertionError(f"service {name} did not answer within {timeout:g} s")
            return fut.result()
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, node_name: str, **values):
        """SetParameters on another node; returns the list of SetParametersResult."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        return self.call(SetParameters, f"/{node_name}/set_parameters", req).results

    def close(self) -> None:
        self._stop = True
        self._thread.join(5)
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> "Listener":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def block_rows(msg) -> np.ndarray:
    """Transform for block subscriptions: the (N, C) array, copied out of the message."""
    from seal_sim_pkg.blocks import unpack_block

    return unpack_block(msg)[1].copy()


def stacked(box: list) -> np.ndarray:
    return np.concatenate([a for _, a in box]) if box else np.empty((0, 0))
