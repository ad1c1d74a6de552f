"""Parameter validation, derived quantities and parameter files."""

import math

import numpy as np
import pytest

from seal_sim_pkg.core.params import (
    PARAMETER_SPECS,
    ParameterError,
    SealParameters,
    config_dir,
    derive,
    load_parameter_file,
    opening_force_at_rest,
    static_pressure,
)

from conftest import preset

pytestmark = pytest.mark.unit

# docs/model.md, "Derived values the tests hold the code to"
EXPECTED = {
    "set1_light_contact": {
        "r_b": 0.034893,
        "F_cls": 720.52,
        "K_s": 60.88,
        "D_s": 0.1826,
        "I_t": 2.4e-3,
        "S_y": 1.2137e9,
        "omega_c": 2.798e-8,
        "B": 0.4480,
        "sigma_s": 6.9948e-7,
        "y_s": 6.4347e-8,
    },
    "set2_heavy_contact": {
        "r_b": 0.033192,
        "F_cls": 709.54,
        "K_s": 275.4,
        "D_s": 0.1653,
        "I_t": 2.4e-3,
        "S_y": 1.3764e9,
        "omega_c": 3.598e-8,
        "B": 0.5236,
        "sigma_s": 8.9959e-7,
        "y_s": 6.4347e-8,
    },
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_derived_quantities_match_model_notes(name):
    got = derive(preset(name)).summary_dict()
    for key, want in EXPECTED[name].items():
        assert got[key] == pytest.approx(want, rel=1e-3), key


def test_flat_face_has_its_own_balance_radius():
    d = derive(preset("set1_flat_face"))
    assert d.balance_radius == pytest.approx(0.035345, rel=1e-3)
    assert d.closing_force == pytest.approx(680.68, rel=1e-3)


def test_presets_load_and_differ_as_documented():
    base = preset("set1_light_contact")
    assert preset("set1_no_contact").surface_sigma == 1e-7
    assert preset("set1_flat_face").coning == 0.0
    nc = preset("set1_no_contact")
    assert {k for k, v in nc.as_dict().items() if v != base.as_dict()[k]} == {"surface_sigma"}
    flat, paper = preset("set1_flat_face").as_dict(), preset("set1_flat_face_paper").as_dict()
    assert {k for k, v in paper.items() if v != flat[k]} == {"hydrostatic_model"}
    assert paper["hydrostatic_model"] == "tilt_free"
    for name in ("set1_light_contact", "set1_no_contact", "set2_heavy_contact", "set1_flat_face"):
        assert preset(name).hydrostatic_model == "narrow_seal"
    s2 = preset("set2_heavy_contact")
    assert (s2.shaft_speed, s2.rotor_runout, s2.coning, s2.outer_pressure) == (
        2000.0,
        1e-3,
        8e-4,
        4e5,
    )
    for f in config_dir().glob("set*.yaml"):
        assert load_parameter_file(f)["fidelity"] in ("live", "reference")


@pytest.mark.parametrize(
    "changes, name",
    [
        ({"inner_radius": 0.04, "outer_radius": 0.04}, "inner_radius"),
        ({"inner_radius": 0.05}, "inner_radius"),
        ({"clearance": 0.0}, "clearance"),
        ({"clearance": -1e-6}, "clearance"),
        ({"surface_sigma": 0.0}, "surface_sigma"),
        ({"surface_sigma": float("nan")}, "surface_sigma"),
        ({"shaft_speed": 0.0}, "shaft_speed"),
        ({"shaft_speed": float("inf")}, "shaft_speed"),
        ({"viscosity": float("nan")}, "viscosity"),
        ({"static_misalignment": 0.019, "rotor_runout": 0.005}, "static_misalignment"),
        ({"outer_pressure": 1e5}, "outer_pressure"),
        ({"fidelity": "fast"}, "fidelity"),
        ({"n_theta": 7}, "n_theta"),
        ({"n_theta": 32.5}, "n_theta"),
        ({"poisson_ratio": 0.5}, "poisson_ratio"),
        ({"coning": -1e-4}, "coning"),
        ({"hydrostatic_model": "linear"}, "hydrostatic_model"),
        ({"hydrostatic_model": "tilt_free"}, "hydrostatic_model"),  # set 1 is coned
        ({"hydrostatic_model": "tilt_free", "coning": 1e-6}, "hydrostatic_model"),
    ],
)
def test_invalid_values_are_refused_naming_parameter_value_and_range(changes, name):
    with pytest.raises(ParameterError) as err:
        SealParameters(**changes)
    msg = str(err.value)
    assert f"'{name}'" in msg
    assert "must" in msg  # states the allowed range / relation
    value = changes[name]
    if isinstance(value, float) and math.isfinite(value):
        assert repr(value) in msg


def test_unknown_parameter_in_file_is_refused(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("simulator:\n  ros__parameters:\n    shaft_sped: 100.0\n")
    with pytest.raises(ParameterError, match="shaft_sped"):
        SealParameters.from_file(f)


def test_file_without_section_is_refused(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("monitor:\n  ros__parameters:\n    x: 1\n")
    with pytest.raises(ParameterError, match="ros__parameters"):
        SealParameters.from_file(f)


def test_wildcard_section_and_string_numbers(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    shaft_speed: '1500'\n    n_theta: 48.0\n")
    p = SealParameters.from_file(f)
    assert p.shaft_speed == 1500.0 and p.n_theta == 48 and isinstance(p.n_theta, int)


def test_tilt_free_reading_leaves_the_derived_quantities_unchanged():
    """At zero tilt the flat face's gap is uniform (h_i = h_o): the regular form of Eq. 15 is then
    the linear profile, so F_o(C0), r_b, F_cls (Eqs. 16-17) and what follows do not move."""
    narrow = preset("set1_flat_face")
    tilt_free = narrow.replace(hydrostatic_model="tilt_free")
    assert opening_force_at_rest(tilt_free) == pytest.approx(
        opening_force_at_rest(narrow), rel=1e-13
    )
    a, b = derive(narrow).summary_dict(), derive(tilt_free).summary_dict()
    for key in a:
        assert b[key] == pytest.approx(a[key], rel=1e-12), key
    # and the profile itself is the linear one in both readings
    r = np.linspace(narrow.inner_radius, narrow.outer_radius, 11)
    h = narrow.clearance
    lin = narrow.inner_pressure + (narrow.outer_pressure - narrow.inner_pressure) * np.linspace(
        0.0, 1.0, 11
    )
    np.testing.assert_allclose(static_pressure(narrow, r, h, h), lin, rtol=1e-14)
    np.testing.assert_allclose(static_pressure(tilt_free, r, h, h), lin, rtol=1e-14)


def test_no_balance_radius_is_refused():
    with pytest.raises(ParameterError, match="spring_force"):
        derive(SealParameters(spring_force=5000.0))


def test_every_parameter_is_documented():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "parameters.md").read_text()
    for name in PARAMETER_SPECS:
        assert f"`{name}`" in doc, name
    from seal_sim_pkg.core.params import SIMULATOR_NODE_SPECS

    for name, (spec, _default, _runtime) in SIMULATOR_NODE_SPECS.items():
        assert f"| `{name}` | {spec.unit} |" in doc, name
