"""End-to-end speed of `seal-rig simulate`, timed as whole processes.

    .venv/bin/python bench/bench_cli.py [--repeats 3] [--revs 2000] [--baseline-tree DIR]

For set 1 (n = 1000 rad/s) and set 2 (n = 2000 rad/s) at `live` and `reference`, runs
`seal-rig simulate PRESET --set fidelity=F --tau-end T --out DIR --quiet` as a new process for a
3-revolution and a ``--revs``-revolution run, alternating, ``--repeats`` times each; prints the
medians [range] of the wall times and the end-to-end real-time factor

    (rig time of the long run - rig time of the short one) / (wall of the long - wall of the short)

which leaves out what every process pays once (imports, numba's cache loading, the contact table,
the fixed cost of the figures), from wall time and from the processes' CPU time (user + system,
os.wait4): the processes are single-threaded, so on a machine shared with other jobs their CPU
time is what the wall time would be on a free core. The short run's wall time is the start-up of
a process with warm caches. From the long run's summary.json: the integration's own real-time
factor, and the output cost = (wall long - wall short) - (integration long - integration short):
what writing the summary, the series and the plots costs more for the long run. ``--no-plots``
rows time the scripted use.

``--baseline-tree DIR`` runs every command from another source tree as well (e.g. the tree before
these changes, from `git archive`), in the same session, for the ratios. Wall-clock speed on this
shared 2-core machine varies run to run: the load average is printed with the figures.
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
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(__file__))
from timed import timed_run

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
    run = timed_run(cmd, tree)
    summary = json.loads((out / "summary.json").read_text())
    summary["_cpu_s"] = run.cpu_s
    shutil.rmtree(out, ignore_errors=True)
    return run.wall_s, summary


def phases(preset: str, fidelity: str, revs: float) -> dict[str, float]:
    """CPU seconds (time.process_time) of each step of simulate_to_dir, in this process."""
    sys.path.insert(0, str(REPO))
    from seal_sim_pkg.app import cli, plots
    from seal_sim_pkg.core.analysis import summarize
    from seal_sim_pkg.core.params import SealParameters, preset_path
    from seal_sim_pkg.core.simulation import Simulation

    out = Path(tempfile.mkdtemp(prefix="bench_cli_phases_"))
    p = SealParameters.from_file(
        preset_path(preset), {"fidelity": fidelity, "tau_end": revs * 2 * math.pi}
    )
    t = {}
    c0 = time.process_time()
    sim = Simulation(p)
    series = sim.run()
    c1 = time.process_time()
    t["integration"] = c1 - c0
    summary = summarize(series, p, sim.derived, sim.status, sim.wall_time_s)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    c2 = time.process_time()
    t["summary"] = c2 - c1
    cli.write_series(out / "series.npz", series, p)
    c3 = time.process_time()
    t["series"] = c3 - c2
    plots.plot_run(series, p, summary, out)
    for _ in range(64):  # Fig. 6: one more revolution, as simulate_to_dir does
        sim.advance(sim.time + 2 * math.pi / p.shaft_speed / 64)
    plots.plot_pressure_maps(sim.setup, sim.state, out, sim.time)
    c4 = time.process_time()
    t["plots"] = c4 - c3
    subprocess.run(["rm", "-rf", str(out)], check=False)
    return t


def med(xs: list[float]) -> str:
    return f"{statistics.median(xs):.2f} [{min(xs):.2f}-{max(xs):.2f}]"


def bench(tree: Path, label: str, args: argparse.Namespace, no_plots: bool = True) -> dict:
    rows = {}
    for key, (preset, n) in CASES.items():
        for fid in ("live", "reference"):
            for plots in (True, False) if fid == "live" and no_plots else (True,):
                short, long_, integ, cpu_s, cpu_l = [], [], [], [], []
                for _ in range(args.repeats):
                    ws, ss = simulate(tree, preset, fid, 3, plots)
                    wl, sl = simulate(tree, preset, fid, args.revs, plots)
                    short.append(ws)
                    long_.append(wl)
                    cpu_s.append(ss["_cpu_s"])
                    cpu_l.append(sl["_cpu_s"])
                    integ.append(sl["wall_time_s"] - ss["wall_time_s"])
                rig = (args.revs - 3) * 2 * math.pi / n
                e2e = [rig / (wl - ws) for wl, ws in zip(long_, short, strict=True)]
                e2e_cpu = [rig / (cl - cs) for cl, cs in zip(cpu_l, cpu_s, strict=True)]
                core = [rig / x for x in integ]
                out_cost = [(wl - ws) - x for wl, ws, x in zip(long_, short, integ, strict=True)]
                frac = [c / x for c, x in zip(out_cost, integ, strict=True)]
                name = f"{key} {fid}{'' if plots else ' --no-plots'}"
                rows[name] = statistics.median(e2e_cpu)
                print(
                    f"{label:9s} {name:24s} start-up {med(short)} s wall, {med(cpu_s)} s CPU | "
                    f"{args.revs:g} rev {med(long_)} s wall, {med(cpu_l)} s CPU | end to end "
                    f"x{med(e2e)} (wall) x{med(e2e_cpu)} (CPU) | integration x{med(core)} "
                    f"(wall) | output +{med(out_cost)} s wall = {med([100 * f for f in frac])} % "
                    f"of the integration | load {os.getloadavg()[0]:.2f}",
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
    # the output's own cost, in this process (imports done): CPU seconds per step
    phases("set1_light_contact", "live", 3)  # imports, caches
    for key, (preset, _) in CASES.items():
        for fid in ("live", "reference"):
            runs = {
                r: [phases(preset, fid, r) for _ in range(args.repeats)] for r in (3, args.revs)
            }
            for r, ts in runs.items():
                m = {k: statistics.median(t[k] for t in ts) for k in ts[0]}
                out = m["summary"] + m["series"] + m["plots"]
                print(
                    f"phases    {key} {fid:9s} {r:6g} rev: integration {m['integration']:.3f} s, "
                    f"summary {m['summary']:.3f}, series {m['series']:.3f}, plots "
                    f"{m['plots']:.3f} s CPU: output {out:.3f} s = "
                    f"{100 * out / m['integration']:.0f} % of the integration",
                    flush=True,
                )
    # the baseline may predate --no-plots
    base = bench(args.baseline_tree, "baseline", args, False) if args.baseline_tree else {}
    now = bench(REPO, "this tree", args)
    for name, rtf in now.items():
        if name in base:
            print(f"ratio {name:24s} end to end (CPU) x{rtf / base[name]:.2f} over the baseline")
    return 0


if __name__ == "__main__":
    sys.exit(main())
