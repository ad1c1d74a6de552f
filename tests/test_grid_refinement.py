"""The circumferential grid that refines itself where the contact band gets narrow.

model.band_refinement_tilt, model.refine_grid and their compiled twin in kernels.advance
(docs/parameters.md, "Fidelity levels"; docs/validation.md, "The fluid-gap floor").
"""

import dataclasses
import math

import numpy as np
import pytest

from seal_sim_pkg.core import kernels, model
from seal_sim_pkg.core.simulation import Simulation

from conftest import plausible_states, preset

pytestmark = pytest.mark.unit


def test_threshold_is_where_the_band_gets_narrower_than_the_finest_spacing():
    p = preset("set1_flat_face", fidelity="reference")
    c = model.setup_model(p).const
    g_star = c[model.C_TREFINE]
    spacing = 0.25 * 2 * math.pi / 32  # theta_grading 2 pi / n_theta of the levels
    assert math.sqrt(p.surface_sigma / (p.outer_radius * g_star)) == pytest.approx(spacing)
    # two refinements: the table holds 32, 64 and 128 lines, the first 32 in force
    assert fine_table_shape(p) == (3, 32 + 64 + 128)
    assert (c[model.C_TQ0], c[model.C_TQN], c[model.C_TLEFT]) == (0.0, 32.0, 2.0)
    # one refinement: twice the lines, half the grading, the next threshold 16 times further
    assert model.refine_grid(c)
    assert (c[model.C_TQ0], c[model.C_TQN], c[model.C_TGRADE]) == (32.0, 64.0, 0.125)
    assert c[model.C_TREFINE] == pytest.approx(16 * g_star)
    # the band at 16 g* is a quarter as wide: the finest spacing of the refined grid
    band = math.sqrt(p.surface_sigma / (p.outer_radius * c[model.C_TREFINE]))
    assert band == pytest.approx(0.125 * 2 * math.pi / 64)
    assert model.refine_grid(c) and c[model.C_TREFINE] == math.inf
    assert not model.refine_grid(c)
    # no refinement asked for: no threshold, the table of n_theta lines
    s0 = model.setup_model(p.replace(fidelity="custom", theta_refinements=0))
    assert s0.const[model.C_TREFINE] == math.inf and s0.theta_table.shape == (3, p.n_theta)


def fine_table_shape(p):
    return model.setup_model(p).theta_table.shape


def plain_grid(p, n_theta, **numerics):
    """The model of ``p`` on a fixed grid of ``n_theta`` lines, no refinement: the levels' grid
    refined to that many (theta_grading 0.25 at 32 lines, halved at each doubling), 16 radial
    film nodes (reference's, and live's once refined), 6 contact nodes."""
    return model.setup_model(
        p.replace(
            fidelity="custom",
            theta_refinements=0,
            n_radial=16,
            n_theta=n_theta,
            theta_grading=0.25 * 32 / n_theta,
            theta_grading_tilt=4.0,
            n_radial_contact=6,
            **numerics,
        )
    )


def test_each_grid_of_the_table_holds_the_lines_of_the_coarser_one_to_the_bit():
    tq = model.refinable_theta_table(32, 2)
    for q0, n in ((0, 32), (32, 64), (96, 128)):
        np.testing.assert_array_equal(tq[:, q0 : q0 + n], model.theta_table(n))
    np.testing.assert_array_equal(model.theta_table(128)[:, ::2], model.theta_table(64))
    np.testing.assert_array_equal(model.theta_table(64)[:, ::2], model.theta_table(32))


def test_unrefined_grid_of_the_table_is_the_grid_of_n_theta_lines_to_the_bit():
    """Below the threshold the loads are those of theta_refinements = 0 exactly."""
    p = preset("set1_flat_face", fidelity="reference")
    fine_table = model.setup_model(p)
    plain = plain_grid(p, 32, rtol=1e-5, atol=1e-5)
    for y in plausible_states(p, np.random.default_rng(5)):
        a = kernels.eval_rhs(fine_table.kernel_arrays(), y, True)
        b = kernels.eval_rhs(plain.kernel_arrays(), y, True)
        for x, z in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, z)


def test_refined_kernel_loads_equal_the_numpy_model_and_a_plain_grid():
    p = preset("set1_flat_face", fidelity="reference")
    s = model.setup_model(p)
    c = s.const.copy()
    model.refine_grid(c)
    plain = plain_grid(p, 64)
    for y in plausible_states(p, np.random.default_rng(7)):
        _, _, tot, con = kernels.eval_rhs(s.kernel_arrays(c), y, False)
        refined = dataclasses.replace(s, const=c)
        total, contact = model.forces(refined, y)
        np.testing.assert_allclose(tot, total, rtol=1e-11, atol=1e-12 * np.abs(total).max())
        np.testing.assert_allclose(con, contact, rtol=1e-11, atol=1e-9)
        _, _, tot64, con64 = kernels.eval_rhs(plain.kernel_arrays(), y, False)
        np.testing.assert_allclose(tot, tot64, rtol=1e-13, atol=1e-12 * np.abs(tot64).max())
        np.testing.assert_allclose(con, con64, rtol=1e-13, atol=1e-9)


def test_a_run_refines_once_the_tilt_passes_the_threshold_and_stays_refined():
    p = preset("set1_flat_face", fidelity="live", tau_end=200.0)
    sim = Simulation(p)
    g_star = sim.const[model.C_TREFINE]
    series = sim.run()
    a = series.gamma_xi - p.rotor_runout * np.cos(series.shaft_angle)
    b = series.gamma_eta - p.rotor_runout * np.sin(series.shaft_angle)
    assert np.hypot(a, b).max() > g_star  # the flat face tilts past it (9.7 mrad against 7.3)
    assert sim.counters["theta_lines"] == 64 and sim.const[model.C_TGRADE] == 0.125
    sim.reset()  # back to the setup's grid
    assert sim.counters["theta_lines"] == 32 and sim.const[model.C_TREFINE] == g_star
    # the same run advanced in other chunks refines at the same step: the same samples
    other = Simulation(p)
    parts = [other.advance(t) for t in np.linspace(0.0, series.t[-1], 37)[1:]]
    np.testing.assert_array_equal(np.concatenate([q.h_min for q in parts]), series.h_min)


def test_a_run_below_the_threshold_is_the_run_without_refinements():
    p = preset("set1_light_contact", fidelity="live", tau_end=200.0)
    sim = Simulation(p)
    series = sim.run()
    assert sim.counters["theta_lines"] == 32
    plain = Simulation(p.replace(fidelity="custom", **{**p.numerics(), "theta_refinements": 0}))
    np.testing.assert_array_equal(plain.run().h_min, series.h_min)


def test_live_takes_the_radial_rule_of_reference_with_the_refined_grid():
    """live's 10 radial film nodes become 16 at the first refinement: the loads of the refined
    live state are those of 64 lines x 16 nodes, in the kernel and in the numpy model."""
    p = preset("set1_flat_face", fidelity="live")
    s = model.setup_model(p)
    assert s.fluid_table.shape[1] == 10 + 16 and s.fluid_rule()[0].size == 10
    c = s.const.copy()
    model.refine_grid(c)
    assert s.fluid_rule(c)[0].size == 16
    plain = plain_grid(p, 64)
    refined = dataclasses.replace(s, const=c)
    for y in plausible_states(p, np.random.default_rng(9)):
        _, _, tot, con = kernels.eval_rhs(s.kernel_arrays(c), y, False)
        _, _, tot16, con16 = kernels.eval_rhs(plain.kernel_arrays(), y, False)
        np.testing.assert_allclose(tot, tot16, rtol=1e-13, atol=1e-12 * np.abs(tot16).max())
        np.testing.assert_allclose(con, con16, rtol=1e-13, atol=1e-9)
        total, contact = model.forces(refined, y)
        np.testing.assert_allclose(tot, total, rtol=1e-11, atol=1e-12 * np.abs(total).max())
        np.testing.assert_allclose(con, contact, rtol=1e-11, atol=1e-9)
    # a second refinement keeps the 16 nodes
    model.refine_grid(c)
    assert s.fluid_rule(c)[0].size == 16 and c[model.C_TQN] == 128.0
