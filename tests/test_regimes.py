"""The paper's regimes at reference fidelity, each on the summary of a settled run (Figs. 5-8)."""

import numpy as np
import pytest

from seal_sim_pkg.core.analysis import summarize
from seal_sim_pkg.core.simulation import Simulation

from conftest import preset

pytestmark = pytest.mark.validation


def _summary(name, tau_end, **over):
    p = preset(name, fidelity="reference", tau_end=tau_end, **over)
    sim = Simulation(p)
    s = sim.run()
    return summarize(s, p, sim.derived, sim.status, sim.wall_time_s)


@pytest.fixture(scope="module")
def light():
    return _summary("set1_light_contact", 1500.0)


@pytest.fixture(scope="module")
def no_contact():
    return _summary("set1_no_contact", 1500.0)


def test_set1_reaches_light_contact(light):
    assert light["status"] == "ok"
    assert light["contact_force_max_N"] > 1.0
    assert light["h_min_over_sigma_min"] < 4.0
    # light: the film carries the seal; contact is a small part of the ~700 N closing force
    assert light["contact_force_max_N"] < 0.1 * 720.0
    # period-2 motion (half-frequency whirl): the Poincare points return every 2 revolutions
    assert light["poincare"]["best_period_revs"] == 2
    assert light["poincare"]["return_error_rel"] < 0.02


def test_set1_with_smooth_surface_has_no_contact(no_contact):
    assert no_contact["status"] == "ok"
    assert no_contact["contact_force_max_N"] < 1e-3
    assert no_contact["contact_time_fraction"] == 0.0
    assert no_contact["h_min_over_sigma_min"] > 10.0


def test_light_and_no_contact_spectra_are_alike(light, no_contact):
    """Fig. 5(b): practically indistinguishable spectra.

    Both have the synchronous line and the half-frequency whirl.
    """
    for s in (light, no_contact):
        orders = [round(pk["order"], 1) for pk in s["spectrum_peaks"][:3]]
        assert 1.0 in orders and 0.5 in orders
    a = light["spectrum_peaks"][0]
    b = no_contact["spectrum_peaks"][0]
    assert a["order"] == pytest.approx(b["order"], abs=0.02)
    assert a["amplitude_rad"] == pytest.approx(b["amplitude_rad"], rel=0.2)


def test_set2_gives_heavy_aperiodic_contact():
    s = _summary("set2_heavy_contact", 3000.0)
    assert s["status"] == "ok"
    assert s["contact_time_fraction"] > 0.2
    assert s["contact_force_max_N"] > 50.0
    big = [
        pk
        for pk in s["spectrum_peaks"]
        if pk["amplitude_rad"] > 0.01 * s["spectrum_peaks"][0]["amplitude_rad"]
    ]
    assert len(big) >= 6  # many harmonics
    # scattered Poincare points: no period up to 8 revolutions returns within 5 % of the orbit
    assert s["poincare"]["return_error_rel"] > 0.05
    assert s["poincare"]["distinct_fraction"] > 0.2
    assert s["regime"] == "heavy_contact"


def test_flat_face_loses_stability_into_violent_contact():
    s = _summary("set1_flat_face", 1500.0)
    assert s["status"] == "ok"
    assert s["h_min_over_sigma_min"] < 1.5
    assert s["contact_force_max_N"] > 50.0
    assert s["contact_time_fraction"] > 0.9
    assert s["regime"] == "film_lost"


def _flat_face_run(name):
    p = preset(name, fidelity="reference", tau_end=1500.0)
    sim = Simulation(p)
    s = sim.run()
    assert sim.status == "ok"
    return s.t * p.shaft_speed, s.h_min / p.clearance, s.contact_f_z


def test_tilt_free_flat_face_is_quiet_then_impacts_and_rebounds():
    """Fig. 8 with the tilt-free film (docs/validation.md): no contact indicator for a long quiet
    phase, then a violent impact-rebound cycle with h_min temporarily far above C0."""
    tau, h, f = _flat_face_run("set1_flat_face_paper")
    quiet = tau < 150.0
    assert f[quiet].max() < 1.0
    assert h[quiet].min() > 0.5
    impacts = np.nonzero(f > 1e3)[0]
    assert impacts.size, "no impact above 1 kN before tau = 1500"
    after = tau > tau[impacts[0]]
    assert h[after].max() > 2.0  # the rebound
    assert np.count_nonzero(np.diff((f > 1e3).astype(int)) == 1) >= 10  # a cycle, not one event


def test_narrow_seal_flat_face_loses_its_film_within_tens_of_revolutions():
    """The default reading (unchanged): contact from tau ~ 25 on, no impact-rebound above C0."""
    tau, h, f = _flat_face_run("set1_flat_face")
    assert f[tau < 150.0].max() > 50.0
    assert f.max() < 1e3
    assert h[tau > 500.0].max() < 1.0


def test_each_figure_of_the_paper_gets_its_regime_label(light, no_contact):
    """The regime labels of docs/sweeps.md on the paper's cases (Fig. 7, Fig. 8 above)."""
    assert light["regime"] == "light_contact"
    assert no_contact["regime"] == "no_contact"
