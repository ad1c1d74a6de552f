"""The convergence set: the fidelity levels against fine runs over a designed set of seals.

    nice -n 10 .venv/bin/python bench/convergence_set.py run [--variants fine,fine+,fine-]
        [--cases ID,...] [--groups set1,set2,...] [--workers 1] [--results FILE] [--max-cpu S]
    .venv/bin/python bench/convergence_set.py report [--levels reference,live] [--results FILE]
        [--figures DIR]
    .venv/bin/python bench/convergence_set.py table [--levels reference,live] [--verdicts LEVELS]
        [--results FILE]
    .venv/bin/python bench/convergence_set.py export --ci-subset ID,... [--out FILE]
    .venv/bin/python bench/convergence_set.py cases

The set (docs/validation.md, "The convergence set"): four Sobol samples drawn by the sweep's own
sampler from the specs in bench/convergence_set/ (parameter set 1 and set 2 over coning
0.05-1.0 mrad, speed 500-3000 rad/s, run-out 0.5-4 mrad, misalignment 0-8 mrad, sigma 0.1-0.9 um;
the flat face in both readings of Eq. 15 over the same operating points and roughness), the
five presets, the seven off-paper cases of the earlier study and the set-2 case at 0.4 mrad
coning. Every case runs to tau_end 3000 with 256 samples per revolution; the statistics are
those of summary.json over the second half (h_min/C0 min and max, peak and mean contact force,
contact-time fraction, the orbit class of ``analysis.orbit_class``).

``run`` executes the variants of every case on Dask (an embedded cluster of ``--workers``
single-threaded processes, default 1: run it under ``nice``) and appends each finished run to
the results file (JSON lines) as it completes, so a killed study loses only the runs in flight;
the same command again skips every run already recorded (a run is keyed by the case, the
resolved grid and tolerances, and the run-out factor, so a changed fidelity level is a new run).

Variants: ``fine`` (256 graded lines x 16 radial film nodes x 16 contact nodes, ROS34PW2 at
1e-7), ``fine+`` / ``fine-`` (the fine run with the rotor run-out changed by +-0.1 %: the
realisations that decide whether a case is bistable), ``finer`` (512 x 32 x 32 at 1e-8, to check
the fine run), ``reference``, ``live`` and any level with changed settings, written
``LEVEL[key=value;...]`` (e.g. ``reference[n_radial=12]``), optionally with ``@FACTOR`` for
the run-out factor (``reference@1.001``).

``report`` judges the levels (their settings as they are now in ``FIDELITY_SETTINGS``, or the
variants named) against the fine runs: each statistic within its bound of the range of the
three fine realisations (reference 0.01 C0 on h_min, 5 % on the forces, 0.02 on the contact-time
fraction; live 0.02 C0 and 10 %), and the same orbit class. A case whose three fine realisations
are not all of one orbit class is bistable: a level is then judged on its own three realisations
(each within the bounds of the fine range and of a class the fine runs show).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from seal_sim_pkg.app.convergence import CHECK_BOUNDS, judge_figures
from seal_sim_pkg.app.sweep import load_spec
from seal_sim_pkg.core.analysis import summarize
from seal_sim_pkg.core.params import FIDELITY_SETTINGS, SealParameters, load_parameter_file
from seal_sim_pkg.core.simulation import Simulation
from seal_sim_pkg.interface.files import preset_path

HERE = Path(__file__).resolve().parent
SPEC_DIR = HERE / "convergence_set"
GROUPS = ("set1", "set2", "flat_narrow_seal", "flat_tilt_free")
TAU_END = 3000.0
SAMPLES_PER_REV = 256
DEFAULT_RESULTS = "runs/convergence_set/results.jsonl"
#: the presets, the off-paper cases of the earlier study and the case that started this one
EXTRA: dict[str, tuple[str, dict[str, float]]] = {
    "set1_light_contact": ("set1_light_contact", {}),
    "set1_no_contact": ("set1_no_contact", {}),
    "set2_heavy_contact": ("set2_heavy_contact", {}),
    "set1_flat_face": ("set1_flat_face", {}),
    "set1_flat_face_paper": ("set1_flat_face_paper", {}),
    "set2 n=2500": ("set2_heavy_contact", {"shaft_speed": 2500.0}),
    "set1 run-out 3 mrad": ("set1_light_contact", {"rotor_runout": 3e-3}),
    "set1 misalignment 8 mrad": ("set1_light_contact", {"static_misalignment": 8e-3}),
    "set2 run-out 1.5 mrad": ("set2_heavy_contact", {"rotor_runout": 1.5e-3}),
    "set1 n=1300": ("set1_light_contact", {"shaft_speed": 1300.0}),
    "set2 coning 0.05 mrad": ("set2_heavy_contact", {"coning": 0.5e-4}),
    "set2 misalignment 8 mrad": ("set2_heavy_contact", {"static_misalignment": 8e-3}),
    "set2 coning 0.4 mrad": ("set2_heavy_contact", {"coning": 0.4e-3}),
}
#: the fine run (`fidelity: fine`): what the levels are held to
FINE: dict[str, Any] = dict(FIDELITY_SETTINGS["fine"])
FINER = {**FINE, "n_theta": 512, "n_radial": 32, "n_radial_contact": 32, "rtol": 1e-8, "atol": 1e-8}
#: realisations of the fine run: run-out factors
FINE_FACTORS = {"fine": 1.0, "fine+": 1.001, "fine-": 0.999}
BOUNDS = {k: CHECK_BOUNDS[k] for k in ("reference", "live")}


# ----------------------------------------------------------------------------- the set
def cases() -> dict[str, dict[str, Any]]:
    """Every case of the set: id -> {group, overrides, values (every parameter)}."""
    out: dict[str, dict[str, Any]] = {}
    for g in GROUPS:
        spec = load_spec(SPEC_DIR / f"{g}.yaml")
        for c in spec.cases():
            out[f"{g}-{c.index}"] = {
                "group": g,
                "overrides": {"preset": spec.base, **c.overrides},
                "values": c.values,
            }
    for name, (preset, over) in EXTRA.items():
        values = {**load_parameter_file(preset_path(preset)), **over}
        p = SealParameters.from_mapping(values)
        overrides = {"preset": preset, **over}
        out[name] = {"group": "extra", "overrides": overrides, "values": p.as_dict()}
    for c in out.values():
        n = float(c["values"]["shaft_speed"])
        c["values"] = {
            **c["values"],
            "tau_end": TAU_END,
            "sample_rate": SAMPLES_PER_REV * n / (2.0 * math.pi),
        }
    return out


def resolve(variant: str) -> tuple[dict[str, Any], float]:
    """Grid and tolerances (every numerics field) and the run-out factor of a variant name."""
    name, _, factor = variant.partition("@")
    base, _, changes = name.partition("[")
    if base in FINE_FACTORS:
        num, f = dict(FINE), FINE_FACTORS[base]
    elif base == "finer":
        num, f = dict(FINER), 1.0
    elif base in FIDELITY_SETTINGS:
        num, f = dict(FIDELITY_SETTINGS[base]), 1.0
    else:
        raise SystemExit(f"unknown variant {variant!r}")
    for item in changes.rstrip("]").split(";") if changes else []:
        k, _, v = item.partition("=")
        if k not in num:
            raise SystemExit(f"variant {variant!r}: unknown setting {k!r}")
        num[k] = type(num[k])(v) if not isinstance(num[k], str) else v
    return num, float(factor) if factor else f


#: settings added to the levels after runs were recorded: their value before
NUMERICS_DEFAULTS = {"radial_grading": 0.0, "theta_refinements": 0, "n_radial_refined": 0}


def _norm(num: dict[str, Any]) -> list[tuple[str, Any]]:
    out = {**NUMERICS_DEFAULTS, **num}
    if out["theta_refinements"] == 0 or out["n_radial_refined"] == out["n_radial"]:
        out["n_radial_refined"] = 0  # the same run: no other radial rule to switch to
    return sorted(out.items())


def run_key(case_id: str, num: dict[str, Any], factor: float) -> str:
    return json.dumps([case_id, _norm(num), round(factor, 9)])


# ----------------------------------------------------------------------------- one run
class _OverBudget(Exception):
    pass


def run_one(
    case_id: str, values: dict[str, Any], num: dict[str, Any], factor: float, max_cpu_s: float
) -> dict[str, Any]:
    """One case at one grid and tolerance: its steady-window figures and revolution envelope."""
    p = SealParameters.from_mapping({**values, "fidelity": "custom", **num})
    if factor != 1.0:
        p = p.replace(rotor_runout=p.rotor_runout * factor)
    sim = Simulation(p)
    c0 = time.process_time()

    def budget(fraction: float, t: float) -> None:
        if time.process_time() - c0 > max_cpu_s:
            raise _OverBudget

    rec: dict[str, Any] = {"case": case_id, "numerics": num, "factor": factor}
    try:
        series = sim.run(progress=budget)
    except _OverBudget:
        rec.update(status=f"over the CPU budget of {max_cpu_s:g} s", cpu_s=max_cpu_s)
        return rec
    cpu = time.process_time() - c0
    s = summarize(series, p, sim.derived, sim.status, cpu)
    rec["cpu_s"] = cpu
    rec["steps"] = sim.counters["steps"]
    # the circumferential lines in force at the end (the grid refines itself: theta_refinements)
    rec["n_theta_end"] = sim.counters["theta_lines"]
    rec["status"] = s["status"]
    if "h_min_over_C0" not in s:
        return rec
    rec.update(
        hmin=s["h_min_over_C0"]["min"],
        hmax=s["h_min_over_C0"]["max"],
        hmean=s["h_min_over_C0"]["mean"],
        fmax=s["contact_force_max_N"],
        fmean=s["contact_force_mean_N"],
        ctf=s["contact_time_fraction"],
        return_error=s["poincare"]["return_error_rel"],
        period=s["poincare"]["best_period_revs"],
        F_cls=s["derived"]["F_cls"],
        regime=s["regime"],
        orbit_class=s["orbit_class"],
        tilt_max=s["relative_tilt_rad"]["max"],
        thinnest_at=s["thinnest_film_at"],
    )
    # per revolution of the window: min and max h_min/C0, max contact force (the evidence)
    tau = series.t * p.shaft_speed
    rev = np.floor(series.shaft_angle / (2.0 * math.pi)).astype(int)
    sel = tau >= 0.5 * p.tau_end
    h, f, r = series.h_min[sel] / p.clearance, series.contact_f_z[sel], rev[sel]
    edges = np.flatnonzero(np.diff(r)) + 1
    rec["rev_hmin"] = [round(float(x), 5) for x in np.minimum.reduceat(h, np.r_[0, edges])]
    rec["rev_hmax"] = [round(float(x), 5) for x in np.maximum.reduceat(h, np.r_[0, edges])]
    rec["rev_fmax"] = [round(float(x), 3) for x in np.maximum.reduceat(f, np.r_[0, edges])]
    return rec


# ----------------------------------------------------------------------------- records
def read_results(paths: str) -> list[dict[str, Any]]:
    """The runs recorded in the results file(s) (comma-separated)."""
    out = []
    for path in paths.split(","):
        if os.path.exists(path):
            with open(path) as fh:
                out += [json.loads(line) for line in fh if line.strip()]
    return out


def cmd_run(args: argparse.Namespace) -> int:
    from distributed import Client, LocalCluster, as_completed

    allc = cases()
    ids = args.cases.split(",") if args.cases else list(allc)
    if args.groups:
        ids = [i for i in ids if allc[i]["group"] in args.groups.split(",")]
    done = {run_key(r["case"], r["numerics"], r["factor"]) for r in read_results(args.results)}
    todo = []
    for v in args.variants.split(","):
        num, factor = resolve(v)
        for i in ids:
            if run_key(i, num, factor) not in done:
                todo.append((i, v, num, factor))
    Path(args.results).parent.mkdir(parents=True, exist_ok=True)
    print(f"# {len(todo)} runs to do ({len(ids)} cases); load {os.getloadavg()[0]:.2f}", flush=True)
    if not todo:
        return 0
    t0 = time.perf_counter()
    cpu_total = 0.0
    with (
        LocalCluster(
            n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        futs = {
            client.submit(run_one, i, allc[i]["values"], num, factor, args.max_cpu, pure=False): (
                i,
                v,
            )
            for i, v, num, factor in todo
        }
        for k, fut in enumerate(as_completed(futs), 1):
            i, v = futs[fut]
            rec = fut.result()
            rec["variant"] = v
            rec["group"] = allc[i]["group"]
            rec["overrides"] = allc[i]["overrides"]
            with open(args.results, "a") as fh:
                fh.write(json.dumps(rec) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
            cpu_total += rec.get("cpu_s", 0.0)
            wall = time.perf_counter() - t0
            eta = wall / k * (len(todo) - k)
            stats = (
                f"h {rec['hmin']:.4f}-{rec['hmax']:.4f} F {rec['fmax']:.4g}/{rec['fmean']:.4g} "
                f"ctf {rec['ctf']:.3f} {rec['orbit_class']}"
                if "hmin" in rec
                else rec["status"]
            )
            print(
                f"[{k}/{len(todo)}] {i} {v}: {stats}; {rec.get('cpu_s', 0):.1f} s CPU "
                f"(total {cpu_total / 60:.1f} min, ETA {eta / 60:.0f} min, "
                f"load {os.getloadavg()[0]:.1f})",
                flush=True,
            )
    return 0


# ----------------------------------------------------------------------------- judging
#: a record's figures under the names of the convergence check (app/convergence.py)
FIGURE_NAMES = {
    "hmin": "h_min_min",
    "hmax": "h_min_max",
    "fmax": "contact_force_max",
    "fmean": "contact_force_mean",
    "ctf": "contact_time_fraction",
    "orbit_class": "orbit_class",
    "return_error": "return_error",
    "F_cls": "F_cls",
}
SHORT = {v: k for k, v in FIGURE_NAMES.items()} | {"orbit_class": "class"}


def figures(r: dict[str, Any]) -> dict[str, Any]:
    """A recorded run as the figures the convergence check judges (judge_figures)."""
    if "hmin" not in r:
        return {"status": r["status"], "orbit_class": "failed"}
    return {"status": r["status"]} | {new: r[old] for old, new in FIGURE_NAMES.items()}


def is_bistable(fine: list[dict[str, Any]], bounds: tuple[float, float, float]) -> bool:
    """Fine realisations of different classes with no class in common within the bounds."""
    figs = [figures(f) for f in fine]
    return bool(judge_figures(figs[0], figs, bounds)["bistable"])


def judge(
    case_recs: list[dict[str, Any]], level: str, bounds: tuple[float, float, float]
) -> dict[str, Any]:
    """A level on one case: ``ok``, the figures out of bounds, or missing runs.

    The level's run against the range of the fine realisations (``judge_figures``, as
    ``seal-rig simulate --check-convergence`` does); on a bistable case the level's own three
    realisations, each against that range and the classes the fine runs show.
    """
    found = [_find(case_recs, *resolve(v)) for v in FINE_FACTORS]
    fine = [f for f in found if f is not None]
    if not fine:
        return {"verdict": "no fine run"}
    if any("hmin" not in f for f in fine):
        return {"verdict": "fine run failed"}
    fine_figs = [figures(f) for f in fine]
    bistable = len(fine) == len(FINE_FACTORS) and is_bistable(fine, bounds)
    num, _ = resolve(level)
    factors = (1.0, 1.001, 0.999) if bistable else (1.0,)
    runs = [_find(case_recs, num, f) for f in factors]
    if any(r is None for r in runs):
        return {"verdict": "missing", "bistable": bistable, "factors": factors}
    verdicts = [judge_figures(figures(r), fine_figs, bounds) for r in runs]  # type: ignore[arg-type]
    bad = sorted({SHORT.get(k, k) for v in verdicts for k in v["outside"]})
    bad += sorted({p for v in verdicts for p in v["problems"] if "failed" in p})
    out: dict[str, Any] = {
        "bistable": bistable,
        "floor": verdicts[0]["floor"],
        "fine_classes": [f["orbit_class"] for f in fine],
        "runs": runs,
        "bad": bad,
    }
    out["verdict"] = "ok" if not bad else "out: " + ", ".join(bad)
    if len(fine) < len(FINE_FACTORS):
        out["verdict"] += f" ({len(fine)} fine)"
    return out


def _find(recs: list[dict[str, Any]], num: dict[str, Any], factor: float) -> dict[str, Any] | None:
    key = _norm(num)
    hit = None
    for r in recs:
        if _norm(r["numerics"]) == key and abs(r["factor"] - factor) < 1e-12:
            hit = r
    return hit


def _fmt(r: dict[str, Any]) -> str:
    if "hmin" not in r:
        return f"{r['status']} | | | |"
    return (
        f"{r['hmin']:.4f} - {r['hmax']:.3f} | {r['fmax']:.4g} / {r['fmean']:.4g} | "
        f"{r['ctf']:.3f} | {r['orbit_class']} |"
    )


def _describe(case: dict[str, Any]) -> str:
    o = case["overrides"]
    if case["group"] == "extra":
        rest = {k: v for k, v in o.items() if k != "preset"}
        return o["preset"] + "".join(f", {k} {v:g}" for k, v in rest.items())
    parts = []
    if "coning" in o:
        parts.append(f"beta {o['coning'] * 1e3:.2f}")
    parts.append(f"n {o['shaft_speed']:.0f}")
    parts.append(f"gr {o['rotor_runout'] * 1e3:.2f}")
    parts.append(f"gst {o['static_misalignment'] * 1e3:.2f}")
    parts.append(f"sigma {o['surface_sigma'] * 1e6:.2f}")
    return ", ".join(parts)


def cmd_report(args: argparse.Namespace) -> int:
    recs = read_results(args.results)
    allc = cases()
    levels = args.levels.split(",")
    by_case: dict[str, list[dict[str, Any]]] = {}
    for r in recs:
        by_case.setdefault(r["case"], []).append(r)
    print(f"# {len(recs)} runs of {len(by_case)} cases in {args.results}")
    for lev in levels:
        num, _ = resolve(lev)
        print(f"# {lev}: {num}")
    head = (
        "| case | parameters (mrad, rad/s, um) | fine: h_min/C0 min - max | F_c max / mean (N) "
        "| contact time | class |"
    )
    head += "".join(f" {lev} |" for lev in levels)
    print("\n" + head)
    print("|" + "---|" * (6 + len(levels)))
    totals = {lev: [0, 0, 0] for lev in levels}  # ok, out, missing
    bistable_cases = []
    for cid, case in allc.items():
        cr = by_case.get(cid, [])
        fine = _find(cr, *resolve("fine"))
        cells = []
        bist = False
        floor = False
        for lev in levels:
            kind = lev.split("[")[0].split("@")[0]
            j = judge(cr, lev, BOUNDS["live" if kind == "live" else "reference"])
            bist = bist or j.get("bistable", False)
            floor = floor or j.get("floor", False)
            v = j["verdict"]
            t = totals[lev]
            t[0 if v.startswith("ok") else 1 if v.startswith("out") else 2] += 1
            cells.append(v if v.startswith(("ok", "out")) else f"({v})")
        if bist:
            bistable_cases.append(cid)
        marks = " (bistable)" * bist + " (floor)" * floor
        row = f"| {cid}{marks} | {_describe(case)} | "
        row += _fmt(fine) if fine else "- | | | |"
        print(row + "".join(f" {c} |" for c in cells))
    print()
    for lev, (ok, out, miss) in totals.items():
        print(f"# {lev}: {ok} ok, {out} out, {miss} not judged")
    if bistable_cases:
        print("\n# bistable cases: the fine realisations (run-out x1, x1.001, x0.999)")
        for cid in bistable_cases:
            for v in FINE_FACTORS:
                r = _find(by_case[cid], *resolve(v))
                print(f"| {cid} | {v} | {_fmt(r) if r else '-'}")
    cpu = [r["cpu_s"] for r in recs if r["variant"] == "fine" and "cpu_s" in r]
    if cpu:
        print(
            f"\n# fine runs: {len(cpu)}, CPU {np.median(cpu):.1f} s median, "
            f"{max(cpu):.1f} s max, {sum(cpu) / 60:.1f} min in all"
        )
    return 0


def _diff_cells(j: dict[str, Any], run: dict[str, Any], fine: dict[str, Any]) -> str:
    """A level's differences from the fine run (realisation x1): h_min, forces, class, cost."""
    if not j["verdict"].startswith(("ok", "out")):
        return f"({j['verdict']}) | | | |"
    dh = run["hmin"] - fine["hmin"]

    def rel(k: str) -> str:
        return f"{100.0 * (run[k] / fine[k] - 1.0):+.1f}" if fine[k] > 1e-3 else "-"

    same = "=" if run["orbit_class"] == fine["orbit_class"] else run["orbit_class"]
    verdict = "ok" if j["verdict"].startswith("ok") else "**" + j["verdict"][5:] + "**"
    return f"{dh:+.4f} | {rel('fmax')} / {rel('fmean')} | {same} | {run['cpu_s']:.1f} | {verdict}"


def cmd_table(args: argparse.Namespace) -> int:
    """The table of docs/validation.md: every case with a fine run against the levels."""
    by_case: dict[str, list[dict[str, Any]]] = {}
    for r in read_results(args.results):
        by_case.setdefault(r["case"], []).append(r)
    levels = args.levels.split(",")
    brief = args.verdicts.split(",") if args.verdicts else []
    head = "| case | seal (mrad, rad/s, um) | fine: h_min/C0 | F_c max / mean (N) | ctf | class |"
    sub = "|---|---|---|---|---|---|"
    for lev in levels:
        head += f" {lev}: dh_min (C0) | dF max / mean (%) | class | CPU s | verdict |"
        sub += "---|---|---|---|---|"
    for lev in brief:
        head += f" {lev} |"
        sub += "---|"
    print(head + "\n" + sub)
    counts = {lev: [0, 0, 0, 0] for lev in levels + brief}  # ok, out; above the floor ok, out
    for cid, case in cases().items():
        cr = by_case.get(cid, [])
        found = [_find(cr, *resolve(v)) for v in FINE_FACTORS]
        fine = [f for f in found if f is not None and "hmin" in f]
        if not fine:
            continue
        f0 = fine[0]
        h_lo, h_hi = min(f["hmin"] for f in fine), max(f["hmin"] for f in fine)
        hrange = f"{h_lo:.4f}" if len(fine) == 1 else f"{h_lo:.4f} to {h_hi:.4f}"
        classes = sorted({f["orbit_class"] for f in fine})
        marks = ""
        row_j = []
        for lev in levels + brief:
            kind = lev.split("[")[0].split("@")[0]
            j = judge(cr, lev, BOUNDS["live" if kind == "live" else "reference"])
            row_j.append(j)
            if j.get("bistable"):
                marks = " (bistable)"
            if j.get("floor"):
                marks += " (floor)" if "floor" not in marks else ""
        if f0.get("regime") == "film_lost":
            marks += " (film lost)"
        row = (
            f"| {cid}{marks} | {_describe(case)} | {hrange} - {f0['hmax']:.3g} | "
            f"{f0['fmax']:.4g} / {f0['fmean']:.4g} | {f0['ctf']:.2f} | {', '.join(classes)} "
            f"({len(fine)}; {f0['cpu_s']:.0f} s) |"
        )
        for lev, j in zip(levels + brief, row_j, strict=True):
            run = _find(cr, *resolve(lev))
            j["verdict"] = j["verdict"].split(" (")[0]
            if lev in brief:
                v = j["verdict"]
                row += " " + (v if v.startswith("ok") else f"**{v[5:]}**" if run else "-") + " |"
            else:
                row += " " + (_diff_cells(j, run, f0) if run else "- | | | |") + " |"
            if j["verdict"].startswith(("ok", "out")):
                k = 0 if j["verdict"].startswith("ok") else 1
                counts[lev][k] += 1
                if not j.get("floor"):
                    counts[lev][2 + k] += 1
        print(row)
    print()
    for lev, (ok, out, ok_c, out_c) in counts.items():
        print(
            f"# {lev}: {ok} within the bounds, {out} out, of {ok + out} judged; where the fine "
            f"runs stay above the fluid-gap floor: {ok_c} within, {out_c} out"
        )
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """The fine runs of every case as the tests' stored figures (tests/data/convergence_fine.json).

    Every case with a fine run, its realisations (one, or three with the run-out x1.001 and
    x0.999) as the figures of the convergence check; the tests hold the levels to the range
    of those of the CI subset.
    """
    by_case: dict[str, list[dict[str, Any]]] = {}
    for r in read_results(args.results):
        by_case.setdefault(r["case"], []).append(r)
    doc: dict[str, Any] = {
        "command": (
            "nice -n 15 .venv/bin/python bench/convergence_set.py run --workers 2 "
            "[--variants fine+,fine- --cases ...]; .venv/bin/python bench/convergence_set.py "
            f"export --ci-subset '{args.ci_subset}' --out {args.out}"
        ),
        "fine_numerics": FINE,
        "window": {
            "tau_end": TAU_END,
            "samples_per_revolution": SAMPLES_PER_REV,
            "statistics": "second half of the run",
        },
        "realisations": "rotor run-out x1 (and x1.001, x0.999 where run)",
        "ci_subset": args.ci_subset.split(","),
        "cases": {},
    }
    for cid, case in cases().items():
        fine = [_find(by_case.get(cid, []), *resolve(v)) for v in FINE_FACTORS]
        fine = [f for f in fine if f is not None and "hmin" in f]
        if not fine:
            continue
        figs = [figures(f) | {"factor": f["factor"], "cpu_s": round(f["cpu_s"], 1)} for f in fine]
        doc["cases"][cid] = {
            "parameters": case["overrides"],
            "fine": figs,
            "bistable": len(fine) == 3 and is_bistable(fine, BOUNDS["reference"]),
        }
    missing = [c for c in doc["ci_subset"] if c not in doc["cases"]]
    if missing:
        raise SystemExit(f"no fine run of {missing}")
    Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
    print(f"{len(doc['cases'])} cases -> {args.out}")
    return 0


def cmd_figures(args: argparse.Namespace) -> int:
    """Per-revolution h_min and peak force of the fine realisations of the named cases."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    by_case: dict[str, list[dict[str, Any]]] = {}
    for r in read_results(args.results):
        by_case.setdefault(r["case"], []).append(r)
    allc = cases()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = args.cases.split(",")
    fig = Figure(figsize=(10, 2.6 * len(names) + 0.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(names), 2, squeeze=False)
    for row, cid in enumerate(names):
        ax_h, ax_f = axes[row]
        for k, v in enumerate(FINE_FACTORS):
            r = _find(by_case.get(cid, []), *resolve(v))
            if r is None or "rev_hmin" not in r:
                continue
            revs = np.arange(len(r["rev_hmin"]))
            label = f"run-out x{r['factor']:g}: {r['orbit_class']}"
            ax_h.fill_between(
                revs, r["rev_hmin"], r["rev_hmax"], color=f"C{k}", alpha=0.35, lw=0, label=label
            )
            ax_f.plot(revs, r["rev_fmax"], color=f"C{k}", lw=0.8)
        ax_h.set_ylabel("h_min / C0")
        ax_f.set_ylabel("peak contact force (N)")
        ax_h.set_title(f"{cid}: {_describe(allc[cid])}", loc="left", fontsize=9)
        ax_h.legend(fontsize=7, loc="upper right")
        for a in (ax_h, ax_f):
            a.grid(alpha=0.3)
    for a in axes[-1]:
        a.set_xlabel("revolution of the window (tau 1500-3000), fine run")
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.08, top=0.95, hspace=0.45, wspace=0.2)
    path = out / args.name
    fig.savefig(path, dpi=90)
    print(path)
    return 0


def cmd_cases(args: argparse.Namespace) -> int:
    for cid, c in cases().items():
        print(f"{cid}: {_describe(c)}")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    rp = sub.add_parser("run")
    rp.add_argument("--variants", default="fine,fine+,fine-")
    rp.add_argument("--cases", default=None)
    rp.add_argument("--groups", default=None)
    rp.add_argument("--workers", type=int, default=1)
    rp.add_argument("--max-cpu", type=float, default=1200.0, help="CPU seconds per run at most")
    rp.add_argument("--results", default=DEFAULT_RESULTS)
    pp = sub.add_parser("report")
    pp.add_argument("--levels", default="reference,live")
    pp.add_argument("--results", default=DEFAULT_RESULTS)
    tp = sub.add_parser("table")
    tp.add_argument("--levels", default="reference,live")
    tp.add_argument("--verdicts", default="", help="levels shown by their verdict alone")
    tp.add_argument("--results", default=DEFAULT_RESULTS)
    ep = sub.add_parser("export")
    ep.add_argument("--results", default=DEFAULT_RESULTS)
    ep.add_argument("--ci-subset", required=True, help="comma-separated case ids for the tests")
    ep.add_argument("--out", default="tests/data/convergence_fine.json")
    fp = sub.add_parser("figures")
    fp.add_argument("--results", default=DEFAULT_RESULTS)
    fp.add_argument("--cases", required=True)
    fp.add_argument("--out", default="docs/img")
    fp.add_argument("--name", default="convergence_bistable.png")
    sub.add_parser("cases")
    args = ap.parse_args()
    cmds = {
        "run": cmd_run,
        "report": cmd_report,
        "table": cmd_table,
        "export": cmd_export,
        "figures": cmd_figures,
        "cases": cmd_cases,
    }
    return cmds[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main())
