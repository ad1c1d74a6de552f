"""The rig's nodes as processes on a private ROS domain (``seal-rig run``, tests, benchmarks).

* :func:`ros_env`: an environment with its own ROS_DOMAIN_ID (no crosstalk with other
  tests or runs), localhost-only discovery, UDP transport (no shared-memory leftovers)
  and logs in a given folder;
* :class:`NodeProcess` starts an executable of this package as a process and always
  stops it (SIGINT, then SIGKILL): nothing ever hangs on a stray node.

No rclpy here: the processes bring their own. :mod:`seal_sim_pkg.ros.listener` is the
in-process side; :mod:`seal_sim_pkg.testing` puts both together for users' tests.
"""

from __future__ import annotations

import itertools
import os
import random
import signal
import subprocess
import sys
from pathlib import Path
from types import TracebackType

from ..interface.contract import NODE_MONITOR, NODE_RECORDER, NODE_SIMULATOR

__all__ = ["BIN", "ROS_ENV_KEYS", "NodeProcess", "apply_env", "node_command", "ros_env"]

#: folder of the running interpreter (a venv's console scripts live here)
BIN = Path(sys.executable).parent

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
ROS_ENV_KEYS = (
    "ROS_DOMAIN_ID",
    "ROS_AUTOMATIC_DISCOVERY_RANGE",
    "FASTDDS_BUILTIN_TRANSPORTS",
    "ROS_LOG_DIR",
    "HOME",
)


def apply_env(env: dict[str, str]) -> None:
    """Make this process use ``env``'s ROS settings (before creating a context)."""
    for k in ROS_ENV_KEYS:
        os.environ[k] = env[k]


#: console script -> module, for installs where the scripts are not next to the interpreter
NODE_MODULES = {
    NODE_SIMULATOR: "seal_sim_pkg.ros.simulator_node",
    NODE_MONITOR: "seal_monitor_pkg.ros.monitor_node",
    NODE_RECORDER: "seal_sim_pkg.ros.recorder_node",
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

    def __init__(
        self,
        exe: str,
        ros_args: list[str],
        env: dict[str, str],
        log_path: Path,
        extra_args: tuple[str, ...] | list[str] = (),
    ) -> None:
        self.name = exe
        self.cmd = [*node_command(exe), *extra_args, "--ros-args", *ros_args]
        self.env = env
        self.log_path = log_path
        self.proc: subprocess.Popen | None = None

    def __enter__(self) -> NodeProcess:
        self._log = open(self.log_path, "wb")
        # own session: a Ctrl-C at the terminal reaches only the parent, which stops the nodes
        # in order
        self.proc = subprocess.Popen(
            self.cmd,
            env=self.env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        return self

    def stop(self, sig: int = signal.SIGINT, timeout: float = 15.0) -> int:
        """Send ``sig`` and wait for the exit (SIGKILL after ``timeout`` s); returns the exit code.

        A process that was never started counts as exit code 0.
        """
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

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
        self._log.close()

    def log(self) -> str:
        """The node's output so far (stdout and stderr), or "" when there is no log file."""
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def alive(self) -> bool:
        """Whether the process was started and has not exited yet."""
        return self.proc is not None and self.proc.poll() is None
