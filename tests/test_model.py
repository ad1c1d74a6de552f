"""The numpy model against closed forms (its compiled twin: tests/test_twins.py)."""

import math

import numpy as np
import pytest

from seal_sim_pkg.core import model
from seal_sim_pkg.core.params import SealParameters

from conftest import plausible_states as _states

pytestmark = pytest.mark.unit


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
    p = set1.replace(
        fidelity="reference", rotor_runout=0.0
    )  # no run-out: no squeeze or wedge at rest
    setup = model.setup_model(p)
    y = model.initial_state(p)
    total, contact = model.forces(setup, y)
    assert contact[2] < 1e-2
    assert total[2] == pytest.approx(setup.derived.closing_force, rel=1e-6)
    assert abs(total[0]) < 1e-9 and abs(total[1]) < 1e-9


def test_squeeze_film_pressure_matches_closed_form():
    """Pure squeeze (no tilt, no rotation).

    Eq. 18 integrates to -2 pi mu u_z' int (r_o-r)(r-r_i) r dr / h^3 ... times 6.
    """
    p = SealParameters(coning=0.0, rotor_runout=0.0, static_misalignment=0.0, fidelity="reference")
    setup = model.setup_model(p)
    y = model.initial_state(p)
    y[5] = -1e-4  # closing at 0.1 mm/s
    y[7] = 1e-9  # no wedge term
    total, _ = model.forces(setup, y)
    ri, ro, h = p.inner_radius, p.outer_radius, p.clearance
    # int_ri^ro (ro - r)(r - ri) r dr = (ro-ri)^3 (ro+ri)/12
    squeeze = 2 * math.pi * 6 * p.viscosity * 1e-4 / h**3 * (ro - ri) ** 3 * (ro + ri) / 12
    # flat face: P_s linear from P_i to P_o
    lin = (
        2
        * math.pi
        * (
            p.inner_pressure * (ro**2 - ri**2) / 2
            + (p.outer_pressure - p.inner_pressure)
            * ((ro**3 - ri**3) / 3 - ri * (ro**2 - ri**2) / 2)
            / (ro - ri)
        )
    )
    assert total[2] == pytest.approx(lin + squeeze, rel=1e-9)


def _flat_face(hydrostatic_model):
    p = SealParameters(
        coning=0.0, hydrostatic_model=hydrostatic_model, fidelity="custom", n_radial=16
    )
    return model.setup_model(p)


def test_both_readings_of_eq15_coincide_on_an_untilted_flat_face():
    """h_i = h_o on every line: the regular form of Eq. 15 is the linear profile (tilt_free)."""
    narrow, tilt_free = _flat_face("narrow_seal"), _flat_face("tilt_free")
    rng = np.random.default_rng(1)
    for _ in range(5):
        y = model.initial_state(narrow.params)
        y[6] = rng.uniform(0, 2 * math.pi)
        # zero relative tilt (the rates need not follow: the squeeze of Eq. 18 is alike in both)
        y[0] = narrow.params.rotor_runout * math.cos(y[6])
        y[1] = narrow.params.rotor_runout * math.sin(y[6])
        y[2] = rng.uniform(-2e-6, 5e-6)
        y[5] = rng.normal(0, 1e-4)
        np.testing.assert_allclose(
            model.forces(tilt_free, y)[0], model.forces(narrow, y)[0], rtol=1e-12, atol=1e-12
        )
    assert narrow.const[model.C_HSMODEL] == model.HS_NARROW_SEAL
    assert tilt_free.const[model.C_HSMODEL] == model.HS_TILT_FREE


def test_hydrostatic_tilt_stiffness_of_each_reading_at_zero_tilt():
    """k_h = -d M_xi / d a at zero tilt, no rotation (Eq. 18 vanishes): the narrow-seal reading
    gives -pi/4 dP (r_o - r_i)^2 (r_m^2 + (r_o - r_i)^2 / 20) / h (docs/validation.md, Fig. 8),
    the tilt-free one none."""
    for name, expect_factor in (("narrow_seal", 1.0), ("tilt_free", 0.0)):
        s = _flat_face(name)
        p = s.params
        dr, rm = p.outer_radius - p.inner_radius, 0.5 * (p.inner_radius + p.outer_radius)
        for gap in (1.0, 2.0):
            h = gap * p.clearance
            closed = -math.pi / 4 * (p.outer_pressure - p.inner_pressure) * dr**2
            closed *= (rm**2 + dr**2 / 20) / h
            m = []
            for da in (1e-7, -1e-7):
                y = np.zeros(8)
                y[0] = p.rotor_runout + da  # shaft angle 0: a = gamma_xi - gamma_r
                y[2] = h - p.clearance
                m.append(model.forces(s, y)[0][0])
            k_h = -(m[0] - m[1]) / 2e-7
            assert k_h == pytest.approx(expect_factor * closed, rel=1e-4, abs=1e-6)
