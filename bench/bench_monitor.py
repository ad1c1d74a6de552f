"""Benchmark of the monitor (and recorder) keeping up with the simulator (docs/performance.md).

    .venv/bin/python bench/bench_monitor.py [--config set2_heavy_contact] [--rtf 1.0] \
        [--seconds 20] [--repeats 3]

Simulator, monitor and recorder in their own processes, this process listening to the
block streams and seal/contact_alarm. Reports, over the measuring window: CPU of each
process (/proc), the monitor's own busy fraction, how far the monitor's data time lags
the stream (headroom). Latency from block to alarm: once the stream is steady, the
shaft is ramped (1000 rad/s^2) to 1500 rad/s, where the seal loses its film; latency =
arrival of the first ERROR on seal/contact_alarm minus the arrival of the last of the
three blocks of the frame it was raised on (both seen by this process: DDS transit to
the monitor, its analysis and the transit back). Baseline in the same run: the
simulator alone (its CPU with no consumer but this listener).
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

from seal_sim_pkg.core.params import SealParameters, config_dir, preset_path


def proc_cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def one_run(
    cfg: Path,
    p: SealParameters,
    rtf: float,
    seconds: float,
    with_consumers: bool,
    ramp_to: float = 1500.0,
) -> dict:
    from diagnostic_msgs.msg import DiagnosticStatus
    from std_msgs.msg import Float64MultiArray

    from seal_sim_pkg.interface.blocks import unpack_block
    from seal_sim_pkg.interface.contract import TOPIC_ALARM, TOPIC_CONTACT, TOPIC_FILM, TOPIC_TILT
    from seal_sim_pkg.ros.qos import alarm_subscriber_qos, block_qos
    from seal_sim_pkg.testing import Listener, NodeProcess, apply_env, ros_env

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        env = ros_env(tmp)
        apply_env(env)
        qos = alarm_subscriber_qos()
        with Listener("bench_monitor") as L:
            tilt = L.subscribe(
                Float64MultiArray, TOPIC_TILT, block_qos(), lambda m: unpack_block(m)[1][-1, 0]
            )
            film = L.subscribe(
                Float64MultiArray, TOPIC_FILM, block_qos(), lambda m: unpack_block(m)[1][-1, 0]
            )
            cont = L.subscribe(
                Float64MultiArray, TOPIC_CONTACT, block_qos(), lambda m: unpack_block(m)[1][-1, 0]
            )
            alarms = L.subscribe(
                DiagnosticStatus,
                TOPIC_ALARM,
                qos,
                lambda m: (
                    m.level[0] if isinstance(m.level, bytes) else m.level,
                    {kv.key: kv.value for kv in m.values},
                ),
            )
            procs = []
            n_wait = 2 if with_consumers else 0
            if with_consumers:
                procs.append(
                    NodeProcess(
                        "recorder", ["-p", f"bag_path:={tmp / 'bag'}"], env, tmp / "rec.log"
                    )
                )
                procs.append(
                    NodeProcess(
                        "monitor",
                        [
                            "--params-file",
                            str(config_dir() / "monitor.yaml"),
                            "-p",
                            f"surface_sigma:={p.surface_sigma!r}",
                        ],
                        env,
                        tmp / "mon.log",
                    )
                )
            procs.append(
                NodeProcess(
                    "simulator",
                    [
                        "--params-file",
                        str(cfg),
                        "-p",
                        f"real_time_factor:={rtf}",
                        "-p",
                        f"wait_for_subscribers:={n_wait}",
                    ],
                    env,
                    tmp / "sim.log",
                )
            )
            for pr in procs:
                pr.__enter__()
            try:
                if with_consumers:
                    L.wait_for(lambda: len(alarms) > 0, timeout=60, what="monitor status")
                L.wait_for(lambda: len(tilt) > 0, timeout=120, what="first block")
                time.sleep(1.0)
                w0 = time.monotonic()
                c0 = {pr.name: proc_cpu_s(pr.proc.pid) for pr in procs}
                # the same ramp with and without consumers, so that the simulator's work is the same
                time.sleep(min(3.0, seconds / 3))
                if ramp_to:
                    res = L.set_parameters("simulator", speed_ramp_rate=1000.0, shaft_speed=ramp_to)
                    assert all(r.successful for r in res), [r.reason for r in res]
                time.sleep(seconds - min(3.0, seconds / 3))
                w1 = time.monotonic()
                c1 = {pr.name: proc_cpu_s(pr.proc.pid) for pr in procs}
                with L.lock:
                    t_stream = tilt[-1][1]
                    last_alarm = alarms[-1][1][1] if alarms else {}
                    arrivals = [(w, t) for w, t in tilt]
                    block_arrivals = {}
                    for box in (tilt, film, cont):
                        for w, t in box:
                            block_arrivals[round(t, 9)] = max(
                                block_arrivals.get(round(t, 9), 0.0), w
                            )
                    al = [(w, a) for w, a in alarms]
            finally:
                for pr in reversed(procs):
                    pr.__exit__(None, None, None)
    out = {"cpu": {k: 100 * (c1[k] - c0[k]) / (w1 - w0) for k in c0}, "stream_t": t_stream}
    if with_consumers:
        # lag: at the arrival of each status, the stream's latest t seen here minus the
        # monitor's data time
        lags = []
        for w_a, a in al[-10:]:
            seen = [t for w, t in arrivals if w <= w_a]
            if seen:
                lags.append(seen[-1] - float(a[1].get("data_time_s", "nan")))
        out["monitor_lag_s"] = max(lags) if lags else float("nan")
        out["busy"] = float(last_alarm.get("processing_busy_fraction", "nan"))
        err = next(((w, a) for w, a in al if a[0] == 2), None)
        if err is not None:
            t_frame = float(err[1][1]["data_time_s"])  # printed with 6 decimals
            near = [t for t in block_arrivals if abs(t - t_frame) < 2e-6]
            if near:
                out["latency_ms"] = 1e3 * (err[0] - block_arrivals[near[0]])
            out["error_at_s"] = t_frame
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="set1_no_contact")
    ap.add_argument("--rtf", type=float, default=1.0)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument(
        "--no-ramp", dest="ramp", action="store_false", help="no speed ramp (no latency figure)"
    )
    args = ap.parse_args()
    cfg = preset_path(args.config)
    p = SealParameters.from_file(cfg)
    ramp_to = 1500.0 if args.ramp else 0.0
    base = one_run(cfg, p, args.rtf, args.seconds, with_consumers=False, ramp_to=ramp_to)
    print(f"{cfg.stem}, requested x{args.rtf:g}")
    print(
        "baseline (simulator + this listener only): "
        f"simulator {base['cpu']['simulator']:.1f} % of a core"
    )
    lat = []
    for i in range(args.repeats):
        r = one_run(cfg, p, args.rtf, args.seconds, with_consumers=True, ramp_to=ramp_to)
        cpu = ", ".join(f"{k} {v:.1f} %" for k, v in r["cpu"].items())
        print(
            f"run {i + 1}: CPU {cpu}; monitor busy {100 * r['busy']:.1f} %; "
            "monitor data time lags the stream by "
            f"{r['monitor_lag_s']:.3f} s at most (last 10 statuses); "
            f"block -> ERROR latency {r.get('latency_ms', float('nan')):.1f} ms "
            f"(ERROR at t = {r.get('error_at_s', float('nan')):.3f} s)"
        )
        if "latency_ms" in r:
            lat.append(r["latency_ms"])
        print(
            "  simulator CPU with consumers / baseline: "
            f"{r['cpu']['simulator'] / base['cpu']['simulator']:.2f}"
        )
    if lat:
        print(
            f"latency block -> ERROR over {len(lat)} runs: "
            f"median {np.median(lat):.1f} ms, max {max(lat):.1f} ms"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
