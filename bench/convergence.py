"""Grid and tolerance convergence of the seal core against a fine run (docs/validation.md).

    .venv/bin/python bench/convergence.py [--cases a,b,...] [--variants "reference;live;..."]
                                          [--json results.jsonl]

For each case, runs the fine run (128 uniform theta lines x 8 radial film nodes, 16 contact
nodes, ROS34PW2 at rtol = atol = 1e-7), `reference`, `live` and the levels before the graded grid
(uniform 32 lines), and prints the steady-window statistics (second half of the run): h_min/C0
min and max, peak and mean axial contact force, contact-time fraction, with the differences to
the fine run and whether they are within the bounds (reference: 0.01 C0 on h_min, 5 % on the
contact forces, 0.02 on the contact-time fraction; live: 0.01 C0 and 10 %).

Aperiodic cases (their statistics depend on the realisation) run longer (tau 6000) and add two
fine realisations with the rotor run-out changed by +-0.1 % and a fine run on the graded grid;
the bounds are then taken from the range of the fine runs.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from seal_sim_pkg.core.analysis import summarize
from seal_sim_pkg.core.params import UNIFORM_GRID_SETTINGS, SealParameters, preset_path
from seal_sim_pkg.core.simulation import Simulation

#: name -> (preset, overrides, tau_end, aperiodic)
CASES = {
    "set1_light_contact": ("set1_light_contact", {}, 1200.0, False),
    "set1_no_contact": ("set1_no_contact", {}, 1200.0, False),
    "set2_heavy_contact": ("set2_heavy_contact", {}, 6000.0, True),
    "set1_flat_face": ("set1_flat_face", {}, 1200.0, False),
    "set2 n=2500": ("set2_heavy_contact", {"shaft_speed": 2500.0}, 1200.0, False),
    "set1 run-out 3 mrad": ("set1_light_contact", {"rotor_runout": 3e-3}, 1200.0, False),
    "set1 misalignment 8 mrad": (
        "set1_light_contact",
        {"static_misalignment": 8e-3},
        1200.0,
        False,
    ),
    "set2 run-out 1.5 mrad": ("set2_heavy_contact", {"rotor_runout": 1.5e-3}, 1200.0, False),
    "set1 n=1300": ("set1_light_contact", {"shaft_speed": 1300.0}, 6000.0, True),
    "set2 coning 0.05 mrad": ("set2_heavy_contact", {"coning": 0.5e-4}, 6000.0, True),
    "set2 misalignment 8 mrad": (
        "set2_heavy_contact",
        {"static_misalignment": 8e-3},
        6000.0,
        True,
    ),
}
FINE = {
    "fidelity": "custom",
    "n_theta": 128,
    "theta_grading": 1.0,
    "theta_grading_tilt": 0.0,
    "n_radial": 8,
    "n_radial_contact": 16,
    "rtol": 1e-7,
    "atol": 1e-7,
    "integrator": "ros34pw2",
}
VARIANTS = {
    "fine": FINE,
    "fine, graded 128 lines": {**FINE, "theta_grading": 0.25},
    "fine, run-out +0.1 %": FINE,
    "fine, run-out -0.1 %": FINE,
    "reference": {"fidelity": "reference"},
    "live": {"fidelity": "live"},
    "reference before (uniform 32)": {"fidelity": "custom", **UNIFORM_GRID_SETTINGS["reference"]},
    "live before (uniform 32)": {"fidelity": "custom", **UNIFORM_GRID_SETTINGS["live"]},
}
#: fine variants run on every case / only on aperiodic ones
FINE_ALWAYS = ("fine",)
FINE_APERIODIC = ("fine, graded 128 lines", "fine, run-out +0.1 %", "fine, run-out -0.1 %")
BOUNDS = {"reference": (0.01, 0.05, 0.02), "live": (0.01, 0.10, 0.02)}
KEYS = ("hmin", "hmax", "fmax", "fmean", "ctf")


def run(case: str, label: str) -> dict:
    preset, over, tau, _ = CASES[case]
    p = SealParameters.from_file(preset_path(preset), {**over, "tau_end": tau})
    p = p.replace(**VARIANTS[label])
    if "run-out" in label:
        p = p.replace(rotor_runout=p.rotor_runout * (1.001 if "+" in label else 0.999))
    sim = Simulation(p)
    t0 = time.perf_counter()
    s = summarize(sim.run(), p, sim.derived, sim.status, 1.0)
    wall = time.perf_counter() - t0
    return {
        "case": case,
        "variant": label,
        "tau_end": tau,
        "status": s["status"],
        "hmin": s["h_min_over_C0"]["min"],
        "hmax": s["h_min_over_C0"]["max"],
        "fmax": s["contact_force_max_N"],
        "fmean": s["contact_force_mean_N"],
        "ctf": s["contact_time_fraction"],
        "steps_per_rev": sim.counters["steps"] / (tau / (2 * 3.141592653589793)),
        "rtf": s["sim_time_s"] / wall,
    }


def within(r: dict, fine: list[dict], bounds: tuple[float, float, float]) -> dict[str, bool]:
    """Each statistic within its bound of the range of the fine runs."""
    dh, df, dctf = bounds
    out = {}
    for k in KEYS:
        lo, hi = min(f[k] for f in fine), max(f[k] for f in fine)
        if k in ("hmin", "hmax"):
            tol_lo, tol_hi = dh, dh
        elif k == "ctf":
            tol_lo, tol_hi = dctf, dctf
        else:  # relative, with 1 mN absolute for a seal out of contact
            tol_lo, tol_hi = df * lo + 1e-3, df * hi + 1e-3
        out[k] = lo - tol_lo <= r[k] <= hi + tol_hi
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--variants", default="reference;live;reference before (uniform 32)")
    ap.add_argument("--json", default=None, help="append every run as a JSON line here")
    args = ap.parse_args()
    print(f"# load {os.getloadavg()[0]:.2f}; statistics over the second half of each run")
    for case in args.cases.split(","):
        aperiodic = CASES[case][3]
        labels = list(FINE_ALWAYS) + (list(FINE_APERIODIC) if aperiodic else [])
        results = [run(case, lab) for lab in labels]
        fine = results[:]
        results += [run(case, lab) for lab in args.variants.split(";")]
        if args.json:
            with open(args.json, "a") as fh:
                for r in results:
                    fh.write(json.dumps(r) + "\n")
        f0 = fine[0]  # the differences are printed against the first fine run
        print(f"\n### {case} (tau_end {CASES[case][2]:g}{', aperiodic' if aperiodic else ''})\n")
        print(
            "| run | h_min/C0 min - max | F_c max / mean (N) | contact time | "
            "vs fine: dh_min, dh_max (C0), dF_max, dF_mean, d contact time | bounds | "
            "steps/rev | RTF |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for r in results:
            if r in fine:
                verdict = "-"
            else:  # live bounds for live-like runs, reference bounds for the rest
                ok = within(r, fine, BOUNDS["live" if "live" in r["variant"] else "reference"])
                bad = [k for k, v in ok.items() if not v]
                verdict = "out: " + ", ".join(bad) if bad else "ok"

            def rel(k: str, r: dict = r, f0: dict = f0) -> str:
                return f"{100 * (r[k] / f0[k] - 1):+.1f} %" if f0[k] > 1e-3 else "-"

            print(
                f"| {r['variant']} | {r['hmin']:.4f} - {r['hmax']:.4f} | "
                f"{r['fmax']:.4g} / {r['fmean']:.4g} | {r['ctf']:.3f} | "
                f"{r['hmin'] - f0['hmin']:+.4f}, {r['hmax'] - f0['hmax']:+.4f}, {rel('fmax')}, "
                f"{rel('fmean')}, {r['ctf'] - f0['ctf']:+.3f} | {verdict} | "
                f"{r['steps_per_rev']:.0f} | {r['rtf']:.2f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
