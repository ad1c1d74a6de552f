"""The graded circumferential grid (model.theta_quadrature) and its effect on the loads."""

import math

import numpy as np
import pytest

from seal_sim_pkg.core import kernels, model

from conftest import plausible_states, preset

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("n", [8, 24, 32, 33, 128])
@pytest.mark.parametrize("eps", [1.0, 0.5, 0.25, 0.1])
def test_nodes_start_on_the_thinnest_line_and_weights_sum_to_two_pi(n, eps):
    phi, w = model.theta_quadrature(n, eps)
    assert phi[0] == 0.0
    assert np.all(np.diff(phi) > 0) and phi[-1] < 2 * math.pi
    assert w.sum() == pytest.approx(2 * math.pi, rel=1e-14)
    if eps == 1.0:  # the uniform rule
        np.testing.assert_allclose(phi, 2 * math.pi * np.arange(n) / n, atol=1e-15)
        np.testing.assert_allclose(w, 2 * math.pi / n, rtol=1e-14)
    else:  # tan(phi / 2) = eps tan(u / 2): spacing eps x uniform at the thinnest line
        assert phi[1] == pytest.approx(2 * math.atan(eps * math.tan(math.pi / n)), rel=1e-14)
        assert w.argmax() == n // 2 if n % 2 == 0 else True
        if n % 2 == 0:  # weight eps (d phi / d u) at the thinnest line, 1/eps opposite
            assert w[n // 2] / w[0] == pytest.approx(1 / eps**2, rel=1e-12)
        assert np.all(w > 0)


def test_graded_rule_integrates_smooth_and_peaked_functions():
    """Spectral for a smooth periodic function; far better than uniform for a narrow peak."""
    for eps in (1.0, 0.25):
        phi, w = model.theta_quadrature(64, eps)
        # int exp(cos phi) over the period = 2 pi I0(1)
        assert np.sum(w * np.exp(np.cos(phi))) == pytest.approx(2 * math.pi * 1.2660658777520082)
    width = 0.04  # a contact peak on the thinnest line (the flat face has ~0.04 rad)
    exact = math.sqrt(2 * math.pi) * width
    errs = {}
    for eps in (1.0, 0.25):
        phi, w = model.theta_quadrature(32, eps)
        d = (phi + math.pi) % (2 * math.pi) - math.pi
        errs[eps] = abs(np.sum(w * np.exp(-0.5 * (d / width) ** 2)) / exact - 1)
    assert errs[1.0] > 0.5 and errs[0.25] < 1e-5


def test_grading_follows_the_relative_tilt():
    """Uniform at zero tilt, theta_grading at large tilt, smooth and monotone in between."""
    p = preset("set1_light_contact", fidelity="reference")
    c = model.setup_model(p).const
    scale = p.surface_sigma / p.outer_radius  # the tilt that moves the edge by sigma
    g = np.concatenate(([0.0], np.geomspace(1e-3, 1e4, 400))) * scale
    eps = np.array([model.grid_grading(c, x) for x in g])
    assert eps[0] == 1.0
    assert np.all(np.diff(eps) < 0)
    assert eps[-1] == pytest.approx(0.25, rel=1e-3)
    # lambda = 4: half-way (in 1/eps^2) at r_o g = 4 sigma; set 1 (r_o g ~ 5 sigma) about 0.67
    assert model.grid_grading(c, 5 * scale) == pytest.approx(0.67, abs=0.01)
    # the fixed grading of 'custom' without theta_grading_tilt
    fixed = model.setup_model(p.replace(fidelity="custom", theta_grading=0.3)).const
    assert model.grid_grading(fixed, 1e-2) == model.grid_grading(fixed, 0.0) == 0.3


def test_kernel_loads_on_the_uniform_grid_equal_the_numpy_model():
    p = preset("set1_flat_face", fidelity="custom", n_theta=32, theta_grading=1.0)
    s = model.setup_model(p)
    for y in plausible_states(p, np.random.default_rng(12)):
        total, contact = model.forces(s, y)
        _, _, tot, con = kernels.eval_rhs(s.kernel_arrays(), y, False)
        np.testing.assert_allclose(tot, total, rtol=1e-11, atol=1e-12 * np.abs(total).max())
        np.testing.assert_allclose(con, contact, rtol=1e-11, atol=1e-9)


def test_graded_32_lines_give_the_loads_of_a_fine_grid_in_heavy_contact():
    """At heavy-contact states of the flat face (relative tilt 5 mrad: the contact patch spans
    ~0.04 rad), 32 graded lines carry the contact force of 1024 uniform lines to 1 %, 32 uniform
    lines miss it by far more."""
    p = preset("set1_flat_face", fidelity="custom", n_radial=8, n_radial_contact=16)
    rng = np.random.default_rng(3)
    errors = {1.0: [], 0.25: []}
    fine = model.setup_model(p.replace(n_theta=1024))
    for _ in range(6):
        y = model.initial_state(p)
        y[6] = rng.uniform(0, 2 * math.pi)
        ang = rng.uniform(0, 2 * math.pi)
        y[0] = p.rotor_runout * math.cos(y[6]) + 5e-3 * math.cos(ang)
        y[1] = p.rotor_runout * math.sin(y[6]) + 5e-3 * math.sin(ang)
        # thinnest film 1.2 sigma: h_min = C0 + u_z - r_o g (flat face, outer radius)
        y[2] = 1.2 * p.surface_sigma - p.clearance + p.outer_radius * 5e-3
        ref = model.forces(fine, y)[1][2]
        assert ref > 50.0
        for eps in errors:
            s = model.setup_model(p.replace(n_theta=32, theta_grading=eps))
            errors[eps].append(abs(model.forces(s, y)[1][2] / ref - 1))
    assert max(errors[0.25]) < 0.01
    assert max(errors[1.0]) > 0.1
