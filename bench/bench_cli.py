"""End-to-end speed of `seal-rig simulate`, timed as whole processes.

    .venv/bin/python bench/bench_cli.py [--repeats 3] [--revs 2000] [--baseline-tree DIR]

For set 1 (n = 1000 rad/s) and set 2 (n = 2000 rad/s) at `live` and `reference`, runs
`seal-rig simulate PRESET --set fidelity=F --tau-end T --out DIR --quiet` as a new process for a
3-revolution and a ``--revs``-revolution run, alternating, ``--repeats`` times each; prints the
medians [range] of the wall times and the end-to-end real-time factor

    (rig time of the long run - rig time of the short one) / (wall of the long - wall of the short)

which leaves out what every process pays once (imports, numba's cache loading, the contact table,
the fixed cost of the figures). The short run's wall time is the start-up of a process with warm
caches. From the long run's summary.json: the integration's own real-time factor, and the output
cost = (wall long - wall short) - (integration long - integration short): what writing the summary,
the series and the plots costs more for the long run. ``--no-plots`` rows time the scripted use.

``--baseline-tree DIR`` runs every command from another source tree as well (e.g. the tree before
these changes, from `git archive`), in the same session, for the ratios. Wall-clock speed on this
shared 2-core machine varies run to run: the load average is printed with the figures.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CASES = {"set1": ("set1_light_contact", 1000.0), "set2": ("set2_heavy_contact", 2000.0)}


def simulate(
    tree: Path, preset: str, fidelity: str, revs: float, plots: bool
) -> tuple[float, dict]:
    """Wall time (s) of one `seal-rig simulate` process and its summary."""
    out = Path(tempfile.mkdtemp(prefix="bench_cli_"))
    cmd = [
        sys.executable,
        "-m",
        "seal_sim_pkg.app.cli",
        "simulate",
        preset,
        "--set",
        f"fidelity={fidelity}",
        "--tau-end",
        repr(revs * 2 * math.pi),
        "--out",
        str(out),
        "--quiet",
    ]
    if not plots:
        cmd.append("--no-plots")
    env = dict(os.environ, PYTHONPATH=str(tree))
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=tree)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{r.stderr[-3000:]}")
    summary = json.loads((out / "summary.json").read_text())
    subprocess.run(["rm", "-rf", str(out)], check=False)
    return wall, summary


def med(xs: list[float]) -> str:
    return f"{statistics.median(xs):.2f} [{min(xs):.2f}-{max(xs):.2f}]"


def bench(tree: Path, label: str, args: argparse.Namespace, no_plots: bool = True) -> dict:
    rows = {}
    for key, (preset, n) in CASES.items():
        for fid in ("live", "reference"):
            for plots in (True, False) if fid == "live" and no_plots else (True,):
                short, long_, integ = [], [], []
                for _ in range(args.repeats):
                    ws, ss = simulate(tree, preset, fid, 3, plots)
                    wl, sl = simulate(tree, preset, fid, args.revs, plots)
                    short.append(ws)
                    long_.append(wl)
                    integ.append(sl["wall_time_s"] - ss["wall_time_s"])
                rig = (args.revs - 3) * 2 * math.pi / n
                e2e = [rig / (wl - ws) for wl, ws in zip(long_, short, strict=True)]
                core = [rig / x for x in integ]
                out_cost = [(wl - ws) - x for wl, ws, x in zip(long_, short, integ, strict=True)]
                frac = [c / x for c, x in zip(out_cost, integ, strict=True)]
                name = f"{key} {fid}{'' if plots else ' --no-plots'}"
                rows[name] = statistics.median(e2e)
                print(
                    f"{label:9s} {name:24s} start-up {med(short)} s | {args.revs:g} rev "
                    f"{med(long_)} s | end to end x{med(e2e)} | integration x{med(core)} | "
                    f"output +{med(out_cost)} s = {med([100 * f for f in frac])} % of the "
                    f"integration | load {os.getloadavg()[0]:.2f}",
                    flush=True,
                )
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--revs", type=float, default=2000.0)
    ap.add_argument("--baseline-tree", type=Path, default=None)
    args = ap.parse_args()
    print(f"# {os.cpu_count()} cores, load {os.getloadavg()}; medians [range] of {args.repeats}")
    for tree in (args.baseline_tree, REPO):  # warm the numba caches of both trees
        if tree is not None:
            for preset, _ in CASES.values():
                for fid in ("live", "reference"):
                    simulate(tree, preset, fid, 3, True)
    # the baseline may predate --no-plots
    base = bench(args.baseline_tree, "baseline", args, False) if args.baseline_tree else {}
    now = bench(REPO, "this tree", args)
    for name, rtf in now.items():
        if name in base:
            print(f"ratio {name:24s} end to end x{rtf / base[name]:.2f} over the baseline")
    return 0


if __name__ == "__main__":
    sys.exit(main())
