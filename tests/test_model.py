"""The numpy model against closed forms, and its compiled twin against it."""

import math

import numpy as np
import pytest

from seal_sim_pkg import kernels, model
from seal_sim_pkg.params import SealParameters
from conftest import preset


def _states(p, rng, count=6):
    """Plausible states near the operating point, some in contact."""
    out = []
    for _ in range(count):
        y = model.initial_state(p)
        y[6] = rng.uniform(0, 2 * math.pi)
        rel = rng.uniform(0, 1.2e-4)
        ang = rng.uniform(0, 2 * math.pi)
        y[0] = p.rotor_runout * math.cos(y[6]) + rel * math.cos(ang)
        y[1] = p.rotor_runout * math.sin(y[6]) + rel * math.sin(ang)
        y[2] = rng.uniform(-2.5e-6, 1e-6)
        y[3:6] = rng.normal(0, [0.2, 0.2, 2e-4])
        out.append(y)
    return out


def _eval(setup, y, jac=True):
    s = setup
    return kernels.eval_rhs(s.const, s.table_coeffs, y, s.fluid_table,
                            s.contact_nodes, s.contact_weights, s.n_theta, jac)


@pytest.mark.parametrize("name", ["set1_light_contact", "set2_heavy_contact", "set1_flat_face"])
def test_compiled_twin_equals_numpy_model(name):
    p = preset(name, fidelity="reference")
    setup = model.setup_model(p)
    rng = np.random.default_rng(7)
    for y in _states(p, rng):
        total, contact = model.forces(setup, y)
        dy, _, tot_c, con_c = _eval(setup, y, jac=False)
        np.testing.assert_allclose(tot_c, total, rtol=1e-11, atol=1e-12 * np.abs(total).max())
        np.testing.assert_allclose(con_c, contact, rtol=1e-11, atol=1e-9)
        np.testing.assert_allclose(dy, model.rhs(setup, y), rtol=1e-11, atol=1e-9)


def test_some_sampled_states_are_in_contact():
    p = preset("set1_light_contact", fidelity="reference")
    setup = model.setup_model(p)
    contact = [model.forces(setup, y)[1][2] for y in _states(p, np.random.default_rng(7))]
    assert max(contact) > 1.0 and min(contact) < 1e-2


def test_analytic_jacobian_matches_finite_differences():
    # a fine theta grid, where the omitted grid-shift term (below) is negligible
    p = preset("set2_heavy_contact", fidelity="custom", n_theta=512, n_radial=6, n_radial_contact=8)
    setup = model.setup_model(p)
    scale = np.array([1e-4, 1e-4, 1e-6, 0.1, 0.1, 1e-4, 1.0, 1.0])
    for y in _states(p, np.random.default_rng(3), 4):
        _, jac, _, _ = _eval(setup, y)
        fd = np.zeros((8, 8))
        for k in range(8):
            e = np.zeros(8)
            e[k] = 1e-5 * scale[k]
            fd[:, k] = (_eval(setup, y + e, False)[0] - _eval(setup, y - e, False)[0]) / (2 * e[k])
        # rows 3-5 carry the loads; the Jacobian omits only the tiny derivative of the
        # quadrature with respect to the film-aligned grid shift (see kernels.py)
        for row in range(3, 6):
            ref = np.abs(fd[row]).max()
            np.testing.assert_allclose(jac[row], fd[row], atol=2e-3 * ref)
        np.testing.assert_allclose(jac[[0, 1, 2, 6, 7]], fd[[0, 1, 2, 6, 7]], rtol=1e-7, atol=1e-7)


def test_contact_rate_matches_finite_differences_along_the_motion():
    """d(contact loads)/dt of kernels.contact_end (dense output of the sampled contact) against
    central differences of the contact loads along y' (fine theta grid, as above)."""
    p = preset("set2_heavy_contact", fidelity="custom", n_theta=512, n_radial=6, n_radial_contact=8)
    s = model.setup_model(p)
    checked = 0
    for y in _states(p, np.random.default_rng(11), 12):
        f = _eval(s, y, False)[0]
        end = kernels.eval_contact_end(s.const, s.table_coeffs, y, s.contact_nodes, s.contact_weights, s.n_theta)
        if end[2] < 1.0:
            continue
        dt = 1e-7 * 2 * math.pi / p.shaft_speed
        plus = kernels.eval_contact_end(s.const, s.table_coeffs, y + dt * f, s.contact_nodes, s.contact_weights, s.n_theta)
        minus = kernels.eval_contact_end(s.const, s.table_coeffs, y - dt * f, s.contact_nodes, s.contact_weights, s.n_theta)
        fd = (plus[:3] - minus[:3]) / (2 * dt)
        np.testing.assert_allclose(end[:3], model.forces(s, y)[1], rtol=1e-11, atol=1e-9)
        np.testing.assert_allclose(end[3:], fd, atol=2e-3 * np.abs(fd).max())
        checked += 1
    assert checked >= 3


def test_exact_minimum_film_thickness_equals_dense_grid_minimum(set1):
    setup = model.setup_model(set1)
    for y in _states(set1, np.random.default_rng(11)):
        th = np.linspace(0, 2 * math.pi, 20001)[:, None]
        r = np.linspace(set1.inner_radius, set1.outer_radius, 201)[None, :]
        h, _, _ = model.film_geometry(setup.const, y, r, th)
        hmin, inner = model.minimum_film_thickness(setup.const, y)
        assert hmin == pytest.approx(h.min(), abs=1e-6 * set1.clearance)
        iy = np.unravel_index(np.argmin(h), h.shape)[1]
        assert inner == (iy == 0)


def test_axisymmetric_film_carries_the_closing_force(set1):
    """At zero relative tilt, rest and the set point, Eq. 16 balances Eq. 17 (F_o(C0) = F_cls)."""
    p = set1.replace(fidelity="reference", rotor_runout=0.0)  # no run-out: no squeeze or wedge at rest
    setup = model.setup_model(p)
    y = model.initial_state(p)
    total, contact = model.forces(setup, y)
    assert contact[2] < 1e-2
    assert total[2] == pytest.approx(setup.derived.closing_force, rel=1e-6)
    assert abs(total[0]) < 1e-9 and abs(total[1]) < 1e-9


def test_squeeze_film_pressure_matches_closed_form():
    """Pure squeeze (no tilt, no rotation): Eq. 18 integrates to -2 pi mu u_z' int (r_o-r)(r-r_i) r dr / h^3 ... times 6."""
    p = SealParameters(coning=0.0, rotor_runout=0.0, static_misalignment=0.0, fidelity="reference")
    setup = model.setup_model(p)
    y = model.initial_state(p)
    y[5] = -1e-4  # closing at 0.1 mm/s
    y[7] = 1e-9  # no wedge term
    total, _ = model.forces(setup, y)
    ri, ro, h = p.inner_radius, p.outer_radius, p.clearance
    # int_ri^ro (ro - r)(r - ri) r dr = (ro-ri)^3 (ro+ri)/12
    squeeze = 2 * math.pi * 6 * p.viscosity * 1e-4 / h ** 3 * (ro - ri) ** 3 * (ro + ri) / 12
    static = 2 * math.pi * (p.outer_pressure * (ro ** 2 - ri ** 2) / 2
                            - (p.outer_pressure - p.inner_pressure) * ((ro ** 3 - ri ** 3) / 3 - ri * (ro ** 2 - ri ** 2) / 2) / (ro - ri)
                            - 0.0)
    # flat face: P_s linear from P_i to P_o
    lin = 2 * math.pi * (p.inner_pressure * (ro ** 2 - ri ** 2) / 2
                         + (p.outer_pressure - p.inner_pressure) * ((ro ** 3 - ri ** 3) / 3 - ri * (ro ** 2 - ri ** 2) / 2) / (ro - ri))
    assert total[2] == pytest.approx(lin + squeeze, rel=1e-9)
    assert static != 0.0
