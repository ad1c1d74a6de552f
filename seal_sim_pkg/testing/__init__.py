"""Harness for integration tests, ours and users', that start the rig's real nodes as processes.

Users testing their alarm consumers against the simulator::

    from seal_sim_pkg.testing import Listener, NodeProcess, ros_env
    env = ros_env(tmp_dir)                       # private domain, localhost only
    sim_args = ["--params-file", cfg]
    with Listener() as L, NodeProcess("simulator", sim_args, env, tmp_dir / "sim.log"):
        ...

* :func:`ros_env`: its own ROS_DOMAIN_ID per test or run, localhost-only discovery, UDP
  transport, logs in a temp dir; :func:`apply_env` makes this process use it;
* :class:`NodeProcess` starts an executable of this package as a process and always stops
  it (SIGINT, then SIGKILL): CI never hangs on a stray node;
* :class:`Listener` is an in-process rclpy node on a private context, spun in a thread,
  that records messages (:func:`block_rows`, :func:`stacked` for blocks) and calls services.
"""

from __future__ import annotations

from ..ros.listener import Listener, block_rows, stacked
from ..ros.processes import (
    BIN,
    ROS_ENV_KEYS,
    DomainLock,
    NodeProcess,
    apply_env,
    claim_domain,
    node_command,
    release_domain,
    ros_env,
)

__all__ = [
    "BIN",
    "ROS_ENV_KEYS",
    "DomainLock",
    "Listener",
    "NodeProcess",
    "apply_env",
    "block_rows",
    "claim_domain",
    "node_command",
    "release_domain",
    "ros_env",
    "stacked",
]
