"""Sweep engine scaling and overhead (docs/performance.md, "Design sweeps").

The same 16-case spec (set 1, n = 1000 rad/s, run-out 1.0-2.5 mrad, about 5 s of wall each on one
core) run four ways: one after another in this process without Dask (the pure cost); two plain
processes without Dask, 8 cases each, at once (what the machine's two cores give two independent
jobs: the ceiling for any engine); then ``run_sweep`` on a LocalCluster of 1 and of 2 workers.
Prints the wall times, the speed-up, the engine's start-up and its per-case overhead; the load
average after each part.

    .venv/bin/python bench/bench_sweep.py [--tau-end 60000] [--cases 16] [--parts serial,1,2]
"""

from __future__ import annotations

import argparse
import io
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from seal_sim_pkg.app.runs import summary_of_run
from seal_sim_pkg.app.sweep import parse_spec, read_records, run_sweep, warm_up
from seal_sim_pkg.core.params import SealParameters


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tau-end", type=float, default=60000.0)
    ap.add_argument("--cases", type=int, default=16)
    ap.add_argument("--parts", default="serial,pair,1,2")
    ap.add_argument("--half", default=None, help=argparse.SUPPRESS)  # a process of the pair
    args = ap.parse_args()
    spec = parse_spec(
        {
            "base": "set1_light_contact",
            "tau_end": args.tau_end,
            "axes": {"rotor_runout": {"start": 1.0e-3, "stop": 2.5e-3, "num": args.cases}},
        }
    )
    cases = spec.cases()
    if args.half is not None:  # one process of the pair: every other case
        for c in cases[int(args.half) :: 2]:
            summary_of_run(SealParameters.from_mapping(c.values))
        return
    print(f"{len(cases)} cases, set 1, tau_end {args.tau_end:g} rad; load average {load()}")
    warm_up(cases[0].values)
    results = {}
    if "serial" in args.parts:
        t0 = time.perf_counter()
        sim_s = 0.0
        for c in cases:
            s, _, _ = summary_of_run(SealParameters.from_mapping(c.values))
            sim_s += s["wall_time_s"]
        wall = time.perf_counter() - t0
        results["serial"] = wall
        print(
            f"serial, no Dask: {wall:.1f} s ({wall / len(cases):.2f} s per case, of which "
            f"integration {sim_s / len(cases):.2f} s); load average {load()}"
        )
    if "pair" in args.parts:
        cmd = [sys.executable, __file__, "--tau-end", str(args.tau_end), "--cases", str(args.cases)]
        t0 = time.perf_counter()
        procs = [subprocess.Popen([*cmd, "--half", str(k)]) for k in (0, 1)]
        for p in procs:
            p.wait()
        wall = time.perf_counter() - t0
        results["pair"] = wall
        print(f"two plain processes, no Dask: {wall:.1f} s; load average {load()}")
        if "serial" in results:
            print(f"  the machine's ceiling for 2 jobs: {results['serial'] / wall:.2f}x serial")
    for part in args.parts.split(","):
        if part in ("serial", "pair"):
            continue
        n = int(part)
        with tempfile.TemporaryDirectory() as tmp:
            rep = run_sweep(spec, Path(tmp) / "sweep", workers=n, stream=io.StringIO())
            t = read_records(Path(tmp) / "sweep")
            case_wall = sum(t.column("case_wall_time_s").to_pylist())
            integ = sum(t.column("wall_time_s").to_pylist())
        run_wall = rep.wall_time_s - rep.startup_s
        per_case = run_wall * n / len(cases)
        overhead = per_case - case_wall / len(cases)
        results[part] = rep.wall_time_s
        print(
            f"{n} worker(s): {rep.wall_time_s:.1f} s in all = start-up {rep.startup_s:.1f} s "
            f"(cluster, warm-up) + cases {run_wall:.1f} s; per case {per_case:.3f} s of a worker, "
            f"in the worker {case_wall / len(cases):.3f} s "
            f"(integration {integ / len(cases):.3f} s); "
            f"engine overhead per case {overhead * 1e3:.0f} ms "
            f"({100 * overhead / (case_wall / len(cases)):.1f} %); workers busy "
            f"{100 * case_wall / (run_wall * n):.1f} % of the time; load average {load()}"
        )
        results[f"{part}_cases"] = run_wall
    if "1" in results and "2" in results:
        print(
            f"speed-up 2 vs 1 workers: {results['1'] / results['2']:.2f} in all, "
            f"{results['1_cases'] / results['2_cases']:.2f} over the cases alone"
        )


if __name__ == "__main__":
    main()
