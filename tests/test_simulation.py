"""The integrator and the chunked simulation: correctness, chunk independence, failures."""

import numpy as np
import pytest

from seal_sim_pkg.core import kernels
from seal_sim_pkg.core.model import C_BETA, C_MU
from seal_sim_pkg.core.params import UNIFORM_GRID_SETTINGS
from seal_sim_pkg.core.simulation import Simulation

from conftest import preset

pytestmark = pytest.mark.unit


def _custom(name, rtol, **over):
    return preset(
        name,
        fidelity="custom",
        n_theta=32,
        n_radial=5,
        n_radial_contact=6,
        rtol=rtol,
        atol=rtol,
        **over,
    )


def test_chunked_advance_gives_exactly_the_samples_of_one_run():
    p = preset("set2_heavy_contact", tau_end=400.0)
    whole = Simulation(p).run(chunk_s=1.0)
    sim = Simulation(p)
    rng = np.random.default_rng(5)
    parts, t = [], 0.0
    t_end = p.tau_end / p.shaft_speed
    while t < t_end:
        t = min(t_end, t + rng.uniform(1e-5, 0.02))
        parts.append(sim.advance(t).data)
    chunked = np.concatenate(parts)
    assert chunked.shape == whole.data.shape
    np.testing.assert_array_equal(chunked, whole.data)
    # uniform sample clock, no gap
    np.testing.assert_allclose(np.diff(chunked[:, 0]), 1.0 / p.sample_rate, rtol=1e-9)


@pytest.mark.parametrize("name", ["set1_light_contact", "set2_heavy_contact"])
def test_sampled_contact_loads_match_the_loads_at_the_sampled_state(name):
    """Contact columns are interpolated in time between steps (kernels._sample_row); at live
    fidelity they must equal the contact loads evaluated afresh at each sampled state."""
    p = preset(name, fidelity="live")
    sim = Simulation(p)
    sim.run(tau_end=600.0)
    s = sim.run(tau_end=700.0)
    exact = np.array([kernels.eval_contact_end(sim.arrays, row[1:9].copy())[:3] for row in s.data])
    assert exact[:, 2].max() > 5.0  # in contact
    # measured: F_z within 0.08 % of its peak, the moments (which change sign through an
    # impact) within 0.6 %
    for col, k, bound in (
        ("contact_f_z", 2, 2e-3),
        ("contact_m_xi", 0, 1e-2),
        ("contact_m_eta", 1, 1e-2),
    ):
        peak = np.abs(exact[:, k]).max()
        np.testing.assert_allclose(getattr(s, col), exact[:, k], atol=bound * peak, err_msg=col)
    assert s.contact_f_z.min() >= 0.0
    assert abs(s.contact_f_z.mean() / exact[:, 2].mean() - 1.0) < 1e-3


def test_error_falls_with_tolerance():
    """Tolerance convergence: h_min error against a tight run shrinks as rtol is tightened."""
    tau = 60.0
    tight = Simulation(_custom("set1_light_contact", 1e-9, tau_end=tau)).run()
    errs = []
    for rtol in (1e-3, 1e-4, 1e-5):
        s = Simulation(_custom("set1_light_contact", rtol, tau_end=tau)).run()
        errs.append(np.max(np.abs(s.h_min - tight.h_min)))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-3 * 5e-6


def test_solver_failure_ends_the_run_with_a_status_and_no_nan_samples():
    p = preset("set1_light_contact", tau_end=300.0)
    sim = Simulation(p)
    first = sim.advance(0.05)
    sim.const[C_MU] = float("nan")  # a broken model input discovered mid-run
    rest = sim.run()
    assert sim.failed and sim.status.startswith("failed: ")
    assert "t = " in sim.status
    data = np.concatenate([first.data, rest.data])
    assert np.all(np.isfinite(data))
    assert data[-1, 0] <= 0.05 + 1e-3
    # a failed simulation stays failed and emits nothing more
    assert len(sim.advance(0.2)) == 0


def test_reset_restores_the_initial_state_and_reproduces_the_run():
    p = preset("set1_light_contact", tau_end=100.0)
    sim = Simulation(p)
    a = sim.run().data
    sim.reset()
    b = sim.run().data
    np.testing.assert_array_equal(a, b)


def test_probes_see_the_gap_of_eq_12():
    p = preset("set1_light_contact", tau_end=50.0)
    sim = Simulation(p, probe_angles_deg=(0.0, 90.0), probe_radius_m=0.035)
    s = sim.run()
    a = s.gamma_xi - p.rotor_runout * np.cos(s.shaft_angle)
    b = s.gamma_eta - p.rotor_runout * np.sin(s.shaft_angle)
    base = p.clearance + s.u_z + p.coning * (0.035 - p.inner_radius)
    np.testing.assert_allclose(s.probes[:, 0], base - 0.035 * b, rtol=1e-12)
    np.testing.assert_allclose(s.probes[:, 1], base + 0.035 * a, rtol=1e-12)
    assert np.all(s.probes.min(axis=1) >= s.h_min - 1e-15)


def test_probe_radius_outside_the_dam_is_refused(set1):
    with pytest.raises(ValueError, match="probe_radius"):
        Simulation(set1, probe_radius_m=0.05)


def test_speed_ramp_reaches_the_target_exactly():
    p = preset("set1_light_contact", tau_end=10.0)
    sim = Simulation(p)
    sim.advance(0.01)
    t_start = sim.ws[kernels.W_T1]  # a change applies from the end of the current step
    sim.set_controls(shaft_speed=1200.0, speed_ramp_rate=20000.0)  # 10 ms ramp
    s = sim.advance(0.05)
    assert not sim.failed
    n = s.shaft_speed
    assert n[0] == pytest.approx(1000.0, rel=1e-12) and n[-1] == pytest.approx(
        1200.0, rel=1e-12
    )  # Hermite output: exact to rounding
    k = np.searchsorted(s.t, t_start + 0.005)
    assert n[k] == pytest.approx(1000.0 + 20000.0 * (s.t[k] - t_start), rel=1e-9)
    np.testing.assert_allclose(n[s.t >= t_start + 0.01 + 1e-9], 1200.0, rtol=1e-12)


def test_coning_change_is_refused_for_the_tilt_free_film():
    """tilt_free is a flat-face reading of Eq. 15: a run-time coning change is refused, the run
    goes on unchanged."""
    sim = Simulation(preset("set1_flat_face_paper", tau_end=10.0))
    sim.advance(0.002)
    with pytest.raises(ValueError, match="hydrostatic_model"):
        sim.set_controls(coning=1e-4)
    assert sim.params.coning == 0.0 and sim.const[C_BETA] == 0.0
    sim.set_controls(rotor_runout=1.9e-3)  # other controls still apply
    sim.advance(0.004)
    assert not sim.failed


#: h_min (m) at five samples of a tau = 20 run of each default preset, recorded with the tree
#: before ``hydrostatic_model`` existed (same machine, numba cache warm), with the fidelity levels
#: of then: the uniform 32-line grids of ``UNIFORM_GRID_SETTINGS``.
RECORDED_H_MIN = {
    ("set1_light_contact", "live"): (
        [81, 163, 245, 327, 409],
        [
            4.973440471636725e-06,
            5.875894923037902e-06,
            4.309924159203439e-06,
            4.44822486888737e-06,
            5.47327190751978e-06,
        ],
    ),
    ("set1_light_contact", "reference"): (
        [81, 163, 245, 327, 409],
        [
            4.974908713579983e-06,
            5.8783546853625675e-06,
            4.3056599280850044e-06,
            4.450404724440163e-06,
            5.4767059176119015e-06,
        ],
    ),
    ("set1_no_contact", "live"): (
        [81, 163, 245, 327, 409],
        [
            4.973440368251707e-06,
            5.8758948045118715e-06,
            4.3099239745775985e-06,
            4.448223112349884e-06,
            5.473268729288192e-06,
        ],
    ),
    ("set1_no_contact", "reference"): (
        [81, 163, 245, 327, 409],
        [
            4.974908605650408e-06,
            5.878354639311874e-06,
            4.305659726233011e-06,
            4.450402946418107e-06,
            5.47670280327859e-06,
        ],
    ),
    ("set2_heavy_contact", "live"): (
        [40, 81, 122, 163, 204],
        [
            4.218569774185951e-06,
            4.5286824708599626e-06,
            4.832845555485269e-06,
            4.297470433367516e-06,
            5.035867250544719e-06,
        ],
    ),
    ("set2_heavy_contact", "reference"): (
        [40, 81, 122, 163, 204],
        [
            4.239185726397446e-06,
            4.513794494942589e-06,
            4.8953591022725335e-06,
            4.363204045607822e-06,
            5.165200550166486e-06,
        ],
    ),
    ("set1_flat_face", "live"): (
        [81, 163, 245, 327, 409],
        [
            4.119747499888943e-06,
            5.526948880698078e-06,
            2.9741101865038994e-06,
            3.1128618892397328e-06,
            4.973066458668682e-06,
        ],
    ),
    ("set1_flat_face", "reference"): (
        [81, 163, 245, 327, 409],
        [
            4.1179784312697965e-06,
            5.535646781324623e-06,
            2.9671550023639067e-06,
            3.0950624199346064e-06,
            4.956353129438399e-06,
        ],
    ),
}


@pytest.mark.parametrize("name, fidelity", sorted(RECORDED_H_MIN))
def test_default_presets_reproduce_the_samples_recorded_before_the_hydrostatic_option(
    name, fidelity
):
    """The default reading of Eq. 15 is the code path of before: same samples to 1e-8 C0.

    Not bit for bit: the compiled integrator is reproducible run to run, but a fresh compile and a
    cached one of the same source already differ in the last bits (fastmath; 1e-13 - 6e-11 C0 of
    h_min over these runs), and so does the tree with the option (same size). Run with the
    uniform grids the fidelity levels had then (the graded grid of now changes the samples:
    docs/validation.md, "Convergence").
    """
    p = preset(name, fidelity="custom", tau_end=20.0, **UNIFORM_GRID_SETTINGS[fidelity])
    assert p.hydrostatic_model == "narrow_seal"
    s = Simulation(p).run()
    idx, h = RECORDED_H_MIN[(name, fidelity)]
    np.testing.assert_allclose(s.h_min[idx], h, rtol=0.0, atol=1e-8 * p.clearance)
