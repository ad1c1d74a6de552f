"""The fidelity levels against stored fine-run figures, the orbit class, the convergence check.

The stored figures (tests/data/convergence_fine.json, written by the command it names) are the
fine runs of the convergence set (docs/validation.md, "The convergence set": 256 graded lines x
16 radial film nodes x 16 contact nodes, ROS34PW2 at 1e-7, tau_end 3000, 256 samples per
revolution, statistics over the second half), each in one or three realisations (rotor run-out
x1, and x1.001, x0.999 where they were run). A level is held to their range by the rule of
``seal-rig simulate --check-convergence`` (``judge_figures``; reference h_min/C0 within 0.01,
contact forces within 5 %, contact time within 0.02; live 0.02 C0 and 10 %; the fine runs'
orbit class). The CI subset: a case of each kind the set holds (periodic no contact and light
contact, an aperiodic Sobol case in heavy contact, the tilt-free flat face's impact-rebound at
the fluid-gap floor), the seal that started the study (set 2 at 0.4 mrad coning: continuous
contact, which the 8 radial nodes of before turned into impact-rebound) and a floor case whose
contact band outruns the 32-line grid (Sobol case flat_tilt_free-3 at up to 11 mrad of relative
tilt: its mean contact force +12 % at reference and +42 % at live without the grid's
refinement, docs/validation.md "The grid refines itself where the contact band outruns it").
"""

import json
import math
import subprocess
import sys

import pytest

from seal_sim_pkg.app.convergence import (
    CHECK_BOUNDS,
    check_convergence,
    check_lines,
    figures_of_summary,
    finer_level,
    judge_figures,
)
from seal_sim_pkg.app.sweep import run_case
from seal_sim_pkg.core.analysis import (
    APERIODIC_RETURN_ERROR,
    IMPACT_CONTACT_TIME_FRACTION,
    orbit_class,
    summarize,
)
from seal_sim_pkg.core.params import ParameterError, SealParameters, load_parameter_file
from seal_sim_pkg.core.simulation import Simulation
from seal_sim_pkg.interface.files import preset_path

from conftest import REPO, preset

DATA = REPO / "tests" / "data" / "convergence_fine.json"


def _stored() -> dict:
    return json.loads(DATA.read_text())


def _case_params(case: dict, fidelity: str) -> SealParameters:
    over = dict(case["parameters"])
    values = {**load_parameter_file(preset_path(over.pop("preset"))), **over}
    n = float(values["shaft_speed"])
    window = _stored()["window"]
    values.update(
        tau_end=window["tau_end"],
        sample_rate=window["samples_per_revolution"] * n / (2.0 * math.pi),
        fidelity=fidelity,
    )
    return SealParameters.from_mapping(values)


def _subset() -> list[str]:
    return _stored()["ci_subset"]


@pytest.mark.validation
@pytest.mark.slow
@pytest.mark.parametrize("fidelity", ["reference", "live"])
@pytest.mark.parametrize("name", _subset())
def test_fidelity_levels_hold_their_bounds_against_the_stored_fine_runs(name, fidelity):
    case = _stored()["cases"][name]
    fine = case["fine"]
    # a bistable case is judged on the level's own three realisations (run-out x1, x1.001,
    # x0.999), each against the range and the classes of the fine realisations
    factors = [f["factor"] for f in fine] if case["bistable"] else [1.0]
    for factor in factors:
        p = _case_params(case, fidelity)
        p = p.replace(rotor_runout=p.rotor_runout * factor)
        sim = Simulation(p)
        s = summarize(sim.run(), p, sim.derived, sim.status, 1.0)
        verdict = judge_figures(figures_of_summary(s), fine, CHECK_BOUNDS[fidelity])
        assert verdict["converged"], (factor, verdict["problems"])


@pytest.mark.unit
def test_the_stored_fine_runs_name_their_command_and_numerics():
    doc = _stored()
    assert "bench/convergence_set.py" in doc["command"]
    num = doc["fine_numerics"]
    assert num["n_theta"] >= 256 and num["n_radial"] >= 16 and num["n_radial_contact"] >= 16
    assert num["rtol"] <= 1e-7 and num["atol"] <= 1e-7
    assert len(doc["cases"]) >= 40
    kinds = set()
    for name in doc["ci_subset"]:
        fine = doc["cases"][name]["fine"]
        factors = [f["factor"] for f in fine]
        assert factors[0] == 1.0 and set(factors) <= {1.0, 1.001, 0.999}, name
        kinds |= {f["orbit_class"] for f in fine}
    # the subset holds every orbit class, and the seal that 8 radial nodes put on another orbit
    assert kinds == {"periodic", "aperiodic", "impact_rebound"}
    assert "set2 coning 0.4 mrad" in doc["ci_subset"]
    # a floor case on which the levels hold only with the refined grid
    assert "flat_tilt_free-3" in doc["ci_subset"]
    assert len(doc["cases"]["set2 coning 0.4 mrad"]["fine"]) == 3


@pytest.mark.unit
def test_the_judge_holds_a_run_to_the_range_of_the_realisations():
    fine = [
        {
            "status": "ok",
            "h_min_min": h,
            "h_min_max": 0.5,
            "contact_force_max": 20.0,
            "contact_force_mean": 4.0,
            "contact_time_fraction": 1.0,
            "orbit_class": "periodic",
            "return_error": 1e-4,
            "F_cls": 700.0,
        }
        for h in (0.30, 0.31, 0.32)
    ]
    bounds = CHECK_BOUNDS["reference"]
    assert judge_figures(fine[0] | {"h_min_min": 0.329}, fine, bounds)["converged"]
    out = judge_figures(fine[0] | {"h_min_min": 0.331}, fine, bounds)
    assert out["outside"] == ["h_min_min"] and not out["converged"]
    out = judge_figures(fine[0] | {"contact_force_mean": 4.3}, fine, bounds)
    assert out["outside"] == ["contact_force_mean"]
    # heavy impacts off the rotor: another orbit class than the fine runs' continuous contact
    heavy = [f | {"contact_force_max": 400.0} for f in fine]
    impacts = {"contact_time_fraction": 0.5, "orbit_class": "impact_rebound"}
    out = judge_figures(heavy[0] | impacts, heavy, bounds)
    assert out["outside"] == ["contact_time_fraction", "orbit_class"]
    # fine realisations on both sides of a class threshold admit both classes
    near = [heavy[0] | {"contact_time_fraction": 0.91}, heavy[1] | impacts, heavy[2]]
    assert judge_figures(heavy[0] | {"contact_time_fraction": 0.89} | impacts, near, bounds)[
        "converged"
    ]


def _summary(**over):
    s = {
        "status": "ok",
        "derived": {"F_cls": 700.0},
        "contact_force_max_N": 10.0,
        "contact_time_fraction": 1.0,
        "poincare": {"return_error_rel": 0.001},
    }
    for k, v in over.items():
        if k == "return_error":
            s["poincare"] = {"return_error_rel": v}
        else:
            s[k] = v
    return s


@pytest.mark.unit
def test_orbit_class_names_periodic_aperiodic_and_impact_rebound_motion():
    assert orbit_class(_summary()) == "periodic"
    assert orbit_class(_summary(contact_force_max_N=0.0, contact_time_fraction=0.0)) == "periodic"
    assert orbit_class(_summary(return_error=2 * APERIODIC_RETURN_ERROR)) == "aperiodic"
    # heavy impacts with the face off the rotor between them, periodic or not
    impacts = {"contact_force_max_N": 300.0, "contact_time_fraction": 0.5}
    assert orbit_class(_summary(**impacts)) == "impact_rebound"
    assert orbit_class(_summary(**impacts, return_error=0.2)) == "impact_rebound"
    # heavy but continuous contact is not impact-rebound; light intermittent contact neither
    assert orbit_class(_summary(contact_force_max_N=300.0)) == "periodic"
    just = IMPACT_CONTACT_TIME_FRACTION
    assert orbit_class(_summary(contact_force_max_N=300.0, contact_time_fraction=just)) == (
        "periodic"
    )
    assert orbit_class(_summary(contact_force_max_N=50.0, contact_time_fraction=0.5)) == (
        "periodic"
    )
    assert orbit_class({"status": "failed: step size too small", "derived": {}}) == "failed"


@pytest.mark.unit
def test_the_summary_holds_the_orbit_class():
    p = preset("set1_light_contact", tau_end=60.0)
    sim = Simulation(p)
    s = summarize(sim.run(), p, sim.derived, sim.status, 1.0)
    assert s["orbit_class"] == orbit_class(s)


@pytest.mark.unit
def test_each_level_is_checked_against_the_next_finer_one():
    assert finer_level("live") == "reference"
    assert finer_level("reference") == "fine"
    assert finer_level("custom") == "fine"
    with pytest.raises(ParameterError, match="'fidelity' = 'fine' is the finest level"):
        finer_level("fine")


@pytest.mark.unit
def test_the_check_reports_a_converged_case():
    p = preset("set1_light_contact", tau_end=120.0)
    rep = check_convergence(p, window_tau=120.0, realisations=1)
    assert (rep["level"], rep["finer_level"], rep["window_tau"]) == ("live", "reference", [60, 120])
    assert rep["converged"], rep["problems"]
    assert rep["run"]["orbit_class"] == rep["finer"][0]["orbit_class"]
    assert abs(rep["differences"]["h_min_min_C0"]) < 0.02
    assert "converged" in check_lines(rep)[-1]


@pytest.mark.unit
def test_the_check_warns_where_the_level_is_not_converged():
    # a deliberately coarse grid: 8 uniform lines and 2 radial nodes on set 2's heavy contact
    p = preset(
        "set2_heavy_contact",
        tau_end=150.0,
        fidelity="custom",
        n_theta=8,
        theta_grading=1.0,
        theta_grading_tilt=0.0,
        n_radial=2,
        n_radial_contact=2,
        rtol=1e-3,
        atol=1e-3,
    )
    rep = check_convergence(p, window_tau=150.0, realisations=1)
    assert rep["finer_level"] == "fine"
    assert not rep["converged"]
    assert rep["problems"]
    assert check_lines(rep)[-1].startswith("warning: custom is not converged for this case")


@pytest.mark.unit
def test_the_check_reuses_the_summary_of_a_run_as_long_as_its_window():
    p = preset("set1_light_contact", tau_end=80.0)
    sim = Simulation(p)
    s = summarize(sim.run(), p, sim.derived, sim.status, 1.0)
    rep = check_convergence(p, s, window_tau=3000.0, realisations=1)
    assert rep["window_tau"] == [40.0, 80.0]
    assert rep["run"]["h_min_min"] == s["h_min_over_C0"]["min"]
    with pytest.raises(ParameterError, match="'realisations' = 2"):
        check_convergence(p, realisations=2)


@pytest.mark.unit
def test_a_sweep_case_records_its_convergence_check():
    values = preset("set1_light_contact", tau_end=100.0).as_dict()
    rec = run_case(values, 0, "k", check_convergence=True)
    assert rec["status"] == "ok"
    assert rec["convergence_check.finer_level"] == "reference"
    assert isinstance(rec["convergence_check.converged"], bool)
    assert isinstance(rec["convergence_check.problems"], str)
    assert "convergence_check.differences.h_min_min_C0" in rec


@pytest.mark.unit
def test_simulate_check_convergence_writes_the_report_and_refuses_the_finest_level(tmp_path):
    def cli(*args):
        return subprocess.run(
            [
                sys.executable,
                "-m",
                "seal_sim_pkg.app.cli",
                "simulate",
                "set1_light_contact",
                "--tau-end",
                "100",
                "--no-plots",
                "--quiet",
                *args,
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )

    r = cli("--out", str(tmp_path / "a"), "--check-convergence", "--check-realisations", "1")
    assert r.returncode == 0, r.stderr
    assert "convergence check: live against reference over tau 50-100" in r.stdout
    rep = json.loads((tmp_path / "a" / "summary.json").read_text())["convergence_check"]
    assert rep["finer_level"] == "reference" and "converged" in rep
    r = cli("--out", str(tmp_path / "b"), "--set", "fidelity=fine", "--check-convergence")
    assert r.returncode == 2
    assert "'fidelity' = 'fine' is the finest level" in r.stderr
    assert not (tmp_path / "b" / "summary.json").exists()
