"""Start-up of a sweep on an embedded LocalCluster, warm caches (docs/performance.md).

Every repeat is a new process (as ``seal-rig sweep`` is) that runs a sweep of ``--workers``
tiny cases (set 1, ``live``, tau_end 30 rad: about 10 ms each) on ``--workers`` workers and
prints the engine's start-up (``SweepReport.startup_s``: spec, cluster, every worker warmed up),
the whole sweep, the process's wall time from its start, and the CPU time of the sweep's
process and of its workers (``RUSAGE_CHILDREN``: the workers are its children, reaped by their
nannies). ``--baseline-tree DIR`` runs the same
from another source tree (e.g. ``git archive`` of the tree before a change), alternating with
this one, for the ratio in the same conditions. The load average is printed beside.

    .venv/bin/python bench/bench_sweep_startup.py [--workers 2] [--repeats 5]
        [--baseline-tree DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CHILD = """
import io, json, resource, sys, tempfile, time
from pathlib import Path
t0 = time.perf_counter()
from seal_sim_pkg.app.sweep import parse_spec, run_sweep
n = int(sys.argv[1])
spec = parse_spec({"base": "set1_light_contact", "tau_end": 30.0, "fidelity": "live",
                   "axes": {"rotor_runout": [1.0e-3 + 1.0e-4 * k for k in range(n)]}})
with tempfile.TemporaryDirectory() as tmp:
    rep = run_sweep(spec, Path(tmp) / "sweep", workers=n, stream=io.StringIO())
me = resource.getrusage(resource.RUSAGE_SELF)
kids = resource.getrusage(resource.RUSAGE_CHILDREN)  # the workers, reaped by their nanny here
print(json.dumps({"startup": rep.startup_s, "sweep": rep.wall_time_s,
                  "in_process": time.perf_counter() - t0, "ran": rep.ran,
                  "cpu_sweep": me.ru_utime + me.ru_stime,
                  "cpu_workers": kids.ru_utime + kids.ru_stime}))
"""


def once(tree: Path, workers: int) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(workers)],
        env=env,
        cwd=tree,
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    row: dict[str, float] = json.loads(out.stdout.strip().splitlines()[-1])
    row["process"] = time.perf_counter() - t0
    assert row["ran"] == workers
    return row


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--baseline-tree", type=Path, default=None)
    args = ap.parse_args()
    trees = {"this tree": REPO}
    if args.baseline_tree is not None:
        trees = {"baseline": args.baseline_tree.resolve(), **trees}
    print(f"sweep start-up, {args.workers} worker(s), warm caches; load average {load()}")
    for tree in trees.values():
        once(tree, args.workers)  # caches (numba's, the OS's) warm
    rows: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
    for _ in range(args.repeats):
        for name, tree in trees.items():
            rows[name].append(once(tree, args.workers))
    print(f"medians [range] of {args.repeats}; load average {load()}")
    for name, rs in rows.items():
        parts = []
        for key, label in (
            ("startup", "start-up"),
            ("sweep", "whole sweep"),
            ("process", "process wall"),
            ("cpu_sweep", "CPU of the sweep's process"),
            ("cpu_workers", "CPU of the workers"),
        ):
            v = [r[key] for r in rs]
            parts.append(f"{label} {statistics.median(v):.2f} [{min(v):.2f}-{max(v):.2f}] s")
        print(f"  {name}: " + ", ".join(parts))
    if "baseline" in rows:
        b = statistics.median(r["startup"] for r in rows["baseline"])
        t = statistics.median(r["startup"] for r in rows["this tree"])
        print(f"  start-up this tree / baseline: {t / b:.2f}")


if __name__ == "__main__":
    main()
