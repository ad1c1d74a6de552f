"""The nodes' executables (``simulator``, ``monitor``, ``recorder``; setup.py console scripts).

Each takes the stop signals first (:mod:`.shutdown`), then imports its node's module, so a
Ctrl-C even while numpy, rclpy or the monitor's scipy load is an orderly stop, never a
``KeyboardInterrupt`` traceback. The monitor's module is named, not imported, here: this layer
starts it without depending on it. Nothing here imports numpy (whose BLAS starts threads):
threads started before :func:`.shutdown.install` would take the signals themselves.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import os
import sys

from ..interface.contract import NODE_MONITOR, NODE_RECORDER, NODE_SIMULATOR
from . import shutdown

__all__ = ["NODE_MODULES", "monitor", "recorder", "simulator"]

#: executable -> the module whose ``main()`` runs the node
NODE_MODULES = {
    NODE_SIMULATOR: "seal_sim_pkg.ros.simulator_node",
    NODE_MONITOR: "seal_monitor_pkg.ros.monitor_node",
    NODE_RECORDER: "seal_sim_pkg.ros.recorder_node",
}


def _run(name: str) -> None:
    shutdown.install(name)
    main = importlib.import_module(NODE_MODULES[name]).main
    code = main()
    # The node is shut down (context, DDS participant, bag closed, logs flushed by rclpy): the
    # interpreter's teardown of numpy, numba, scipy and rclpy modules has nothing left to do
    # for it, and took 1.2-1.4 s here on a loaded machine, most of a stop's time (within the
    # 5 s ros2 launch allows before its SIGTERM). So the process ends now, its streams flushed.
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    os._exit(code)


def simulator() -> None:
    """``simulator``: the seal test bench (:mod:`seal_sim_pkg.ros.simulator_node`)."""
    _run(NODE_SIMULATOR)


def monitor() -> None:
    """``monitor``: contact alarms (:mod:`seal_monitor_pkg.ros.monitor_node`)."""
    _run(NODE_MONITOR)


def recorder() -> None:
    """``recorder``: rosbag2 MCAP recording (:mod:`seal_sim_pkg.ros.recorder_node`)."""
    _run(NODE_RECORDER)


if __name__ == "__main__":  # python -m seal_sim_pkg.ros.entry NODE [--ros-args ...]
    if len(sys.argv) < 2 or sys.argv[1] not in NODE_MODULES:
        sys.exit(f"usage: python -m seal_sim_pkg.ros.entry {{{','.join(NODE_MODULES)}}} [ARGS]")
    _run(sys.argv.pop(1))
