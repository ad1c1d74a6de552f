"""Benchmark of the seal dynamics core: real-time factor at both fidelity levels.

    .venv/bin/python bench/bench_core.py [--revs 1000] [--baseline-revs 2] [--repeats 5]
    .venv/bin/python bench/bench_core.py --meters [--revs 1000] [--repeats 5]
    .venv/bin/python bench/bench_core.py --radial-before [--revs 1000] [--repeats 5]
    .venv/bin/python bench/bench_core.py --refine-before [--revs 1000] [--repeats 5]

For set 1 and set 2, runs the compiled core (ROS34PW2 + numba right-hand side)
for ``--revs`` revolutions at `live` and `reference` fidelity, and, in the same
process, the baseline: the same model (seal_sim_pkg.model, plain vectorised
numpy right-hand side) integrated with scipy.integrate.solve_ivp (LSODA, rtol
1e-6, atol 1e-10) for ``--baseline-revs`` revolutions, and the levels before the
graded grid (uniform 32 lines, ``UNIFORM_GRID_SETTINGS``: "live before",
"reference before"; with ``--radial-before`` instead the levels with their radial film rule of
before, ``RADIAL_BEFORE``: the cost of the radial nodes; with ``--refine-before`` the levels
without the grid's self-refinement, ``theta_refinements`` 0: its cost where it does not
engage). Prints simulated seconds per wall
second (real-time factor) and the ratio to the baseline. With ``--meters``: the cost of the
meters and of thermal
coning instead, in the same process: each case and level run as it ships (meters on), with the
meter kernel replaced by a no-op (the core as it was before the meters), with
``thermal_coning: true`` and a coefficient of 0 (the 10 ms landings and re-evaluations on the
same film) and with ``thermal_coning: true`` at its default (the film changes as it warms, and
the steps with it), interleaved. Numba
compilation is excluded (a warm-up run first). Besides wall time, the process's CPU time: the
core is single-threaded, so on a shared machine its CPU time is what the wall time would be on a
free core. Wall-clock speed on these shared
machines varies by 10-30 % from run to run, so each core run is repeated and the
median is printed with the range; the step counts are deterministic.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np
from scipy.integrate import solve_ivp

from seal_sim_pkg.core import model
from seal_sim_pkg.core.params import (
    FIDELITY_SETTINGS,
    UNIFORM_GRID_SETTINGS,
    SealParameters,
    preset_path,
)
from seal_sim_pkg.core.simulation import Simulation

CASES = {"set1": "set1_light_contact", "set2": "set2_heavy_contact"}
#: the radial film nodes of the levels before the convergence set (docs/validation.md)
RADIAL_BEFORE = {"live": 5, "reference": 8}
TARGETS = {
    ("set1", "live"): 10.0,
    ("set2", "live"): 1.5,
    ("set1", "reference"): 2.0,
    ("set2", "reference"): 0.5,
}


def core_rtf(p: SealParameters, revs: float) -> tuple[float, dict]:
    sim = Simulation(p)
    sim.advance(1e-4)  # warm-up / compile
    sim.reset()
    t_end = revs * 2 * math.pi / p.shaft_speed
    t0 = time.perf_counter()
    c0 = time.process_time()
    sim.run(tau_end=t_end * p.shaft_speed, chunk_s=0.01)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    info = dict(sim.counters, status=sim.status, steps_per_rev=sim.counters["steps"] / revs)
    info["cpu_rtf"] = t_end / cpu
    return t_end / wall, info


def baseline_rtf(p: SealParameters, revs: float) -> float:
    setup = model.setup_model(p)
    t_end = revs * 2 * math.pi / p.shaft_speed
    y0 = model.initial_state(p)
    t0 = time.perf_counter()
    res = solve_ivp(
        lambda t, y: model.rhs(setup, y), (0.0, t_end), y0, method="LSODA", rtol=1e-6, atol=1e-10
    )
    wall = time.perf_counter() - t0
    if not res.success:
        raise RuntimeError(res.message)
    return t_end / wall


def meters_cost(revs: float, repeats: int) -> None:
    """CPU-time real-time factors: meters off (no-op kernel), on, and thermal coning on."""
    from seal_sim_pkg.core import kernels

    real_meters = kernels.meters

    def no_meters(*args: object) -> None:
        return None

    print(f"{'case':6s} {'fidelity':10s} {'variant':16s} {'CPU RTF':>8s} {'wall RTF':>9s}  cost")
    for key, name in CASES.items():
        for fid in ("live", "reference"):
            p = SealParameters.from_file(preset_path(name), {"fidelity": fid})
            variants = {
                "meters off": (p, no_meters),
                "meters on": (p, real_meters),
                # the landings and re-evaluations alone: the same film (beta stays beta_0)
                "coning, k_beta=0": (
                    p.replace(thermal_coning=True, thermal_coning_coefficient=0.0),
                    real_meters,
                ),
                # the physics: beta grows as the face warms, and the steps follow the film
                "thermal coning": (p.replace(thermal_coning=True), real_meters),
            }
            runs: dict[str, list] = {v: [] for v in variants}
            for _ in range(max(1, repeats)):
                for v, (pv, kern) in variants.items():
                    kernels.meters = kern
                    try:
                        runs[v].append(core_rtf(pv, revs))
                    finally:
                        kernels.meters = real_meters
            cpu = {v: float(np.median([i["cpu_rtf"] for _, i in runs[v]])) for v in variants}
            wall = {v: float(np.median([r for r, _ in runs[v]])) for v in variants}
            for v in variants:
                cost = cpu["meters off"] / cpu[v] - 1.0
                print(
                    f"{key:6s} {fid:10s} {v:16s} {cpu[v]:8.2f} {wall[v]:9.2f}  "
                    f"{100.0 * cost:+.1f} % CPU time against meters off"
                )
            sys.stdout.flush()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--revs", type=float, default=1000.0)
    ap.add_argument("--baseline-revs", type=float, default=2.0)
    ap.add_argument(
        "--repeats", type=int, default=5, help="runs per core case (median and range printed)"
    )
    ap.add_argument(
        "--meters", action="store_true", help="the cost of the meters and of thermal coning"
    )
    ap.add_argument(
        "--radial-before",
        action="store_true",
        help="compare against the levels with their radial nodes of before, not the uniform grid",
    )
    ap.add_argument(
        "--refine-before",
        action="store_true",
        help="compare against the levels without the circumferential grid's self-refinement",
    )
    args = ap.parse_args()
    if args.meters:
        print(f"# load {os.getloadavg()[0]:.2f}")
        meters_cost(args.revs, args.repeats)
        print(f"# load at the end {os.getloadavg()[0]:.2f}")
        return 0
    print(
        f"# {platform.processor() or platform.machine()}, python {platform.python_version()}, "
        f"numpy {np.__version__}; one core (numba single-threaded); load {os.getloadavg()[0]:.2f}"
    )
    print(
        f"{'case':6s} {'fidelity':17s} {'revs':>6s} {'RTF':>8s} {'target':>7s} "
        f"{'x baseline':>11s} {'steps/rev':>10s}  "
        f"status (RTF: median of {args.repeats} runs [min-max])"
    )
    for key, name in CASES.items():
        p_live = SealParameters.from_file(preset_path(name), {"fidelity": "live"})
        base = baseline_rtf(p_live.replace(fidelity="live"), args.baseline_revs)
        print(
            f"{key:6s} {'baseline':17s} {args.baseline_revs:6.0f} {base:8.3f} {'':>7s} "
            f"{1.0:11.1f} {'':>10s}  "
            "solve_ivp LSODA rtol 1e-6 atol 1e-10, numpy rhs (live grid)"
        )
        fids = ("live", "reference", "live before", "reference before")
        params = {}
        for fid in fids:
            if fid.endswith("before") and args.refine_before:
                level = fid.split()[0]
                before = {**FIDELITY_SETTINGS[level], "theta_refinements": 0}
                params[fid] = p_live.replace(fidelity="custom", **before)
            elif fid.endswith("before") and args.radial_before:
                level = fid.split()[0]
                before = {**FIDELITY_SETTINGS[level], "n_radial": RADIAL_BEFORE[level]}
                params[fid] = p_live.replace(fidelity="custom", **before)
            elif fid.endswith("before"):
                params[fid] = p_live.replace(
                    fidelity="custom", **UNIFORM_GRID_SETTINGS[fid.split()[0]]
                )
            else:
                params[fid] = p_live.replace(fidelity=fid)
        # interleaved (each repeat runs every level once), so that the load of this shared
        # machine weighs on all of them alike
        runs: dict[str, list] = {fid: [] for fid in fids}
        for _ in range(max(1, args.repeats)):
            for fid in fids:
                runs[fid].append(core_rtf(params[fid], args.revs))
        medians = {fid: float(np.median([r for r, _ in runs[fid]])) for fid in fids}
        for fid in fids:
            rtfs = sorted(r for r, _ in runs[fid])
            rtf = medians[fid]
            info = runs[fid][0][1]
            tgt = TARGETS.get((key, fid), 0.0)
            flag = "ok" if rtf >= tgt else "BELOW TARGET"
            cpu = {f: float(np.median([i["cpu_rtf"] for _, i in runs[f]])) for f in fids}
            vs = f"; CPU time: x{cpu[fid]:.2f}"
            if not fid.endswith("before"):
                vs += f" = x{cpu[fid] / cpu[fid + ' before']:.2f} of {fid} before"
            print(
                f"{key:6s} {fid:17s} {args.revs:6.0f} {rtf:8.2f} {tgt:7.1f} {rtf / base:11.1f} "
                f"{info['steps_per_rev']:10.1f}  {info['status']}, "
                f"{info['theta_lines']} lines, {flag} "
                f"[{rtfs[0]:.2f}-{rtfs[-1]:.2f}]{vs}"
            )
        sys.stdout.flush()
    print(f"# load at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
