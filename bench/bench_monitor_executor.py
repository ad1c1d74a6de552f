"""What the monitor node's executor costs per message: rclpy's two executors, raw or messages.

    .venv/bin/python bench/bench_monitor_executor.py [--config set2_heavy_contact] \
        [--seconds 10] [--repeats 3]

The simulator streams at x1 in its own process; this process runs the monitor node
(:class:`~seal_monitor_pkg.ros.monitor_node.MonitorNode`) on a context of its own, spun on
rclpy's ``SingleThreadedExecutor`` with the blocks taken as messages (``unpack_block``: the
node as it was, the baseline) or on the ``EventsExecutor`` with the blocks taken as their CDR
bytes (``read_block``: the node as it is), the two alternated in each repeat. Printed per
message received: this process's CPU time (all its threads, so rclpy's and DDS's too) over the
measuring window, the part the node's analysis took (``SealAnalyser.feed``, CPU time of the
thread the callbacks run in), and what is left:
the executor, the DDS reader and taking the message. Ratios against the baseline of the same
repeat.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def one_run(cfg: Path, mode: str, seconds: float) -> dict[str, float]:
    """One measuring window of the node in ``mode`` (``default+messages`` or ``events+raw``)."""
    import rclpy

    from seal_monitor_pkg.ros import monitor_node
    from seal_sim_pkg.core.params import config_dir
    from seal_sim_pkg.interface.blocks import unpack_block
    from seal_sim_pkg.testing import apply_env, release_domain, ros_env

    with tempfile.TemporaryDirectory() as tmp:
        env = ros_env(Path(tmp))
        apply_env(env)
        ctx = rclpy.Context()
        args = ["bench", "--ros-args", "--params-file", str(config_dir() / "monitor.yaml")]
        rclpy.init(context=ctx, args=[*args, "--params-file", str(cfg)])
        real_read, real_sub = monitor_node.read_block, monitor_node.MonitorNode.create_subscription
        if mode == "default+messages":  # the node as it was: messages, unpack_block

            def create_subscription(self, msg_type, topic, callback, qos, **kw):  # type: ignore[no-untyped-def]
                kw.pop("raw", None)
                return real_sub(self, msg_type, topic, callback, qos, **kw)

            monitor_node.MonitorNode.create_subscription = create_subscription  # type: ignore[method-assign]
            monitor_node.read_block = unpack_block  # type: ignore[assignment]
        try:
            return _measure(ctx, env, cfg, mode, seconds, Path(tmp))
        finally:  # the node as it is again
            monitor_node.read_block = real_read
            monitor_node.MonitorNode.create_subscription = real_sub  # type: ignore[method-assign]
            rclpy.try_shutdown(context=ctx)
            release_domain(int(env["ROS_DOMAIN_ID"]))


def _measure(ctx, env, cfg, mode, seconds, tmp):  # type: ignore[no-untyped-def]
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor

    from seal_monitor_pkg.ros import monitor_node
    from seal_sim_pkg.testing import NodeProcess

    node = monitor_node.MonitorNode(context=ctx)
    ex = (
        SingleThreadedExecutor(context=ctx)
        if mode == "default+messages"
        else EventsExecutor(context=ctx)
    )
    ex.add_node(node)
    feed = node.analyser.feed
    analysis_cpu = [0.0]

    def timed_feed(*args, **kw):  # type: ignore[no-untyped-def]
        c = time.thread_time()  # the callbacks run in this thread, on either executor
        try:
            return feed(*args, **kw)
        finally:
            analysis_cpu[0] += time.thread_time() - c

    node.analyser.feed = timed_feed

    def counts() -> tuple[int, float, float, float]:
        """Messages received, analysis CPU, process CPU, wall time: now."""
        return node.blocks_received, analysis_cpu[0], time.process_time(), time.monotonic()

    sim_args = ["--params-file", str(cfg), "-p", "real_time_factor:=1.0"]
    sim = NodeProcess(
        "simulator", [*sim_args, "-p", "wait_for_subscribers:=1"], env, tmp / "sim.log"
    )
    try:
        with sim:
            end = time.monotonic() + 120
            while node.blocks_received < 30 and time.monotonic() < end:
                ex.spin_once(timeout_sec=0.1)
            n0, b0, c0, w0 = counts()
            while time.monotonic() < w0 + seconds:
                ex.spin_once(timeout_sec=0.1)
            n1, b1, c1, w1 = counts()
    finally:
        ex.shutdown()
        node.destroy_node()
    n = max(n1 - n0, 1)
    return {
        "messages_per_s": n / (w1 - w0),
        "cpu_us": 1e6 * (c1 - c0) / n,
        "analysis_us": 1e6 * (b1 - b0) / n,
        "rest_us": 1e6 * ((c1 - c0) - (b1 - b0)) / n,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="set2_heavy_contact")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    from seal_sim_pkg.core.params import preset_path

    cfg = preset_path(a.config)
    modes = ("default+messages", "events+raw")
    got: dict[str, list[dict[str, float]]] = {m: [] for m in modes}
    for i in range(a.repeats):
        for m in modes:
            r = one_run(cfg, m, a.seconds)
            got[m].append(r)
            print(
                f"repeat {i + 1} {m:17s}: {r['messages_per_s']:.0f} messages/s; per message "
                f"CPU {r['cpu_us']:.0f} us = analysis {r['analysis_us']:.0f} us + executor, "
                f"DDS and taking {r['rest_us']:.0f} us",
                flush=True,
            )
    base = statistics.median(r["rest_us"] for r in got[modes[0]])
    new = statistics.median(r["rest_us"] for r in got[modes[1]])
    tot0 = statistics.median(r["cpu_us"] for r in got[modes[0]])
    tot1 = statistics.median(r["cpu_us"] for r in got[modes[1]])
    print(
        f"medians: outside the analysis {base:.0f} -> {new:.0f} us a message ({new / base:.2f}); "
        f"all {tot0:.0f} -> {tot1:.0f} us ({tot1 / tot0:.2f})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
