"""The simulator node's messages against those of another tree's node, byte for byte.

    mkdir /tmp/before && git archive REV | tar -x -C /tmp/before
    .venv/bin/python bench/node_messages_ab.py --before /tmp/before [--blocks 60]

Runs the simulator node of each tree in turn (the other tree's by ``PYTHONPATH``) on set 1 with
instrument noise, channel faults (spikes on a probe, noise on a tilt, a stuck probe), lost blocks
on two streams and a schedule step, flat out, and records the first ``--blocks`` messages of the
block streams, the meter stream and the ground truth; then compares them message by message (the
data's bytes and the channel labels; the truth's message and values). A refactoring of the node
or of the rig below it must not change one byte. The diagnostics (wall-clock figures) are not
compared.
"""

from __future__ import annotations

import argparse
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

# no sys.path entry for this tree: each recording process imports the seal_sim_pkg its
# PYTHONPATH names (the other tree's), or the installed one (this tree's)
FAULTS = (
    "[{type: spikes, channel: probe_1, at: 0.0, amplitude: 1.0e-6, rate_hz: 200.0},"
    " {type: noise, channel: gamma_xi, at: 0.05, duration: 0.2, std: 1.0e-5},"
    " {type: lost_blocks, at: 0.05, duration: 0.3, probability: 0.3, streams: [film, contact]},"
    " {type: stuck, channel: probe_0, at: 0.12, duration: 0.1}]"
)
SCHEDULE = "[{at: 0.2, name: up, set: {shaft_speed: 1100.0, speed_ramp_rate: 5000.0}}]"


def record(out: Path, blocks: int) -> None:
    """In a process of its own: run this interpreter's node, pickle what it sent to ``out``."""
    import yaml
    from diagnostic_msgs.msg import DiagnosticStatus
    from std_msgs.msg import Float64MultiArray

    import seal_sim_pkg
    from seal_sim_pkg.interface.contract import (
        TOPIC_CONTACT,
        TOPIC_FILM,
        TOPIC_METERS,
        TOPIC_TILT,
        TOPIC_TRUTH,
    )
    from seal_sim_pkg.ros.listener import Listener
    from seal_sim_pkg.ros.processes import NodeProcess
    from seal_sim_pkg.ros.qos import block_qos, meter_qos, truth_qos
    from seal_sim_pkg.testing import ROS_ENV_KEYS, release_domain, ros_env

    tmp = Path(tempfile.mkdtemp())
    env = ros_env(tmp)
    env["PYTHONPATH"] = os.environ.get("PYTHONPATH", "")
    for k in ROS_ENV_KEYS:
        os.environ[k] = env[k]
    extra = tmp / "faults.yaml"
    extra.write_text(
        yaml.safe_dump(
            {"/**": {"ros__parameters": {"instrument_faults": FAULTS, "schedule": SCHEDULE}}}
        )
    )
    config = Path(seal_sim_pkg.__file__).resolve().parents[1] / "config" / "set1_light_contact.yaml"
    args = ["--params-file", str(config), "--params-file", str(extra)]
    for p in (
        "wait_for_subscribers:=1",
        "real_time_factor:=0.0",
        "probe_noise_std:=5.0e-8",
        "tilt_noise_std:=1.0e-6",
        "probe_resolution:=1.0e-8",
        "noise_seed:=7",
    ):
        args += ["-p", p]

    def raw(m):
        return m.layout.dim[1].label, bytes(memoryview(m.data).cast("B"))

    def truth(m):
        return m.message, [(kv.key, kv.value) for kv in m.values]

    try:
        with Listener() as L:
            boxes = {
                "tilt": L.subscribe(Float64MultiArray, TOPIC_TILT, block_qos(), raw),
                "film": L.subscribe(Float64MultiArray, TOPIC_FILM, block_qos(), raw),
                "contact": L.subscribe(Float64MultiArray, TOPIC_CONTACT, block_qos(), raw),
                "meters": L.subscribe(Float64MultiArray, TOPIC_METERS, meter_qos(), raw),
                "truth": L.subscribe(DiagnosticStatus, TOPIC_TRUTH, truth_qos(), truth),
            }
            with NodeProcess("simulator", args, env, tmp / "simulator.log"):
                L.wait_for(
                    lambda: len(boxes["tilt"]) >= blocks and len(boxes["truth"]) >= blocks,
                    timeout=600,
                    what=f"{blocks} blocks",
                )
            with L.lock:
                got = {k: [m for _, m in v] for k, v in boxes.items()}
    finally:
        release_domain(int(env["ROS_DOMAIN_ID"]))
    out.write_bytes(pickle.dumps((seal_sim_pkg.__file__, got)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, help="the other tree's root")
    ap.add_argument("--blocks", type=int, default=60)
    ap.add_argument("--record", type=Path, help=argparse.SUPPRESS)  # the child's part
    args = ap.parse_args()
    if args.record:
        record(args.record, args.blocks)
        return 0
    if args.before is None:
        ap.error("--before DIR is required")
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in (("before", str(args.before.resolve())), ("this", "")):
            out = Path(tmp) / f"{name}.pkl"
            env = dict(os.environ, PYTHONPATH=path)
            cmd = [sys.executable, __file__, "--record", str(out), "--blocks", str(args.blocks)]
            subprocess.run(cmd, env=env, check=True, timeout=900)
            runs[name] = pickle.loads(out.read_bytes())
    print(f"before: {runs['before'][0]}\nthis:   {runs['this'][0]}")
    a, b = runs["before"][1], runs["this"][1]
    same_all = True
    for kind in a:
        n = min(len(a[kind]), len(b[kind]))
        same = sum(a[kind][i] == b[kind][i] for i in range(n))
        same_all &= same == n
        print(f"{kind:8s} {n:4d} messages compared, {same:4d} identical")
    print("identical" if same_all else "DIFFERENT")
    return 0 if same_all else 1


if __name__ == "__main__":
    sys.exit(main())
