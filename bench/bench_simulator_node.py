"""Benchmark of the simulator node streaming across processes (docs/performance.md).

    .venv/bin/python bench/bench_simulator_node.py [--config set2_heavy_contact] [--fidelity live]
        [--rtf 1.0] [--seconds 20]

Baseline, in this process first: the core alone (Simulation.advance in 10 ms chunks,
no ROS) on the same config for the same simulated time -> the core's real-time factor.
Then the simulator node in its own process and this process subscribing to its three
block streams and /diagnostics. Over the measuring window (after the first block):
achieved real-time factor (simulated s per wall s), CPU of the simulator process and of
the subscriber (this process), samples received against samples expected (a gapless
stream), and the node's own reports. The ratio node / core shows what ROS costs.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from seal_sim_pkg.core.params import SealParameters, load_parameter_file, preset_path
from seal_sim_pkg.core.simulation import Simulation


def proc_cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def core_rtf(params: SealParameters, seconds: float) -> float:
    sim = Simulation(params)
    sim.advance(1e-3)
    sim.reset()
    t0 = time.perf_counter()
    t = 0.0
    while t < seconds - 1e-12:
        t += 0.01
        sim.advance(t)
    return seconds / (time.perf_counter() - t0)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="set2_heavy_contact")
    ap.add_argument("--fidelity", default="live")
    ap.add_argument(
        "--rtf",
        type=float,
        default=1.0,
        help="requested real_time_factor (0 = as fast as possible)",
    )
    ap.add_argument("--seconds", type=float, default=20.0, help="wall seconds measured")
    args = ap.parse_args()

    cfg = preset_path(args.config)
    values = load_parameter_file(cfg)
    values["fidelity"] = args.fidelity
    params = SealParameters.from_mapping(values)
    base_s = min(args.seconds, 10.0)
    base = core_rtf(params, base_s)
    print(
        f"config {cfg.stem}, fidelity {args.fidelity}, requested x{args.rtf:g}, "
        f"n = {params.shaft_speed:g} rad/s"
    )
    print(f"baseline (core alone, this process, {base_s:g} s simulated): x{base:.2f} real time")

    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray

    from seal_sim_pkg.interface.contract import BLOCK_TOPICS, TOPIC_DIAGNOSTICS, TOPIC_TILT
    from seal_sim_pkg.ros.qos import block_qos
    from seal_sim_pkg.testing import Listener, NodeProcess, apply_env, block_rows, ros_env

    with tempfile.TemporaryDirectory() as tmp:
        env = ros_env(Path(tmp))
        apply_env(env)
        with Listener("bench_subscriber") as L:
            boxes = {
                topic: L.subscribe(Float64MultiArray, topic, block_qos(), block_rows)
                for topic in BLOCK_TOPICS
            }
            diags = L.subscribe(DiagnosticArray, TOPIC_DIAGNOSTICS, 50)
            ros_args = [
                "--params-file",
                str(cfg),
                "-p",
                f"fidelity:={args.fidelity}",
                "-p",
                f"real_time_factor:={args.rtf}",
            ]
            with NodeProcess("simulator", ros_args, env, Path(tmp) / "sim.log") as node:
                L.wait_for(lambda: len(boxes[TOPIC_TILT]) > 0, timeout=120, what="first block")
                time.sleep(1.0)  # settle
                with L.lock:
                    t_sim0 = boxes[TOPIC_TILT][-1][1][-1, 0]
                w0, c_node0, c_self0 = (
                    time.monotonic(),
                    proc_cpu_s(node.proc.pid),
                    time.process_time(),
                )
                time.sleep(args.seconds)
                with L.lock:
                    t_sim1 = boxes[TOPIC_TILT][-1][1][-1, 0]
                w1, c_node1, c_self1 = (
                    time.monotonic(),
                    proc_cpu_s(node.proc.pid),
                    time.process_time(),
                )
                log = node.log()
            with L.lock:
                data = {k: np.concatenate([a for _, a in v]) for k, v in boxes.items()}
                last_diag = diags[-1][1].status[0] if diags else None
    wall = w1 - w0
    achieved = (t_sim1 - t_sim0) / wall
    print(
        f"node: achieved x{achieved:.3f} real time over {wall:.1f} s wall "
        f"({t_sim1 - t_sim0:.2f} s simulated); "
        f"ratio node/core {achieved / base:.3f}"
    )
    print(
        f"CPU: simulator process {100 * (c_node1 - c_node0) / wall:.1f} % of a core, "
        f"subscriber (this process, 3 block topics) {100 * (c_self1 - c_self0) / wall:.1f} %"
    )
    fs = params.sample_rate
    for k, a in data.items():
        idx = np.rint(a[:, 0] * fs)
        gaps = int(np.count_nonzero(np.diff(idx) != 1))
        expected = int(idx[-1] - idx[0] + 1)
        print(f"  {k}: {a.shape[0]} samples received of {expected} expected, {gaps} gaps")
    if last_diag is not None:
        vals = {kv.key: kv.value for kv in last_diag.values}
        print(
            f"node diagnostics: '{last_diag.message}', "
            f"achieved_real_time_factor {vals.get('achieved_real_time_factor')}, "
            f"blocks {vals.get('blocks_published')}"
        )
    if "cannot keep up" in log:
        print("node log says: cannot keep up")
    return 0


if __name__ == "__main__":
    sys.exit(main())
