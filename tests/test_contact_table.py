"""The contact table's vectorised quadrature and splines against scipy's adaptive ones."""

import math
import time

import numpy as np
import pytest
from scipy import integrate
from scipy.interpolate import CubicSpline

from seal_sim_pkg.core import contact
from seal_sim_pkg.core.params import derive, opening_force_at_rest, static_pressure

from conftest import preset

pytestmark = pytest.mark.unit

PRESETS = ["set1_light_contact", "set1_no_contact", "set2_heavy_contact", "set1_flat_face"]


@pytest.mark.parametrize("name", PRESETS)
def test_eq26_rule_equals_adaptive_quadrature(name):
    """The fixed rule against scipy quad (epsrel 1e-11) across the table, h < 0 included."""
    p = preset(name)
    d = derive(p)
    x = np.linspace(contact.TABLE_LOW_H_OVER_SIGMA, 8.0, 23)
    exact = np.array([contact._log_contact_pressure_quad(v * p.surface_sigma, p, d) for v in x])
    got = contact.log_contact_pressure(x * p.surface_sigma, p, d)
    np.testing.assert_allclose(np.expm1(got - exact), 0.0, atol=1e-11)


@pytest.mark.parametrize("name", PRESETS)
def test_table_is_built_fast_with_its_error_bounds(name):
    p = preset(name, asperity_density=preset(name).asperity_density * 1.0001)  # not cached yet
    t0 = time.perf_counter()
    tab = contact.contact_table(p)
    assert time.perf_counter() - t0 < 0.1
    assert tab.max_relative_error < 1e-9  # log P_c spline at the midpoints
    assert tab.p_max_relative_error < 2e-6  # P_c spline (what the kernel evaluates)
    assert tab.quadrature_error < 1e-11


def test_not_a_knot_spline_equals_scipys():
    rng = np.random.default_rng(0)
    x = np.sort(rng.uniform(0, 10, 40))
    for y in (np.sin(x), np.exp(-x) * 1e9, rng.normal(size=40)):
        np.testing.assert_allclose(
            contact.not_a_knot_spline(x, y),
            CubicSpline(x, y, bc_type="not-a-knot").c,
            rtol=1e-9,
            atol=1e-12 * np.abs(y).max(),
        )


@pytest.mark.parametrize("name", PRESETS)
def test_opening_force_equals_adaptive_quadrature(name):
    p = preset(name)
    h_i = p.clearance
    h_o = p.clearance + p.coning * (p.outer_radius - p.inner_radius)
    val, _ = integrate.quad(
        lambda r: static_pressure(p, r, h_i, h_o) * r,
        p.inner_radius,
        p.outer_radius,
        epsabs=0.0,
        epsrel=1e-13,
    )
    assert opening_force_at_rest(p) == pytest.approx(2 * math.pi * val, rel=1e-14)
