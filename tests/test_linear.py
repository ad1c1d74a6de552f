"""Linear theory (core/linear.py): the Jacobian it uses, the equilibrium, the stability
threshold against its closed form, and the forced response against nonlinear runs."""

import dataclasses
import math

import numpy as np
import pytest

from seal_sim_pkg.app.runs import summary_of_run
from seal_sim_pkg.core import linear, model

from conftest import preset


def _scales(p):
    tilt = p.clearance / p.outer_radius
    n = p.shaft_speed
    return np.array([tilt, tilt, p.clearance, tilt * n, tilt * n, p.clearance * n])


@pytest.mark.unit
@pytest.mark.parametrize("name", ["set1_light_contact", "set2_heavy_contact"])
def test_the_state_matrix_is_the_numpy_models_jacobian_at_the_equilibrium(name):
    p = preset(name)
    lin = linear.Linearizer(p)
    y = lin.equilibrium(p.shaft_speed)
    setup = dataclasses.replace(lin.setup, const=lin.const)
    assert np.max(np.abs(model.rhs(setup, y)[3:6] * _scales(p)[:3] / _scales(p)[3:6])) < 1e-8
    lm = lin.model(p.shaft_speed)
    for k, h in enumerate(1e-4 * _scales(p)):
        yp, ym = y.copy(), y.copy()
        yp[k] += h
        ym[k] -= h
        col = (model.rhs(setup, yp)[:6] - model.rhs(setup, ym)[:6]) / (2 * h)
        for i in range(6):
            assert col[i] == pytest.approx(lm.a[i, k], abs=1e-6 * np.max(np.abs(lm.a[i])))


@pytest.mark.unit
def test_the_threshold_is_where_the_half_speed_whirl_loses_its_damping():
    """Seen from a frame turning at n/2 the film is a pure squeeze (Eq. 18), so the tilt mode
    loses stability where I_t (n/2)^2 = K_s + K_f: n = 2 sqrt((K_s + K_f) / I_t)."""
    p = preset("set2_heavy_contact")
    (n_th,) = linear.stability_threshold(p)
    lm = linear.linearise(p, n_th)
    i_t = p.moment_of_inertia
    k_total = -(lm.a[3, 0] + lm.a[4, 1]) / 2 * i_t
    assert n_th == pytest.approx(2 * math.sqrt(k_total / i_t), rel=0.01)
    assert abs(lm.growth_rate) < 1e-6 * n_th
    assert lm.whirl_ratio == pytest.approx(0.5, abs=0.01)
    assert linear.linearise(p, 0.9 * n_th).stable and not linear.linearise(p, 1.1 * n_th).stable


@pytest.mark.unit
def test_set1_is_linearly_unstable_at_every_speed_of_its_map():
    """The film's direct tilt stiffness of set 1 is negative (the hydrostatic term of Eq. 15
    outweighs coning 0.1 mrad): the half-frequency whirl of Fig. 5(b) is self-excited."""
    p = preset("set1_light_contact")
    c = linear.chart(p, np.linspace(500, 2500, 5), np.array([1e-3, 2e-3]))
    assert np.all(c.growth_rate > 0) and c.thresholds == []
    assert np.allclose(c.whirl_ratio, 0.5, atol=0.01)
    stiffer = linear.stability_threshold(p.replace(coning=3e-4))
    assert len(stiffer) == 1 and 2000 < stiffer[0] < 3000


@pytest.mark.unit
def test_the_forced_response_is_linear_in_the_run_out():
    p = preset("set1_light_contact", coning=3e-4)
    a = linear.forced_response(p, rotor_runout=1e-3)
    b = linear.forced_response(p, rotor_runout=2e-3)
    assert b.synchronous == pytest.approx(2 * a.synchronous, rel=1e-12)
    assert a.static == b.static
    assert abs(a.backward) < 1e-2 * abs(a.forward)  # the aligned film is nearly isotropic
    assert a.h_min > b.h_min


@pytest.mark.validation
@pytest.mark.parametrize(
    "coning, speed, runout, tol",
    [(3e-4, 1000.0, 0.5e-3, 0.01), (3e-4, 1000.0, 2e-3, 0.06), (8e-4, 1000.0, 1e-3, 0.03)],
)
def test_linear_and_nonlinear_relative_tilt_agree_where_the_film_is_thick(
    coning, speed, runout, tol
):
    """Below the threshold and with the film thick (h_min >= 0.7 C0), the synchronous and the
    largest relative tilt of a nonlinear run are the linear theory's (docs/sweeps.md)."""
    p = preset(
        "set1_light_contact", coning=coning, shaft_speed=speed, rotor_runout=runout, tau_end=1500.0
    )
    s, _, _ = summary_of_run(p)
    r = linear.forced_response(p)
    assert s["regime"] == "no_contact" and s["h_min_over_C0"]["min"] > 0.7
    assert r.synchronous == pytest.approx(s["relative_tilt_rad"]["synchronous"], rel=tol)
    assert r.relative_tilt_max == pytest.approx(s["relative_tilt_rad"]["max"], rel=tol)
    assert abs(r.static) == pytest.approx(s["relative_tilt_rad"]["static"], rel=0.05)
