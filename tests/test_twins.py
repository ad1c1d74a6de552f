"""The twin contract: every compiled kernel entry point against its readable numpy twin or
closed form, and the Rosenbrock tableaux against their order conditions.

``core/kernels.py`` is the compiled twin of ``core/model.py``. This module is the one place that
ties them: :data:`TWINS` names, for every numba function of the kernels module, the test here
that checks it, and ``test_every_compiled_entry_point_has_a_twin_test`` fails when a kernel is
added without one.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from numba.core.dispatcher import Dispatcher
from scipy.integrate import solve_ivp

from seal_sim_pkg.core import kernels, model
from seal_sim_pkg.core.simulation import Simulation

from conftest import plausible_states as _states
from conftest import preset

pytestmark = pytest.mark.unit

#: compiled entry point -> the test of this module that ties it to its twin
TWINS = {
    "loads": "test_loads_equal_the_numpy_model",
    "rhs_jac": "test_rhs_and_jacobian_equal_the_numpy_model",
    "eval_rhs": "test_loads_equal_the_numpy_model",
    "contact_end": "test_contact_loads_and_their_rates_equal_the_numpy_model",
    "eval_contact_end": "test_contact_loads_and_their_rates_equal_the_numpy_model",
    "_table_eval": "test_table_lookup_equals_the_contact_table",
    "_sample_row": "test_sample_row_equals_the_exact_minimum_and_the_hermite_weights",
    "probe_gaps": "test_probe_gaps_equal_the_film_geometry",
    "_lu_factor": "test_lu_solve_equals_numpy",
    "_lu_solve": "test_lu_solve_equals_numpy",
    "_error_norm": "test_error_norm_equals_its_formula",
    "_stage": "test_one_step_of_each_method_equals_the_numpy_rosenbrock_step",
    "_ros34pw2_step": "test_one_step_of_each_method_equals_the_numpy_rosenbrock_step",
    "_shampine_step": "test_one_step_of_each_method_equals_the_numpy_rosenbrock_step",
    "advance": "test_integrator_agrees_with_scipy_lsoda_on_the_numpy_model",
    "film_losses": "test_film_losses_equal_the_numpy_model",
    "meters": "test_meter_rows_equal_a_numpy_loop_over_the_samples",
}


def test_every_compiled_entry_point_has_a_twin_test():
    compiled = {name for name, obj in vars(kernels).items() if isinstance(obj, Dispatcher)}
    assert compiled == set(TWINS), (
        f"kernels without a twin test: {sorted(compiled - set(TWINS))}; "
        f"stale entries: {sorted(set(TWINS) - compiled)}"
    )
    for test in set(TWINS.values()):
        assert callable(globals().get(test)), test


# ---------------------------------------------------------------------- states and helpers
def _eval(setup, y, jac=True):
    return kernels.eval_rhs(setup.kernel_arrays(), y, jac)


def _contact_end(s, y):
    return kernels.eval_contact_end(s.kernel_arrays(), y)


#: state scales for finite differences (tilts, u_z, their rates, shaft angle, speed)
FD_SCALE = np.array([1e-4, 1e-4, 1e-6, 0.1, 0.1, 1e-4, 1.0, 1.0])


# ---------------------------------------------------------------------- loads, rhs, Jacobian
#: the presets and readings of Eq. 15 the twins are checked on (tilt_free: flat face only)
CASES = [
    ("set1_light_contact", "narrow_seal"),
    ("set2_heavy_contact", "narrow_seal"),
    ("set1_flat_face", "narrow_seal"),
    ("set1_flat_face", "tilt_free"),
]


@pytest.mark.parametrize("name, hydrostatic_model", CASES)
def test_loads_equal_the_numpy_model(name, hydrostatic_model):
    """Loads at plausible states, on the graded grid of `reference` (tests/test_grid.py: the
    uniform one)."""
    p = preset(name, fidelity="reference", hydrostatic_model=hydrostatic_model)
    setup = model.setup_model(p)
    for y in _states(p, np.random.default_rng(7)):
        total, contact = model.forces(setup, y)
        _, _, tot_c, con_c = _eval(setup, y, jac=False)
        np.testing.assert_allclose(tot_c, total, rtol=1e-11, atol=1e-12 * np.abs(total).max())
        np.testing.assert_allclose(con_c, contact, rtol=1e-11, atol=1e-9)


def test_some_sampled_states_are_in_contact():
    p = preset("set1_light_contact", fidelity="reference")
    setup = model.setup_model(p)
    contact = [model.forces(setup, y)[1][2] for y in _states(p, np.random.default_rng(7))]
    assert max(contact) > 1.0 and min(contact) < 1e-2


@pytest.mark.parametrize(
    "name, hydrostatic_model, theta_grading",
    [(n, h, 1.0) for n, h in CASES[1:]] + [("set1_flat_face", "narrow_seal", 0.25)],
)
def test_rhs_and_jacobian_equal_the_numpy_model(name, hydrostatic_model, theta_grading):
    """f against model.rhs; J against central differences of model.rhs (the numpy twin).

    On a fine theta grid (uniform and graded), where the one term the Jacobian omits -- the
    derivative of the quadrature with respect to the film-aligned grid shift, which a W-method
    tolerates -- is negligible.
    """
    p = preset(
        name,
        fidelity="custom",
        n_theta=512,
        theta_grading=theta_grading,
        n_radial=6,
        n_radial_contact=8,
        hydrostatic_model=hydrostatic_model,
    )
    setup = model.setup_model(p)
    for y in _states(p, np.random.default_rng(3), 4):
        dy, jac, _, _ = _eval(setup, y)
        np.testing.assert_allclose(dy, model.rhs(setup, y), rtol=1e-11, atol=1e-9)
        fd = np.zeros((8, 8))
        for k in range(8):
            e = np.zeros(8)
            e[k] = 1e-5 * FD_SCALE[k]
            fd[:, k] = (model.rhs(setup, y + e) - model.rhs(setup, y - e)) / (2 * e[k])
        for row in range(3, 6):  # the rows that carry the loads
            ref = np.abs(fd[row]).max()
            np.testing.assert_allclose(jac[row], fd[row], atol=2e-3 * ref)
        np.testing.assert_allclose(jac[[0, 1, 2, 6, 7]], fd[[0, 1, 2, 6, 7]], rtol=1e-7, atol=1e-7)


def test_contact_loads_and_their_rates_equal_the_numpy_model():
    """kernels.contact_end against model.forces and its central differences along y'.

    Values and d/dt along y' (the dense output of the sampled contact); fine theta grid, as
    above.
    """
    p = preset(
        "set2_heavy_contact",
        fidelity="custom",
        n_theta=512,
        theta_grading=0.25,
        n_radial=6,
        n_radial_contact=8,
    )
    s = model.setup_model(p)
    checked = 0
    for y in _states(p, np.random.default_rng(11), 12):
        f = model.rhs(s, y)
        end = _contact_end(s, y)
        if end[2] < 1.0:
            continue
        dt = 1e-7 * 2 * math.pi / p.shaft_speed
        fd = (model.forces(s, y + dt * f)[1] - model.forces(s, y - dt * f)[1]) / (2 * dt)
        np.testing.assert_allclose(end[:3], model.forces(s, y)[1], rtol=1e-11, atol=1e-9)
        np.testing.assert_allclose(end[3:], fd, atol=2e-3 * np.abs(fd).max())
        checked += 1
    assert checked >= 3


def test_table_lookup_equals_the_contact_table(set1):
    """The kernel's spline lookup (value and slope) against ContactTable.pressure.

    The slope is checked against the table's central differences.
    """
    setup = model.setup_model(set1)
    tab = setup.table
    xs = np.concatenate((np.linspace(-6.0, tab.x_cut - 1e-6, 997), [tab.x0, tab.x0 + 0.5 * tab.dx]))
    got = np.array([kernels._table_eval(setup.table_coeffs, tab.x0, tab.dx, x) for x in xs])
    np.testing.assert_allclose(got[:, 0], tab.pressure(xs * tab.sigma), rtol=1e-12)
    dx = 1e-6
    fd = (tab.pressure((xs + dx) * tab.sigma) - tab.pressure((xs - dx) * tab.sigma)) / (2 * dx)
    # away from x0 (extrapolation -> spline) and x_cut (spline -> zero), where differences
    # straddle a switch
    inside = (np.abs(xs - tab.x0) > 2 * dx) & (xs < tab.x_cut - 2 * dx)
    np.testing.assert_allclose(got[inside, 1], fd[inside], rtol=1e-5)


# ---------------------------------------------------------------------- sample rows and probes
def test_sample_row_equals_the_exact_minimum_and_the_hermite_weights(set1):
    setup = model.setup_model(set1)
    cl = np.random.default_rng(2).normal(size=(3, 6))
    w = (0.3, 0.02, 0.7, -0.01)
    for y in _states(set1, np.random.default_rng(5)):
        row = np.empty(kernels.N_SAMPLE_COLS)
        kernels._sample_row(setup.const, 0.125, y, row, cl, *w)
        hmin, inner = model.minimum_film_thickness(setup.const, y)
        cols = dict(zip(kernels.SAMPLE_COLUMNS, row, strict=True))
        assert cols["t"] == 0.125
        np.testing.assert_array_equal(row[1:9], y)
        assert cols["h_min"] == pytest.approx(hmin, rel=1e-14, abs=1e-20)
        assert cols["h_min_at_inner"] == (1.0 if inner else 0.0)
        hermite = [
            w[0] * cl[0, k] + w[1] * cl[0, 3 + k] + w[2] * cl[1, k] + w[3] * cl[1, 3 + k]
            for k in range(3)
        ]
        assert cols["contact_m_xi"] == pytest.approx(hermite[0], rel=1e-14)
        assert cols["contact_m_eta"] == pytest.approx(hermite[1], rel=1e-14)
        assert cols["contact_f_z"] == pytest.approx(max(hermite[2], 0.0), rel=1e-14, abs=0.0)


def test_probe_gaps_equal_the_film_geometry(set1):
    setup = model.setup_model(set1)
    angles = np.radians([0.0, 37.0, 120.0, 240.0])
    r_probe = 0.0375
    states = _states(set1, np.random.default_rng(9))
    data = np.array([[0.0, *y, 0, 0, 0, 0, 0] for y in states])
    got = kernels.probe_gaps(setup.const, data, np.sin(angles), np.cos(angles), r_probe)
    for i, y in enumerate(states):
        h, _, _ = model.film_geometry(setup.const, y, np.array([r_probe]), angles)
        np.testing.assert_allclose(got[i], h, rtol=1e-13)


# ---------------------------------------------------------------- linear algebra and error norm
def test_lu_solve_equals_numpy():
    rng = np.random.default_rng(4)
    for _ in range(20):
        a = rng.normal(size=(8, 8))
        a[:, 0] *= 1e-6  # needs pivoting
        b = rng.normal(size=8)
        lu = a.copy()
        piv = np.empty(8, dtype=np.int64)
        assert kernels._lu_factor(lu, piv)
        x = b.copy()
        kernels._lu_solve(lu, piv, x)
        np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-9, atol=1e-9 * np.abs(x).max())
    singular = np.zeros((8, 8))
    assert not kernels._lu_factor(singular, np.empty(8, dtype=np.int64))


def test_error_norm_equals_its_formula():
    rng = np.random.default_rng(6)
    err, y0, y1 = rng.normal(size=(3, 8))
    scale = rng.uniform(0.5, 2.0, 8)
    rtol, atol = 1e-3, 1e-4
    tol = atol + rtol * np.maximum(np.abs(y0), np.abs(y1))[:6] / scale[:6]
    expect = math.sqrt(np.mean((err[:6] / scale[:6] / tol) ** 2))  # positions and rates only
    assert kernels._error_norm(err, y0, y1, scale, rtol, atol) == pytest.approx(expect, rel=1e-14)


# ---------------------------------------------------------------------- Rosenbrock tableaux
def _ros34pw2_tableau():
    """ROS34PW2 in Hairer-Wanner form: alpha, Gamma (gamma on the diagonal), b, b_hat."""
    k = kernels
    alpha = np.array(
        [[0, 0, 0, 0], [k.A21, 0, 0, 0], [k.A31, k.A32, 0, 0], [k.A41, k.A42, k.A43, 0]], float
    )
    gam = np.array(
        [[0, 0, 0, 0], [k.G21, 0, 0, 0], [k.G31, k.G32, 0, 0], [k.G41, k.G42, k.G43, 0]], float
    )
    gam += k.GAMMA * np.eye(4)
    b = np.array([k.B1, k.B2, k.B3, k.B4])
    bhat = b - np.array([k.E1, k.E2, k.E3, k.E4])
    return alpha, gam, b, bhat, 3, 2


def _shampine_tableau():
    """Shampine's method, published in Kaps-Rentrop form (a, C, m, e), in Hairer-Wanner form.

    With g = Gamma k: a = alpha Gamma^-1, C = diag(1/gamma) - Gamma^-1, m = b Gamma^-1.
    """
    k = kernels
    a = np.array(
        [[0, 0, 0, 0], [k.S_A21, 0, 0, 0], [k.S_A31, k.S_A32, 0, 0], [k.S_A31, k.S_A32, 0, 0]],
        float,
    )
    c = np.array(
        [
            [0, 0, 0, 0],
            [k.S_C21, 0, 0, 0],
            [k.S_C31, k.S_C32, 0, 0],
            [k.S_C41, k.S_C42, k.S_C43, 0],
        ],
        float,
    )
    m = np.array([k.S_B1, k.S_B2, k.S_B3, k.S_B4])
    e = np.array([k.S_E1, k.S_E2, k.S_E3, k.S_E4])
    gam = np.linalg.inv(np.eye(4) / k.S_GAM - c)
    return a @ gam, gam, m @ gam, (m - e) @ gam, 4, 3


def _order_conditions(alpha, gam, b, order):
    """Residuals of the Rosenbrock order conditions up to ``order`` (Hairer & Wanner II, IV.7.1)."""
    g = gam[0, 0]
    beta = alpha + np.tril(gam, -1)  # beta_ij = alpha_ij + gamma_ij, i > j
    a_i = alpha.sum(axis=1)
    b_i = beta.sum(axis=1)
    res = [b.sum() - 1.0]
    if order >= 2:
        res.append(b @ b_i - (0.5 - g))
    if order >= 3:
        res += [b @ a_i**2 - 1.0 / 3.0, b @ beta @ b_i - (1.0 / 6.0 - g + g**2)]
    if order >= 4:
        res += [
            b @ a_i**3 - 0.25,
            b @ (a_i * (alpha @ b_i)) - (1.0 / 8.0 - g / 3.0),
            b @ beta @ a_i**2 - (1.0 / 12.0 - g / 3.0),
            b @ beta @ beta @ b_i - (1.0 / 24.0 - g / 2.0 + 1.5 * g**2 - g**3),
        ]
    return np.array(res)


@pytest.mark.parametrize(
    "tableau", [_ros34pw2_tableau, _shampine_tableau], ids=["ros34pw2", "shampine4"]
)
def test_rosenbrock_tableaux_satisfy_their_order_conditions(tableau):
    alpha, gam, b, bhat, order, order_hat = tableau()
    np.testing.assert_allclose(_order_conditions(alpha, gam, b, order), 0.0, atol=1e-13)
    np.testing.assert_allclose(_order_conditions(alpha, gam, bhat, order_hat), 0.0, atol=1e-13)
    # the embedded solution is of lower order only: the next condition set does not hold for it
    assert np.abs(_order_conditions(alpha, gam, bhat, order_hat + 1)).max() > 1e-3


def test_ros34pw2_is_a_w_method_and_stiffly_accurate():
    """W-method of order 2 (the alpha and gamma sums hold separately, so an inexact J keeps the
    order); stiffly accurate (b is the last row of beta, with gamma on the diagonal)."""
    alpha, gam, b, _, _, _ = _ros34pw2_tableau()
    g = gam[0, 0]
    assert b @ alpha.sum(axis=1) == pytest.approx(0.5, abs=1e-14)
    assert b @ np.tril(gam, -1).sum(axis=1) == pytest.approx(-g, abs=1e-14)
    np.testing.assert_allclose(b, (alpha + gam)[3], atol=1e-14)


def _numpy_rosenbrock_step(f, y, jac, h, alpha, gam, b, bhat):
    """One step in Hairer-Wanner form.

    (I - h gamma J) k_i = h f(y + sum alpha_ij k_j) + h J sum gamma_ij k_j.
    """
    n, s = y.size, b.size
    w = np.eye(n) - h * gam[0, 0] * jac
    k = np.zeros((s, n))
    for i in range(s):
        rhs = h * f(y + alpha[i, :i] @ k[:i]) + h * jac @ (gam[i, :i] @ k[:i])
        k[i] = np.linalg.solve(w, rhs)
    return y + b @ k, (b - bhat) @ k


@pytest.mark.parametrize("name", ["set1_light_contact", "set1_flat_face_paper"])
@pytest.mark.parametrize("method", ["ros34pw2", "shampine4"])
def test_one_step_of_each_method_equals_the_numpy_rosenbrock_step(method, name):
    """The compiled step functions (stages included) against the Hairer-Wanner form built from the
    tableau, on the seal's own right-hand side (a coned face; the flat face in the tilt-free
    reading of Eq. 15): same new state, same error estimate."""
    p = preset(name, fidelity="reference")
    s = model.setup_model(p)
    alpha, gam, b, bhat, _, _ = (_ros34pw2_tableau if method == "ros34pw2" else _shampine_tableau)()
    if method == "shampine4":  # Kaps-Rentrop error weights e, in Hairer-Wanner form (e Gamma) k
        bhat = b - np.array([kernels.S_E1, kernels.S_E2, kernels.S_E3, kernels.S_E4]) @ gam

    def f(yy):
        return _eval(s, yy, jac=False)[0]

    for y in _states(p, np.random.default_rng(8), 3):
        fy, jac, _, _ = _eval(s, y)
        h = 2 * math.pi / p.shaft_speed / 200.0
        wmat = np.eye(8) - h * gam[0, 0] * jac
        piv = np.empty(8, dtype=np.int64)
        assert kernels._lu_factor(wmat, piv)
        w = kernels.step_work(8)._replace(wmat=wmat, piv=piv)
        if method == "ros34pw2":
            ok = kernels._ros34pw2_step(s.kernel_arrays(), y, fy, jac, h, w)
        else:
            ok = kernels._shampine_step(s.kernel_arrays(), y, fy, h, w)
        assert ok
        ynew, err = w.yt, w.err
        y_ref, err_ref = _numpy_rosenbrock_step(f, y, jac, h, alpha, gam, b, bhat)
        step = np.abs(y_ref - y) + 1e-30
        np.testing.assert_allclose(ynew - y, y_ref - y, rtol=1e-8, atol=1e-10 * step.max())
        np.testing.assert_allclose(
            err, err_ref, rtol=1e-6, atol=1e-9 * np.abs(err_ref).max() + 1e-300
        )


# ---------------------------------------------------------------------- the integration loop
@functools.cache
def _lsoda_reference(name: str, t_eval: tuple[float, ...]) -> np.ndarray:
    """LSODA (tight) on the numpy model of preset ``name``: the states at ``t_eval`` (8 x N).

    Cached: both integrators are checked against the same reference run.
    """
    p = preset(name, fidelity="custom", n_theta=32, n_radial=5, n_radial_contact=6)
    setup = model.setup_model(p)
    ref = solve_ivp(
        lambda t, y: model.rhs(setup, y),
        (0.0, t_eval[-1]),
        model.initial_state(p),
        method="LSODA",
        rtol=1e-10,
        atol=1e-14,
        t_eval=np.array(t_eval),
    )
    assert ref.success
    return ref.y


@pytest.mark.parametrize("name", ["set1_light_contact", "set1_flat_face_paper"])
# scipy's LSODA on the numpy model takes 7-10 s a case: in `make test`, not the quick unit run
@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["ros34pw2", "shampine4"])
def test_integrator_agrees_with_scipy_lsoda_on_the_numpy_model(integrator, name):
    """kernels.advance (via Simulation) against LSODA (tight) on the numpy model, 3 revolutions.

    Both methods, on a coned face and on the flat face in the tilt-free reading of Eq. 15.
    """
    p = preset(
        name,
        fidelity="custom",
        n_theta=32,
        n_radial=5,
        n_radial_contact=6,
        rtol=1e-8,
        atol=1e-8,
        integrator=integrator,
    )
    t_end = 3 * 2 * math.pi / p.shaft_speed
    ours = Simulation(p).advance(t_end)
    got = ours.data[::64]
    y_ref = _lsoda_reference(name, tuple(got[:, 0]))
    c0, tilt = p.clearance, p.clearance / p.outer_radius
    np.testing.assert_allclose(got[:, 1:3], y_ref[:2].T, atol=1e-4 * tilt)
    np.testing.assert_allclose(got[:, 3], y_ref[2], atol=1e-4 * c0)


# ---------------------------------------------------------------------- meters
@pytest.mark.parametrize("name", ["set1_light_contact", "set2_heavy_contact", "set1_flat_face"])
def test_film_losses_equal_the_numpy_model(name):
    """Leakage, viscous torque and contact torque integral: kernel against model.film_losses."""
    p = preset(name)
    setup = model.setup_model(p)
    vx, vw = model.shear_rule()
    out = np.empty(3)
    touching = 0
    for y in _states(p, np.random.default_rng(3), count=8):
        kernels.film_losses(setup.kernel_arrays(), y, vx, vw, out)
        ref = model.film_losses(setup, y)
        np.testing.assert_allclose(out, ref, rtol=1e-10, atol=1e-300)
        touching += ref[2] > 0.0
    assert touching > 0


def test_meter_rows_equal_a_numpy_loop_over_the_samples():
    """kernels.meters: every stride-th sample evaluated, held in between, dT by Eq. T2."""
    p = preset("set1_light_contact", face_heat_capacity=0.5, tau_end=30.0)
    sim = Simulation(p)
    s = sim.run()
    stride = sim.meter_stride
    th = sim._thermal_const
    f = p.friction_coefficient
    ref = np.empty_like(s.meters)
    d_t = power = 0.0
    held = (0.0, 0.0, 0.0)
    for i, row in enumerate(s.data):
        if i % stride == 0:
            d_t = d_t * th[kernels.TH_DECAY] + th[kernels.TH_GAIN] * power
            leak, t_v, i_c = model.film_losses(sim.setup, row[1:9].copy(), sim.const)
            held = (leak, t_v, f * i_c)
            power = row[8] * (t_v + f * i_c)
        ref[i] = (*held, held[1] + held[2], power, p.fluid_temperature + d_t, p.coning)
    np.testing.assert_allclose(s.meters, ref, rtol=1e-10, atol=1e-300)
