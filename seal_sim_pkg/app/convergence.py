"""Convergence check of one case: its fidelity level against the next finer one.

``seal-rig simulate CONFIG --check-convergence`` and ``seal-rig sweep SPEC --check-convergence``
(docs/validation.md, "Checking a case"): the case is rerun over a window (by default its first
3000 rad of tau = n t, statistics over the second half, as in the convergence set) at the next
finer level (``live`` -> ``reference`` -> ``fine``), by default in three realisations (the
rotor run-out changed by +-0.1 %), and its own level's figures over the same window are held to
the bounds the levels were validated to: h_min/C0 min and max, peak and mean contact force and
contact-time fraction within their bound of the range of the finer realisations, and the same
orbit class (:func:`seal_sim_pkg.core.analysis.orbit_class`; a finer run whose figures lie
within the bounds of a class threshold admits both classes,
:func:`~seal_sim_pkg.core.analysis.orbit_classes_within`). A case whose finer realisations end
on orbits of different classes (none in common within the bounds) is bistable: the level is
then held to the range and to one of the classes the finer runs show.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ..core.analysis import orbit_classes_within, summarize
from ..core.model import FLUID_GAP_FLOOR_FRACTION
from ..core.params import FIDELITY_LEVELS, ParameterError, SealParameters
from ..core.simulation import Simulation

__all__ = [
    "CHECK_BOUNDS",
    "CHECK_WINDOW_TAU",
    "REALISATION_STEP",
    "check_convergence",
    "check_lines",
    "figures_of_summary",
    "finer_level",
    "judge_figures",
]

#: Default run length of the check (rad of tau): the window of the convergence set.
CHECK_WINDOW_TAU = 3000.0
#: Relative change of one parameter between the realisations of the finer level.
REALISATION_STEP = 1.0e-3
#: Bounds a level is held to (docs/validation.md): h_min/C0 (absolute), contact forces
#: (relative, with 1 mN absolute), contact-time fraction (absolute).
CHECK_BOUNDS: dict[str, tuple[float, float, float]] = {
    "live": (0.02, 0.10, 0.02),
    "reference": (0.01, 0.05, 0.02),
    "custom": (0.01, 0.05, 0.02),
}
_FIGURES = (
    ("h_min_min", "h_min/C0 min"),
    ("h_min_max", "h_min/C0 max"),
    ("contact_force_max", "contact force max (N)"),
    ("contact_force_mean", "contact force mean (N)"),
    ("contact_time_fraction", "contact-time fraction"),
)
#: the figures held where a finer run reaches the fluid-gap floor (h_min below
#: FLUID_GAP_FLOOR_FRACTION C0: the faces interpenetrate; docs/validation.md, "The fluid-gap
#: floor"), whose extremes are not converged in the radial direction even at the fine level
_FLOOR_FIGURES = ("contact_force_mean", "contact_time_fraction")


def finer_level(fidelity: str) -> str:
    """The level a run at ``fidelity`` is checked against (``custom`` against ``fine``)."""
    if fidelity == "custom":
        return "fine"
    i = FIDELITY_LEVELS.index(fidelity)
    if i + 1 >= len(FIDELITY_LEVELS):
        raise ParameterError(
            f"parameter 'fidelity' = {fidelity!r} is the finest level: there is no finer level "
            f"to check it against (allowed for the check: {', '.join(FIDELITY_LEVELS[:-1])}, "
            "custom)"
        )
    return FIDELITY_LEVELS[i + 1]


def figures_of_summary(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The figures of a run's summary that the check judges (:func:`judge_figures`)."""
    if "h_min_over_C0" not in summary:
        return {"status": summary.get("status", "failed"), "orbit_class": "failed"}
    return {
        "status": summary["status"],
        "h_min_min": summary["h_min_over_C0"]["min"],
        "h_min_max": summary["h_min_over_C0"]["max"],
        "contact_force_max": summary["contact_force_max_N"],
        "contact_force_mean": summary["contact_force_mean_N"],
        "contact_time_fraction": summary["contact_time_fraction"],
        "orbit_class": summary["orbit_class"],
        "return_error": summary["poincare"]["return_error_rel"],
        "F_cls": summary["derived"]["F_cls"],
    }


def _classes_within(fig: Mapping[str, Any], bounds: tuple[float, float, float]) -> set[str]:
    """The orbit classes of a run's figures moved within the bounds."""
    if "h_min_min" not in fig:
        return {"failed"}
    summary = {
        "status": "ok",
        "derived": {"F_cls": fig["F_cls"]},
        "contact_force_max_N": fig["contact_force_max"],
        "contact_time_fraction": fig["contact_time_fraction"],
        "poincare": {"return_error_rel": fig["return_error"]},
    }
    return orbit_classes_within(summary, bounds[1], bounds[2])


def _window_run(
    params: SealParameters, tau_end: float, progress: Callable[[float, float], None] | None
) -> dict[str, Any]:
    p = params.replace(tau_end=tau_end)
    sim = Simulation(p)
    series = sim.run(progress=progress)
    return figures_of_summary(summarize(series, p, sim.derived, sim.status, sim.wall_time_s))


def _perturbed(params: SealParameters, factor: float) -> tuple[SealParameters, str]:
    """The realisation: the first of run-out, misalignment, speed that is not zero, scaled."""
    for name in ("rotor_runout", "static_misalignment", "shaft_speed"):
        value = getattr(params, name)
        if value != 0.0:
            return params.replace(**{name: value * factor}), name
    raise AssertionError("shaft_speed is never zero")


def check_convergence(
    params: SealParameters,
    summary: Mapping[str, Any] | None = None,
    window_tau: float = CHECK_WINDOW_TAU,
    realisations: int = 3,
    progress: Callable[[str, float], None] | None = None,
) -> dict[str, Any]:
    """The case at its level against the next finer level over the check window.

    ``summary``: the case's own summary, reused when its steady window is the check's (a run
    no longer than ``window_tau``); otherwise the case is rerun at its level over the window.
    ``realisations``: 1 (the finer level once) or 3 (also with one parameter changed by
    +-:data:`REALISATION_STEP`, to tell a sensitive or bistable case). ``progress(what,
    fraction)`` is called during the runs. Returns the report that ``summary.json`` holds as
    ``convergence_check`` (:func:`check_lines` prints it).
    """
    if realisations not in (1, 3):
        raise ParameterError(
            f"parameter 'realisations' = {realisations!r} is out of range: must be 1 or 3"
        )
    if not window_tau > 0.0:
        raise ParameterError(
            f"parameter 'window_tau' = {window_tau!r} is out of range: must be > 0 rad"
        )
    finer = finer_level(params.fidelity)
    tau = min(float(params.tau_end), float(window_tau))
    window = [0.5 * tau, tau]

    def stage(what: str) -> Callable[[float, float], None] | None:
        if progress is None:
            return None
        return lambda fraction, _t: progress(what, fraction)

    if summary is not None and list(summary.get("steady_window_tau", [])) == window:
        own = figures_of_summary(summary)
    else:
        own = _window_run(params, tau, stage(f"{params.fidelity} over tau {tau:g}"))
    runs = []
    varied = ""
    for k, factor in enumerate((1.0, 1.0 + REALISATION_STEP, 1.0 - REALISATION_STEP)):
        if k >= realisations:
            break
        p = params.replace(fidelity=finer)
        if factor != 1.0:
            p, varied = _perturbed(p, factor)
        fig = _window_run(p, tau, stage(f"{finer} realisation {k + 1}/{realisations}"))
        fig["factor"] = factor
        runs.append(fig)
    report: dict[str, Any] = {
        "level": params.fidelity,
        "finer_level": finer,
        "window_tau": window,
        "realisations": realisations,
        "varied_parameter": varied,
        "bounds": dict(
            zip(
                ("h_min_over_C0", "contact_force_rel", "contact_time_fraction"),
                CHECK_BOUNDS[params.fidelity],
                strict=True,
            )
        ),
        "run": own,
        "finer": runs,
    }
    report.update(judge_figures(own, runs, CHECK_BOUNDS[params.fidelity]))
    return report


def judge_figures(
    own: Mapping[str, Any],
    runs: Sequence[Mapping[str, Any]],
    bounds: tuple[float, float, float],
) -> dict[str, Any]:
    """A run's figures against those of the finer realisations ``runs``, within ``bounds``.

    Figures as in ``summary.json`` reduced by the check (keys h_min_min, h_min_max,
    contact_force_max, contact_force_mean, contact_time_fraction, orbit_class, return_error,
    F_cls, status); ``bounds`` = (h_min/C0, contact force relative, contact-time fraction).
    Returns finer_classes, bistable, floor, differences (against the first realisation),
    problems (as text), outside (the keys of the figures out of their bounds, and orbit_class)
    and converged. The convergence set (``bench/convergence_set.py``) and the tests
    judge the levels with this function.
    """
    dh, df, dctf = bounds
    ok_runs = [r for r in runs if "h_min_min" in r]
    classes = sorted({r["orbit_class"] for r in runs})
    # the same orbit up to the bounds: a class the finer runs' figures reach within them
    near = [_classes_within(r, bounds) for r in runs]
    allowed = set().union(*near)
    bistable = len(classes) > 1 and not set.intersection(*near)
    out: dict[str, Any] = {"finer_classes": classes, "bistable": bistable}
    problems: list[str] = []
    outside: list[str] = []
    diffs: dict[str, float] = {}
    if "h_min_min" not in own:
        problems.append(f"the run at its own level {own['status']}")
    if len(ok_runs) < len(runs):
        problems.append("a finer run failed: " + "; ".join(r["status"] for r in runs))
    out["floor"] = any(r["h_min_min"] < FLUID_GAP_FLOOR_FRACTION for r in ok_runs)
    if not problems:
        ref = ok_runs[0]
        for key, label in _FIGURES:
            lo = min(r[key] for r in ok_runs)
            hi = max(r[key] for r in ok_runs)
            if key.startswith("contact_force"):
                tol_lo, tol_hi = df * lo + 1e-3, df * hi + 1e-3
                diffs[key + "_rel"] = own[key] / ref[key] - 1.0 if ref[key] > 1e-3 else 0.0
            elif key == "contact_time_fraction":
                tol_lo = tol_hi = dctf
                diffs[key] = own[key] - ref[key]
            else:
                tol_lo = tol_hi = dh
                diffs[key + "_C0"] = own[key] - ref[key]
            held = key in _FLOOR_FIGURES or not out["floor"]
            if held and not lo - tol_lo <= own[key] <= hi + tol_hi:
                rng = f"{lo:.4g}" if lo == hi else f"{lo:.4g} to {hi:.4g}"
                problems.append(f"{label} {own[key]:.4g} against {rng}")
                outside.append(key)
        if own["orbit_class"] not in allowed:
            problems.append(f"orbit class {own['orbit_class']} against {', '.join(classes)}")
            outside.append("orbit_class")
    out["differences"] = diffs
    out["outside"] = outside
    out["problems"] = problems
    out["converged"] = not problems
    return out


def check_lines(report: Mapping[str, Any]) -> list[str]:
    """The report as lines for the terminal; the last one a warning when not converged."""
    lo, hi = report["window_tau"]
    n = report["realisations"]
    lines = [
        f"convergence check: {report['level']} against {report['finer_level']} over tau "
        f"{lo:g}-{hi:g}"
        + (f" ({n} realisations, {report['varied_parameter']} +-0.1 %)" if n > 1 else "")
    ]
    own = report["run"]
    ok_runs = [r for r in report["finer"] if "h_min_min" in r]
    if "h_min_min" in own and ok_runs:
        for key, label in _FIGURES:
            vals = [r[key] for r in ok_runs]
            rng = f"{vals[0]:.4g}" + (
                f" [{min(vals):.4g} to {max(vals):.4g}]" if len(vals) > 1 else ""
            )
            lines.append(f"  {label}: {own[key]:.4g} against {rng}")
        classes = ", ".join(r["orbit_class"] for r in report["finer"])
        lines.append(f"  orbit class: {own['orbit_class']} against {classes}")
    if report.get("floor"):
        lines.append(
            "  the finer runs reach the fluid-gap floor (the faces interpenetrate): h_min and "
            "the peak force are not converged there; judged on the mean force, the contact time "
            "and the orbit class"
        )
    if report["bistable"]:
        lines.append(
            "  the finer realisations end on different orbits (bistable): judged on the range"
        )
    b = report["bounds"]
    bounds = (
        f"bounds {b['h_min_over_C0']:g} C0, {100 * b['contact_force_rel']:g} %, "
        f"{b['contact_time_fraction']:g}"
    )
    if report["converged"]:
        lines.append(f"  converged: {report['level']} is within the {bounds}")
    else:
        lines.append(
            f"warning: {report['level']} is not converged for this case ({bounds}): "
            + "; ".join(report["problems"])
            + f"; run it at fidelity {report['finer_level']}"
        )
    return lines
