"""Start-up of `seal-rig simulate`: the 3-revolution run with its figures, warm caches.

    .venv/bin/python bench/bench_startup.py [--repeats 7] [--baseline-tree DIR] [--no-plots]
        [--preset set1_light_contact]

Every repeat runs ``seal-rig simulate PRESET --tau-end 6*pi --out DIR --quiet`` as a new
process (``python -m seal_sim_pkg.app.cli``), alternating with the same command from
``--baseline-tree`` (e.g. ``git archive`` of the tree before a change) when given, so both see
the same load. Prints the medians [range] of the wall time and of the CPU time (user + system of
the process and its figure workers, ``os.wait4``), the ratio to the baseline, and the load
average before and after. Caches are warmed by one unmeasured run of each tree first. The
machine is shared: the wall time counts only when the load average is below the core count.

``--phases`` times instead, in new processes of each tree, the CPU of the main process's phases up
to the end of the run (numpy, numba's import, the kernels' import, their load from numba's
cache with the 3 revolutions): what lies on the path before any figure can be drawn.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, os.path.dirname(__file__))
from timed import load, timed_run

REPO = Path(__file__).resolve().parents[1]

PHASES = """
import json, math, time
c0 = time.process_time()
marks = {}
import numpy
marks["numpy"] = time.process_time()
import numba
marks["numba import"] = time.process_time()
from seal_sim_pkg.core.params import SealParameters
from seal_sim_pkg.core.simulation import Simulation
marks["seal_sim_pkg imports"] = time.process_time()
p = SealParameters.from_file("config/set1_light_contact.yaml", {"tau_end": 6 * math.pi})
Simulation(p).run()
marks["kernels' cache load + run"] = time.process_time()
out, prev = {}, c0
for k, v in marks.items():
    out[k], prev = v - prev, v
out["total"] = prev - c0
print(json.dumps(out))
"""


def phases(tree: Path) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    r = subprocess.run(
        [sys.executable, "-c", PHASES], env=env, cwd=tree, capture_output=True, text=True
    )
    if r.returncode != 0:
        raise SystemExit(r.stderr[-3000:])
    out: dict[str, float] = json.loads(r.stdout.strip().splitlines()[-1])
    return out


def once(tree: Path, preset: str, plots: bool) -> tuple[float, float]:
    """Wall and CPU time (s) of one `seal-rig simulate` process."""
    out = Path(tempfile.mkdtemp(prefix="bench_startup_"))
    cmd = [
        sys.executable,
        "-m",
        "seal_sim_pkg.app.cli",
        "simulate",
        preset,
        "--tau-end",
        repr(3 * 2 * math.pi),
        "--out",
        str(out),
        "--quiet",
    ]
    if not plots:
        cmd.append("--no-plots")
    run = timed_run(cmd, tree)
    if plots and len(list(out.glob("*.png"))) < 6:
        raise SystemExit(f"{tree}: fewer than 6 figures in {out}")
    shutil.rmtree(out, ignore_errors=True)
    return run.wall_s, run.cpu_s


def print_phases(trees: dict[str, Path], repeats: int) -> None:
    for tree in trees.values():
        phases(tree)  # warm
    got: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
    for _ in range(repeats):
        for name, tree in trees.items():
            got[name].append(phases(tree))
    print(f"main process CPU by phase, medians of {repeats}; load average {load()}")
    for name, rs in got.items():
        cells = ", ".join(f"{k} {statistics.median(r[k] for r in rs):.3f}" for k in rs[0])
        print(f"  {name}: {cells} s")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--baseline-tree", type=Path, default=None)
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--preset", default="set1_light_contact")
    ap.add_argument("--phases", action="store_true")
    args = ap.parse_args()
    trees = {"this tree": REPO}
    if args.baseline_tree is not None:
        trees = {"baseline": args.baseline_tree.resolve(), **trees}
    plots = not args.no_plots
    if args.phases:
        print_phases(trees, args.repeats)
        return
    print(
        f"seal-rig simulate {args.preset}, 3 revolutions, "
        f"{'with figures' if plots else '--no-plots'}; load average {load()}"
    )
    for tree in trees.values():
        once(tree, args.preset, plots)  # warm: numba's cache, the OS's file cache
    rows: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
    for _ in range(args.repeats):
        for name, tree in trees.items():
            rows[name].append(once(tree, args.preset, plots))
    print(f"medians [range] of {args.repeats}; load average {load()}")
    med = {}
    for name, rs in rows.items():
        wall = [r[0] for r in rs]
        cpu = [r[1] for r in rs]
        med[name] = (statistics.median(wall), statistics.median(cpu))
        print(
            f"  {name}: wall {med[name][0]:.2f} [{min(wall):.2f}-{max(wall):.2f}] s, "
            f"CPU {med[name][1]:.2f} [{min(cpu):.2f}-{max(cpu):.2f}] s"
        )
    if "baseline" in med:
        b, t = med["baseline"], med["this tree"]
        print(f"  this tree / baseline: wall {t[0] / b[0]:.2f}, CPU {t[1] / b[1]:.2f}")


if __name__ == "__main__":
    main()
