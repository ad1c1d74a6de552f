"""Jackson-Green contact pressure (Eqs. 20-26) and its table."""

import numpy as np
import pytest

from seal_sim_pkg.core.contact import asperity_force, contact_pressure_quad, contact_table
from seal_sim_pkg.core.params import derive

pytestmark = pytest.mark.unit


def test_table_matches_model_notes_values(set1):
    # docs/model.md: "about 2.45e9, 5.17e8, 5.36e7, 2.47e6, 4.75e4, 368 Pa" at h/sigma = 0..5
    want = [2.45e9, 5.17e8, 5.36e7, 2.47e6, 4.75e4, 368.0]
    x = np.arange(6.0)
    tab = contact_table(set1)
    np.testing.assert_allclose(tab.pressure(x * set1.surface_sigma), want, rtol=5e-3)
    np.testing.assert_allclose(contact_pressure_quad(x * set1.surface_sigma, set1), want, rtol=5e-3)


def test_table_interpolation_error_is_bounded(set1):
    tab = contact_table(set1)
    assert tab.max_relative_error < 1e-6
    # independent spot checks off the grid, including h < 0
    x = np.array([-2.37, -0.51, 0.013, 1.777, 3.141, 4.49, 5.93, 6.5])
    exact = contact_pressure_quad(x * set1.surface_sigma, set1)
    np.testing.assert_allclose(tab.pressure(x * set1.surface_sigma), exact, rtol=1e-6)


def test_pressure_decreases_monotonically_and_vanishes_above_cut(set1):
    tab = contact_table(set1)
    x = np.linspace(-4, tab.x_cut - 1e-6, 2000)
    p = tab.pressure(x * set1.surface_sigma)
    assert np.all(np.diff(p) < 0)
    assert tab.pressure(np.array([tab.x_cut + 0.01]) * set1.surface_sigma)[0] == 0.0
    assert p[-1] == pytest.approx(1e-3, rel=0.05)


def test_asperity_force_is_hertz_below_1p9_omega_c_and_continuous(set1):
    d = derive(set1)
    wc = d.critical_interference
    w = np.array([0.1, 0.5, 1.0, 1.8]) * wc
    hertz = 4.0 / 3.0 * set1.elastic_modulus * np.sqrt(set1.asperity_radius) * w**1.5
    np.testing.assert_allclose(asperity_force(w, set1, d), hertz, rtol=1e-12)
    # Jackson & Green (2005) hardness (2.84 S_y): the load jump at 1.9 omega_c is small
    lo, hi = asperity_force(np.array([1.9 * wc * (1 - 1e-9), 1.9 * wc * (1 + 1e-9)]), set1, d)
    assert abs(hi - lo) / lo < 0.05
    assert asperity_force(np.array([-1e-9]), set1, d)[0] == 0.0
