"""The seal dynamics core of this tree against the core of another tree, in one process.

    mkdir /tmp/before && git archive REV | tar -x -C /tmp/before    # the tree to compare with
    .venv/bin/python bench/bench_core_ab.py --before /tmp/before [--repeats 8] [--revs 500]

The other tree's ``seal_sim_pkg`` is copied (with its ``config``) under the name
``seal_sim_before`` into a temporary folder and imported beside this tree's: both cores run in
this process, set 1 and set 2 at both fidelity levels, ``--revs`` revolutions in 10 ms chunks
(as the simulator node advances), the two trees alternated within each repeat, their order
swapped every other repeat, so that the load of a shared machine weighs on both alike. Prints
the real-time factor of CPU time of each (median), their ratio (median, and the range of the
repeat-by-repeat ratios) and the steps, which must be equal: a refactoring of the kernels or of
their callers must not change the steps, and should not change the speed. Compilation is
excluded (each tree compiles or loads its own numba cache first; the copy of the other tree
compiles afresh, about 30 s of CPU).
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

CASES = ("set1_light_contact", "set2_heavy_contact")


def _load(tree: Path, where: Path):
    """(Simulation, SealParameters, preset_path) of the tree at ``tree`` as seal_sim_before."""
    shutil.copytree(tree / "seal_sim_pkg", where / "seal_sim_before")
    shutil.copytree(tree / "config", where / "config")
    sys.path.insert(0, str(where))
    sim = importlib.import_module("seal_sim_before.core.simulation")
    params = importlib.import_module("seal_sim_before.core.params")
    return sim.Simulation, params.SealParameters, params.preset_path


def _cpu_rtf(sim_cls, params_cls, preset_path, preset: str, fidelity: str, revs: float):
    p = params_cls.from_file(preset_path(preset), {"fidelity": fidelity})
    sim = sim_cls(p)
    sim.advance(1e-4)  # compile or load the cache
    sim.reset()
    t_end = revs * 2 * math.pi / p.shaft_speed
    c0 = time.process_time()
    sim.run(tau_end=t_end * p.shaft_speed, chunk_s=0.01)
    return t_end / (time.process_time() - c0), int(sim.counters["steps"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, type=Path, help="the other tree's root")
    ap.add_argument("--repeats", type=int, default=8)
    ap.add_argument("--revs", type=float, default=500.0)
    args = ap.parse_args()
    from seal_sim_pkg.core.params import SealParameters, preset_path
    from seal_sim_pkg.core.simulation import Simulation

    with tempfile.TemporaryDirectory() as tmp:
        trees = {
            "before": _load(args.before.resolve(), Path(tmp)),
            "this": (Simulation, SealParameters, preset_path),
        }
        print(f"# load {os.getloadavg()[0]:.2f}; CPU time, {args.revs:g} revolutions per run")
        print(f"{'case':20s} {'fidelity':10s} {'before':>7s} {'this':>7s}  this/before [range]")
        for preset in CASES:
            for fid in ("live", "reference"):
                rtf: dict[str, list[float]] = {k: [] for k in trees}
                steps: dict[str, int] = {}
                for rep in range(args.repeats):
                    order = list(trees) if rep % 2 == 0 else list(trees)[::-1]
                    for name in order:
                        r, steps[name] = _cpu_rtf(*trees[name], preset, fid, args.revs)
                        rtf[name].append(r)
                ratios = np.array(rtf["this"]) / np.array(rtf["before"])
                b, t = float(np.median(rtf["before"])), float(np.median(rtf["this"]))
                same = "same steps" if steps["this"] == steps["before"] else "STEPS DIFFER"
                print(
                    f"{preset:20s} {fid:10s} {b:7.2f} {t:7.2f}  {float(np.median(ratios)):.3f} "
                    f"[{ratios.min():.3f}-{ratios.max():.3f}]  {steps['this']} steps, {same}"
                )
                sys.stdout.flush()
        print(f"# load at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
