"""The bench's meters: leakage, friction torque, face temperature, and thermal coning.

Closed forms (docs/model.md, "Friction, leakage and face temperature"): the untilted coned film's
leakage and viscous torque, the lumped thermal model's step response and energy balance; the
compiled meters against their numpy twin; thermal coning off leaves the run as it was.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from seal_sim_pkg.core import kernels, model
from seal_sim_pkg.core.analysis import summarize
from seal_sim_pkg.core.params import ParameterError, SealParameters
from seal_sim_pkg.core.simulation import Simulation
from seal_sim_pkg.core.thermal import CONING_UPDATE_S, ThermalModel

from conftest import plausible_states, preset

pytestmark = pytest.mark.unit


def _untilted(**over):
    """Set 1 with neither run-out nor misalignment: the film stays axisymmetric at rest."""
    return SealParameters(rotor_runout=0.0, static_misalignment=0.0, **over)


def _leakage_closed_form(p, h_i, h_o):
    """pi r_m dP h_i^2 h_o^2 / (3 mu (r_o - r_i)(h_i + h_o)), dP = P_o - P_i (inward flow)."""
    r_m = 0.5 * (p.inner_radius + p.outer_radius)
    dp = p.outer_pressure - p.inner_pressure
    return (
        math.pi
        * r_m
        * dp
        * h_i**2
        * h_o**2
        / (3.0 * p.viscosity * (p.outer_radius - p.inner_radius) * (h_i + h_o))
    )


def _viscous_closed_form(p, h_i):
    """2 pi mu n int r^3 / h dr with h = h_i + beta (r - r_i) (adaptive quadrature)."""
    val, _ = quad(
        lambda r: r**3 / (h_i + p.coning * (r - p.inner_radius)),
        p.inner_radius,
        p.outer_radius,
        epsabs=0.0,
        epsrel=1e-13,
    )
    return 2.0 * math.pi * p.viscosity * p.shaft_speed * val


@pytest.mark.parametrize("coning", [0.1e-3, 0.8e-3, 0.0])
def test_leakage_and_viscous_torque_of_the_untilted_film_match_their_closed_forms(coning):
    p = _untilted(coning=coning, tau_end=60.0)
    sim = Simulation(p)
    s = sim.run()
    assert sim.status == "ok"
    h_i = p.clearance + s.u_z
    h_o = h_i + p.coning * (p.outer_radius - p.inner_radius)
    q = _leakage_closed_form(p, h_i, h_o)
    np.testing.assert_allclose(s.leakage, q, rtol=5e-3)
    t_v = np.array([_viscous_closed_form(p, h) for h in h_i[:: max(1, len(h_i) // 20)]])
    np.testing.assert_allclose(s.viscous_torque[:: max(1, len(h_i) // 20)], t_v, rtol=5e-3)
    # no contact: the friction torque is the viscous torque, the power n T
    assert np.all(s.contact_friction_torque == 0.0)
    np.testing.assert_array_equal(s.friction_torque, s.viscous_torque)
    np.testing.assert_allclose(s.friction_power, p.shaft_speed * s.friction_torque, rtol=1e-14)


def test_the_meters_are_exact_for_the_untilted_film_at_rest():
    """At the initial state of an untilted seal (u_z = 0) to rounding, kernel and numpy twin."""
    p = _untilted(coning=0.5e-3)
    setup = model.setup_model(p)
    y = model.initial_state(p)
    h_i, h_o = p.clearance, p.clearance + p.coning * (p.outer_radius - p.inner_radius)
    leak, t_v, i_c = model.film_losses(setup, y)
    assert leak == pytest.approx(_leakage_closed_form(p, h_i, h_o), rel=1e-12)
    assert t_v == pytest.approx(_viscous_closed_form(p, h_i), rel=1e-9)
    assert i_c == 0.0


def _shear_integrand(r, c, y, th, floor):
    h = float(model.film_geometry(c, y, np.array(r), np.array(th))[0])
    return r**3 / max(h, floor)


def test_viscous_torque_rule_converges_on_a_tilted_line():
    """The 8-node rule on each side of h = sigma against adaptive quadrature, tilted faces."""
    p = preset("set2_heavy_contact")
    setup = model.setup_model(p)
    rng = np.random.default_rng(11)
    for y in plausible_states(p, rng, count=4):
        c = setup.const
        theta, w = model.theta_grid(c, y, setup.n_theta, setup.theta_table)
        ri, ro, sig = p.inner_radius, p.outer_radius, p.surface_sigma
        ref = 0.0
        for th, wj in zip(theta, w, strict=True):
            ref += wj * quad(_shear_integrand, ri, ro, args=(c, y, th, sig), limit=200)[0]
        ref *= p.viscosity * y[7]
        assert model.film_losses(setup, y)[1] == pytest.approx(ref, rel=1e-3)


def test_leakage_vanishes_on_cavitated_lines_and_follows_the_clipped_pressure():
    """Where the film at r_m is cavitated (P_f <= 0) a line carries no flow (Eq. 19)."""
    p = preset("set2_heavy_contact")
    setup = model.setup_model(p)
    y = model.initial_state(p)
    y[0] = p.rotor_runout + 1.2e-4  # relative tilt: r_o gamma* ~ C0, a cavitated sector
    theta, _ = model.theta_grid(setup.const, y, setup.n_theta, setup.theta_table)
    rm = 0.5 * (p.inner_radius + p.outer_radius)
    s_m = np.array([0.5])
    _, _, p_f, _ = model.pressures(setup, y, theta, s_m)
    assert np.any(p_f[:, 0] == 0.0) and np.any(p_f[:, 0] > 0.0)
    # leakage by finite differences of the clipped pressure at r_m, line by line
    ds = 1e-6
    _, _, p_lo, _ = model.pressures(setup, y, theta, s_m - ds)
    _, _, p_hi, _ = model.pressures(setup, y, theta, s_m + ds)
    dpdr = (p_hi - p_lo)[:, 0] / (2 * ds * (p.outer_radius - p.inner_radius))
    h_m = model.film_geometry(setup.const, y, np.array(rm), theta)[0]
    _, w = model.theta_grid(setup.const, y, setup.n_theta, setup.theta_table)
    wet = p_f[:, 0] > 0.0
    fd = float(np.sum(np.where(wet, w * rm * h_m**3 / (12 * p.viscosity) * dpdr, 0.0)))
    assert model.film_losses(setup, y)[0] == pytest.approx(fd, rel=1e-5)


def test_face_temperature_follows_the_closed_form_step_response():
    """Constant friction power (untilted film, steady): dT = q P R (1 - e^(-t/tau)) (Eq. T1)."""
    p = _untilted(coning=0.5e-3, face_heat_capacity=2.0, face_heat_conductance=20.0, tau_end=300)
    sim = Simulation(p)
    s = sim.run()
    th = ThermalModel.from_params(p)
    assert th.time_constant_s == pytest.approx(0.1)
    power = float(s.friction_power.mean())
    np.testing.assert_allclose(s.friction_power, power, rtol=1e-5)  # u_z settles by 1e-6 C0
    k = np.arange(len(s))
    at_meter = k % sim.meter_stride == 0
    expect = th.step_response_K(power, s.t[at_meter])
    np.testing.assert_allclose(
        s.face_temperature[at_meter] - p.fluid_temperature, expect, rtol=1e-5, atol=1e-12
    )
    assert s.face_temperature[-1] - p.fluid_temperature > 0.9 * th.steady_rise_K(power)


def test_thermal_energy_balance_closes_within_one_percent_in_contact():
    """Heat in = heat stored + heat lost to the fluid, integrated independently from the series."""
    p = preset(
        "set1_light_contact",
        face_heat_capacity=1.0,
        face_heat_conductance=10.0,
        tau_end=400.0,
    )
    sim = Simulation(p)
    s = sim.run()
    assert s.contact_friction_torque.max() > 0.0  # the asperities heat it too
    th = ThermalModel.from_params(p)
    dt_rise = s.face_temperature - p.fluid_temperature
    heat_in = np.trapezoid(th.heat_fraction * s.friction_power, s.t)
    stored = th.heat_capacity_J_K * dt_rise[-1]
    lost = np.trapezoid(th.conductance_W_K * dt_rise, s.t)
    assert stored > 0.2 * heat_in and lost > 0.2 * heat_in  # both terms matter over this run
    assert abs(heat_in - stored - lost) < 0.01 * heat_in


def test_thermal_coning_off_leaves_the_trajectory_and_the_meters_do_not_feed_back(monkeypatch):
    p = preset("set2_heavy_contact", tau_end=100.0)
    assert not p.thermal_coning
    a = Simulation(p).run()
    np.testing.assert_array_equal(a.coning, p.coning)
    # the same run with the meters not evaluated at all: the same samples, bit for bit
    monkeypatch.setattr(kernels, "meters", lambda *args: None)
    b = Simulation(p).run()
    np.testing.assert_array_equal(a.data, b.data)
    np.testing.assert_array_equal(a.probes, b.probes)


def test_thermal_coning_grows_beta_with_the_face_temperature_and_chunks_equal_one_run():
    p = preset(
        "set1_light_contact",
        thermal_coning=True,
        thermal_coning_coefficient=2.0e-5,
        face_heat_capacity=1.0,
        tau_end=200.0,
    )
    whole = Simulation(p).run(chunk_s=1.0)
    sim = Simulation(p)
    rng = np.random.default_rng(2)
    parts, t = [], 0.0
    t_end = p.tau_end / p.shaft_speed
    while t < t_end:
        t = min(t_end, t + rng.uniform(1e-4, 0.015))
        parts.append(sim.advance(t))
    chunked = type(whole).concatenate(parts)
    np.testing.assert_array_equal(chunked.data, whole.data)
    np.testing.assert_array_equal(chunked.meters, whole.meters)
    # beta = beta_0 + k_beta dT, written every CONING_UPDATE_S from the last meter sample
    rise = whole.face_temperature - p.fluid_temperature
    assert whole.coning[-1] > p.coning + 0.5 * p.thermal_coning_coefficient * rise[-1]
    steps = np.nonzero(np.diff(whole.coning))[0] + 1
    assert len(steps) > 0
    np.testing.assert_allclose(np.diff(whole.t[steps]), CONING_UPDATE_S, atol=1.01 / p.sample_rate)
    for i in steps:
        assert whole.coning[i] == pytest.approx(
            p.coning + p.thermal_coning_coefficient * rise[i - 1], rel=1e-12
        )
    # the kernel's constant is the last update's (at the run's end, after its last sample)
    assert sim.const[model.C_BETA] == pytest.approx(
        p.coning + p.thermal_coning_coefficient * rise[-1], rel=1e-12
    )


def test_summary_and_series_gain_the_meters():
    p = preset("set1_light_contact", tau_end=100.0)
    sim = Simulation(p)
    s = sim.run()
    out = summarize(s, p, sim.derived, sim.status, sim.wall_time_s)
    for key, stats in (
        ("leakage_m3_s", ("mean", "max")),
        ("friction_torque_Nm", ("mean", "max")),
        ("friction_power_W", ("mean",)),
        ("face_temperature_rise_K", ("max",)),
    ):
        assert set(out[key]) == set(stats)
        assert all(math.isfinite(out[key][k]) and out[key][k] > 0.0 for k in stats)
    for name in ("leakage", "friction_torque", "face_temperature", "coning"):
        assert getattr(s, name).shape == (len(s),)
    assert out["friction_torque_Nm"]["max"] >= out["friction_torque_Nm"]["mean"]


@pytest.mark.parametrize(
    ("name", "value", "text"),
    [
        ("friction_coefficient", -0.1, "[0, 1]"),
        ("face_heat_capacity", 0.0, "(0, 1e+06] J/K"),
        ("face_heat_conductance", -1.0, "(0, 1e+06] W/K"),
        ("stator_heat_fraction", 1.5, "[0, 1]"),
        ("thermal_coning_coefficient", 1.0, "[0, 0.001] rad/K"),
        ("meter_rate", 0.0, "[1, 1e+06] Hz"),
        ("thermal_coning", 1, "true or false"),
    ],
)
def test_bad_meter_parameters_are_refused_naming_parameter_value_and_range(name, value, text):
    with pytest.raises(ParameterError) as err:
        SealParameters(**{name: value})
    msg = str(err.value)
    assert f"'{name}'" in msg and repr(value) in msg and text in msg


def test_thermal_coning_is_refused_for_the_tilt_free_film():
    with pytest.raises(ParameterError, match="thermal_coning"):
        preset("set1_flat_face_paper", thermal_coning=True)
    assert SealParameters.from_mapping({"thermal_coning": "true"}).thermal_coning is True
