"""Validated parameter set of the FMS face seal model (SI units throughout).

One frozen dataclass, :class:`SealParameters`, holds everything in Tables 1-2 of
Varney & Green plus operating conditions, grid and solver settings. Every field
has a specification (:data:`PARAMETER_SPECS`) with unit, meaning and allowed
range; :meth:`SealParameters.validate` refuses bad input before anything runs,
naming the parameter, the value and the allowed range. Derived quantities
(r_b, F_cls, K_s, D_s, I_t, S_y, omega_c, B, sigma_s, y_s) are computed once by
:func:`derive` (docs/model.md).

Parameter files are ROS 2 parameter YAML files (``simulator: ros__parameters:``
or ``/**: ros__parameters:``) so the offline tools and the simulator node read
the same presets (:mod:`seal_sim_pkg.interface.files`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypedDict

import numpy as np

from ..interface.contract import NODE_SIMULATOR
from ..interface.files import config_dir, load_ros_parameters, preset_path
from ..interface.paramspec import ParameterError, ParamSpec

__all__ = [
    "CONTROL_PARAMETERS",
    "FIDELITY_LEVELS",
    "FIDELITY_SETTINGS",
    "HYDROSTATIC_MODELS",
    "PARAMETER_SPECS",
    "SIMULATOR_NODE_SPECS",
    "UNIFORM_GRID_SETTINGS",
    "Derived",
    "ParamSpec",
    "ParameterError",
    "SealParameters",
    "config_dir",
    "derive",
    "load_parameter_file",
    "preset_path",
]

#: Readings of Eq. 15 (parameter ``hydrostatic_model``, docs/model.md "Fluid film"): index =
#: the value the kernels read from the constant vector.
HYDROSTATIC_MODELS = ("narrow_seal", "tilt_free")

#: Specification of every parameter, in the order of docs/parameters.md.
PARAMETER_SPECS: dict[str, ParamSpec] = {
    # operating conditions
    "shaft_speed": ParamSpec("rad/s", "rotor shaft speed n", 0.0, 2.0e4, low_inclusive=False),
    "rotor_runout": ParamSpec("rad", "rotor tilt run-out magnitude gamma_r", 0.0, 0.02),
    "static_misalignment": ParamSpec(
        "rad", "static stator misalignment gamma_st (about the xi axis)", -0.02, 0.02
    ),
    "inner_pressure": ParamSpec(
        "Pa", "absolute fluid pressure at the inner radius P_i", 0.0, 1.0e8
    ),
    "outer_pressure": ParamSpec(
        "Pa", "absolute fluid pressure at the outer radius P_o", 0.0, 1.0e8
    ),
    "viscosity": ParamSpec("Pa s", "dynamic viscosity of the sealed fluid mu", 1.0e-6, 10.0),
    # seal geometry and support (Table 2)
    "inner_radius": ParamSpec(
        "m", "inner radius of the sealing dam r_i", 1.0e-3, 2.0, low_inclusive=False
    ),
    "outer_radius": ParamSpec(
        "m", "outer radius of the sealing dam r_o", 1.0e-3, 2.0, low_inclusive=False
    ),
    "clearance": ParamSpec(
        "m", "set-point centreline clearance C0", 0.0, 1.0e-3, low_inclusive=False
    ),
    "coning": ParamSpec("rad", "face coning beta (converging towards the inner radius)", 0.0, 0.01),
    "stator_mass": ParamSpec("kg", "mass of the flexibly mounted stator m", 1.0e-3, 1.0e3),
    "radius_of_gyration": ParamSpec("m", "radius of gyration r_g; I_t = m r_g^2", 1.0e-3, 2.0),
    "axial_stiffness": ParamSpec(
        "N/m", "secondary-seal axial stiffness K_sz", 0.0, 1.0e10, low_inclusive=False
    ),
    "axial_damping": ParamSpec("N s/m", "secondary-seal axial damping D_sz", 0.0, 1.0e7),
    "spring_force": ParamSpec("N", "support spring force F_spr (constant)", 0.0, 1.0e6),
    # surface (Table 1)
    "surface_sigma": ParamSpec(
        "m", "composite surface height standard deviation sigma", 1.0e-9, 1.0e-5
    ),
    "plasticity_index": ParamSpec(
        "-", "plasticity index psi (fixes the yield strength S_y)", 0.0, 100.0, low_inclusive=False
    ),
    "elastic_modulus": ParamSpec("Pa", "composite (equivalent) elastic modulus E", 1.0e6, 1.0e13),
    "poisson_ratio": ParamSpec("-", "Poisson ratio nu (for C(nu))", 0.0, 0.5, high_inclusive=False),
    "asperity_density": ParamSpec("1/m^2", "areal asperity density eta", 1.0e6, 1.0e16),
    "asperity_radius": ParamSpec("m", "asperity radius of curvature R", 1.0e-9, 1.0e-2),
    # model readings
    "hydrostatic_model": ParamSpec(
        "-",
        "hydrostatic film, Eq. 15: narrow_seal (the regular form on each radial line, tilt "
        "included) or tilt_free (the linear profile from P_i to P_o, flat face only)",
        choices=HYDROSTATIC_MODELS,
    ),
    # friction and heat: the bench's torque meter, leakage meter and face thermocouple
    "friction_coefficient": ParamSpec(
        "-",
        "boundary friction coefficient f of the asperity contact (shear stress f P_c; "
        "carbon-graphite against hard faces 0.05-0.1, docs/model.md)",
        0.0,
        1.0,
    ),
    "face_heat_capacity": ParamSpec(
        "J/K",
        "heat capacity C_th of the stator face ring, the lumped thermal node",
        0.0,
        1.0e6,
        low_inclusive=False,
    ),
    "face_heat_conductance": ParamSpec(
        "W/K",
        "thermal conductance G_th from the stator face ring to the sealed fluid",
        0.0,
        1.0e6,
        low_inclusive=False,
    ),
    "stator_heat_fraction": ParamSpec(
        "-", "fraction of the friction power that heats the stator face ring", 0.0, 1.0
    ),
    "fluid_temperature": ParamSpec(
        "K",
        "temperature T_f of the sealed fluid (the face ring's heat sink)",
        0.0,
        1.0e3,
        low_inclusive=False,
    ),
    "thermal_coning": ParamSpec(
        "-",
        "coning follows the face temperature: beta = coning + thermal_coning_coefficient "
        "(T - T_f); false keeps beta fixed (the paper)",
        boolean=True,
    ),
    "thermal_coning_coefficient": ParamSpec(
        "rad/K", "thermal coning k_beta per kelvin of face temperature rise", 0.0, 1.0e-3
    ),
    "meter_rate": ParamSpec(
        "Hz",
        "rate at which leakage, friction torque and face temperature are evaluated (every "
        "k-th sample, k = round(sample_rate / meter_rate) >= 1; held in between)",
        1.0,
        1.0e6,
    ),
    # instruments / output
    "sample_rate": ParamSpec(
        "Hz", "output sample rate of the streamed / recorded series", 1.0, 1.0e6
    ),
    "tau_end": ParamSpec(
        "rad", "run length in normalised time tau = n t", 0.0, 1.0e7, low_inclusive=False
    ),
    # numerics
    "fidelity": ParamSpec(
        "-",
        "grid and tolerance preset: live, reference, fine (the convergence study's fine run) or "
        "custom",
        choices=("live", "reference", "fine", "custom"),
    ),
    "n_theta": ParamSpec(
        "-", "circumferential nodes N_theta (fidelity 'custom')", 8, 1024, integer=True
    ),
    "theta_grading": ParamSpec(
        "-",
        "grading of the circumferential grid (fidelity 'custom'): node spacing at the line of "
        "thinnest film over the uniform spacing 2 pi / N_theta (1 = uniform; the spacing "
        "opposite is 1/theta_grading times the uniform one), at large relative tilt",
        0.02,
        1.0,
    ),
    "theta_grading_tilt": ParamSpec(
        "-",
        "relative tilt, in units of sigma / r_o, below which the grid eases from theta_grading "
        "towards uniform (fidelity 'custom'); 0 = theta_grading at every tilt",
        0.0,
        1.0e4,
    ),
    "theta_refinements": ParamSpec(
        "-",
        "how many times the circumferential grid may refine itself during a run (fidelity "
        "'custom'): N_theta doubles and theta_grading halves the first time the relative tilt "
        "makes the contact band, about sqrt(sigma / (r_o g)) wide, narrower than the grid's "
        "finest spacing; 0 = the grid of n_theta lines throughout",
        0,
        4,
        integer=True,
    ),
    "n_radial": ParamSpec(
        "-",
        "Gauss-Legendre radial nodes for the fluid film (fidelity 'custom')",
        2,
        64,
        integer=True,
    ),
    "radial_grading": ParamSpec(
        "-",
        "end grading a of the film's radial rule (fidelity 'custom'): Gauss-Legendre nodes x "
        "mapped by s = 1/2 + tanh(a x) / (2 tanh a), denser towards both radii, where the thin "
        "end of a tilted line is; 0 = Gauss-Legendre",
        0.0,
        4.0,
    ),
    "n_radial_refined": ParamSpec(
        "-",
        "Gauss-Legendre radial nodes of the film once the circumferential grid has refined "
        "itself (fidelity 'custom'; theta_refinements > 0): the thin edge's layer narrows with "
        "the tilt as the contact band does; 0 = n_radial throughout",
        0,
        64,
        integer=True,
    ),
    "n_radial_contact": ParamSpec(
        "-",
        "Gauss-Legendre radial nodes over the contacting part of a line (fidelity 'custom')",
        2,
        64,
        integer=True,
    ),
    "rtol": ParamSpec(
        "-", "relative tolerance of the integrator (fidelity 'custom')", 1.0e-12, 1.0e-2
    ),
    "atol": ParamSpec(
        "-", "absolute tolerance on the scaled state (fidelity 'custom')", 1.0e-14, 1.0e-2
    ),
    "integrator": ParamSpec(
        "-",
        "Rosenbrock method (fidelity 'custom'): ros34pw2 (order 3, L-stable W-method) or "
        "shampine4 (order 4, PI control)",
        choices=("ros34pw2", "shampine4"),
    ),
}


#: Grid and tolerances of the named fidelity levels (see docs/validation.md for how chosen).
class Numerics(TypedDict):
    """Grid, tolerances and integrator of a run (see :data:`FIDELITY_SETTINGS`)."""

    n_theta: int
    theta_grading: float
    theta_grading_tilt: float
    theta_refinements: int
    n_radial: int
    radial_grading: float
    n_radial_refined: int
    n_radial_contact: int
    rtol: float
    atol: float
    integrator: str


FIDELITY_SETTINGS: dict[str, Numerics] = {
    "live": {
        "n_theta": 32,
        "theta_grading": 0.25,
        "theta_grading_tilt": 4.0,
        # up to 128 lines where the contact band is narrower than the grid's spacing
        # (docs/validation.md, "The fluid-gap floor")
        "theta_refinements": 2,
        # 10 radial nodes: the film's layer at the thin end of a steeply tilted line
        # (docs/validation.md, "The convergence set"); 5 before it
        "n_radial": 10,
        "radial_grading": 0.0,
        # reference's 16 once the grid has refined: at such tilts 10 miss the thin edge's
        # layer (docs/validation.md, "The fluid-gap floor")
        "n_radial_refined": 16,
        "n_radial_contact": 6,
        "rtol": 1.5e-3,
        "atol": 1.5e-3,
        "integrator": "shampine4",
    },
    "reference": {
        "n_theta": 32,
        "theta_grading": 0.25,
        "theta_grading_tilt": 4.0,
        "theta_refinements": 2,
        # 16 radial nodes (8 before the convergence set, docs/validation.md)
        "n_radial": 16,
        "radial_grading": 0.0,
        "n_radial_refined": 16,
        "n_radial_contact": 6,
        "rtol": 1.0e-5,
        "atol": 1.0e-5,
        "integrator": "ros34pw2",
    },
    # the fine run of the convergence study (docs/validation.md): what the levels are held to
    "fine": {
        "n_theta": 256,
        "theta_grading": 0.25,
        "theta_grading_tilt": 4.0,
        "theta_refinements": 0,
        "n_radial": 16,
        "radial_grading": 0.0,
        "n_radial_refined": 0,
        "n_radial_contact": 16,
        "rtol": 1.0e-7,
        "atol": 1.0e-7,
        "integrator": "ros34pw2",
    },
}
#: the named levels from coarse to fine (``seal-rig simulate --check-convergence`` checks a run
#: against the next one)
FIDELITY_LEVELS = ("live", "reference", "fine")
#: the fidelity levels before the graded grid (uniform 32 lines), for comparisons
UNIFORM_GRID_SETTINGS: dict[str, Numerics] = {
    "live": {
        "n_theta": 32,
        "theta_grading": 1.0,
        "theta_grading_tilt": 0.0,
        "theta_refinements": 0,
        "n_radial": 5,
        "radial_grading": 0.0,
        "n_radial_refined": 0,
        "n_radial_contact": 6,
        "rtol": 2.5e-3,
        "atol": 2.5e-3,
        "integrator": "shampine4",
    },
    "reference": {
        "n_theta": 32,
        "theta_grading": 1.0,
        "theta_grading_tilt": 0.0,
        "theta_refinements": 0,
        "n_radial": 6,
        "radial_grading": 0.0,
        "n_radial_refined": 0,
        "n_radial_contact": 6,
        "rtol": 3.0e-5,
        "atol": 3.0e-5,
        "integrator": "ros34pw2",
    },
}

_CONTROL_FIELDS = (
    "shaft_speed",
    "rotor_runout",
    "static_misalignment",
    "inner_pressure",
    "outer_pressure",
    "coning",
)


@dataclass(frozen=True)
class SealParameters:
    """Complete, validated input of one seal simulation (SI units).

    Defaults are parameter set 1 of the paper's Appendix (Tables 1 and 2) at the
    operating point of Fig. 5 (gamma_r = 2 mrad, gamma_st = 5 mrad, n = 1000 rad/s).
    """

    shaft_speed: float = 1000.0
    rotor_runout: float = 2.0e-3
    static_misalignment: float = 5.0e-3
    inner_pressure: float = 1.0e5
    outer_pressure: float = 5.0e5
    viscosity: float = 0.5e-3
    inner_radius: float = 0.03
    outer_radius: float = 0.04
    clearance: float = 5.0e-6
    coning: float = 0.1e-3
    stator_mass: float = 1.5
    radius_of_gyration: float = 0.04
    axial_stiffness: float = 1.0e5
    axial_damping: float = 300.0
    spring_force: float = 20.0
    surface_sigma: float = 7.0e-7
    plasticity_index: float = 5.0
    elastic_modulus: float = 24.0e9
    poisson_ratio: float = 0.3
    asperity_density: float = 4.2e11
    asperity_radius: float = 1.7e-6
    hydrostatic_model: str = "narrow_seal"
    friction_coefficient: float = 0.07
    face_heat_capacity: float = 50.0
    face_heat_conductance: float = 15.0
    stator_heat_fraction: float = 0.5
    fluid_temperature: float = 293.15
    thermal_coning: bool = False
    thermal_coning_coefficient: float = 1.4e-5
    meter_rate: float = 2048.0
    sample_rate: float = 20480.0
    tau_end: float = 2000.0
    fidelity: str = "live"
    n_theta: int = 32
    theta_grading: float = 1.0
    theta_grading_tilt: float = 0.0
    theta_refinements: int = 0
    n_radial: int = 5
    radial_grading: float = 0.0
    n_radial_refined: int = 0
    n_radial_contact: int = 6
    rtol: float = 1.0e-4
    atol: float = 1.0e-4
    integrator: str = "ros34pw2"

    def __post_init__(self) -> None:
        self.validate()

    # ------------------------------------------------------------------ validation
    def validate(self) -> None:
        """Refuse invalid values with an error naming parameter, value and range."""
        for f in dataclasses.fields(self):
            PARAMETER_SPECS[f.name].check(f.name, getattr(self, f.name))
        if not self.inner_radius < self.outer_radius:
            raise ParameterError(
                f"parameter 'inner_radius' = {self.inner_radius!r} must be smaller than "
                f"'outer_radius' = {self.outer_radius!r} (allowed: 0 < inner_radius < outer_radius)"
            )
        if not self.outer_pressure > self.inner_pressure:
            raise ParameterError(
                f"parameter 'outer_pressure' = {self.outer_pressure!r} must exceed "
                f"'inner_pressure' = {self.inner_pressure!r} (the model seals an "
                "outside-pressurised dam; the balance radius needs P_o > P_i)"
            )
        mean = 0.5 * (self.inner_radius + self.outer_radius)
        if self.outer_radius - self.inner_radius > mean:
            raise ParameterError(
                f"parameter 'outer_radius' = {self.outer_radius!r} with 'inner_radius' = "
                f"{self.inner_radius!r} is not a narrow seal: the narrow-seal Reynolds solution "
                "(Eqs. 15, 18) needs r_o - r_i <= r_m"
            )
        # Small-angle kinematics (Eq. 10) and a face geometry that does not overlap at rest:
        # with the rotor run-out fully uncompensated and the stator at its static misalignment,
        # the tilt may not exceed the angle the support can carry without the faces crossing
        # over the whole dam, i.e. r_o * (|gamma_st| + gamma_r) must stay below the dam width
        # times the small-angle bound (0.02 rad); and the coned gap must stay positive.
        tilt = abs(self.static_misalignment) + self.rotor_runout
        limit = 0.02
        if tilt > limit:
            raise ParameterError(
                f"parameters 'static_misalignment' = {self.static_misalignment!r} and "
                f"'rotor_runout' = {self.rotor_runout!r} give a worst-case relative tilt of "
                f"{tilt:g} rad: the faces would overlap at rest beyond the small-angle model; "
                f"|static_misalignment| + rotor_runout must be <= {limit:g} rad"
            )
        if self.hydrostatic_model == "tilt_free" and self.coning != 0.0:
            raise ParameterError(
                f"parameter 'hydrostatic_model' = {self.hydrostatic_model!r} is not allowed with "
                f"'coning' = {self.coning!r}: 'tilt_free' is the flat face's reading of Eq. 15 and "
                "must have coning = 0 (with coning > 0 it must be 'narrow_seal')"
            )
        if self.thermal_coning and self.hydrostatic_model == "tilt_free":
            raise ParameterError(
                f"parameter 'thermal_coning' = {self.thermal_coning!r} is not allowed with "
                f"'hydrostatic_model' = {self.hydrostatic_model!r}: thermal coning makes the face "
                "coned, and 'tilt_free' is defined for a flat face only (use 'narrow_seal')"
            )
        if self.surface_sigma**2 <= 3.717e-4 / (self.asperity_density * self.asperity_radius) ** 2:
            raise ParameterError(
                f"parameter 'surface_sigma' = {self.surface_sigma!r} is too small for "
                f"'asperity_density' = {self.asperity_density!r} and 'asperity_radius' = "
                f"{self.asperity_radius!r}: McCool's "
                "sigma_s^2 = sigma^2 - 3.717e-4/(eta R)^2 must be positive"
            )

    # ------------------------------------------------------------------ helpers
    def replace(self, **changes: Any) -> SealParameters:
        """A copy with ``changes`` applied (validated)."""
        unknown = set(changes) - set(PARAMETER_SPECS)
        if unknown:
            raise ParameterError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **_coerce(changes))

    def as_dict(self) -> dict[str, Any]:
        """Every parameter by name (as summary.json lists them)."""
        return dataclasses.asdict(self)

    def numerics(self) -> Numerics:
        """Grid and tolerances in force for the chosen fidelity."""
        if self.fidelity == "custom":
            return Numerics(
                n_theta=self.n_theta,
                theta_grading=self.theta_grading,
                theta_grading_tilt=self.theta_grading_tilt,
                theta_refinements=self.theta_refinements,
                n_radial=self.n_radial,
                radial_grading=self.radial_grading,
                n_radial_refined=self.n_radial_refined,
                n_radial_contact=self.n_radial_contact,
                rtol=self.rtol,
                atol=self.atol,
                integrator=self.integrator,
            )
        return Numerics(**FIDELITY_SETTINGS[self.fidelity])

    @property
    def moment_of_inertia(self) -> float:
        """Transverse mass moment of inertia I_t = m r_g^2 (kg m^2)."""
        return self.stator_mass * self.radius_of_gyration**2

    @classmethod
    def from_mapping(
        cls, values: Mapping[str, Any], base: SealParameters | None = None
    ) -> SealParameters:
        """Build from a name->value mapping, refusing unknown names."""
        base = base or cls()
        unknown = set(values) - set(PARAMETER_SPECS)
        if unknown:
            raise ParameterError(
                f"unknown parameter(s): {', '.join(sorted(unknown))}; known: see docs/parameters.md"
            )
        return dataclasses.replace(base, **_coerce(dict(values)))

    @classmethod
    def from_file(
        cls, path: str | Path, overrides: Mapping[str, Any] | None = None
    ) -> SealParameters:
        """Load a ROS 2 parameter file (simulator or /** section), then apply ``overrides``."""
        values = load_parameter_file(path)
        values.update(overrides or {})
        return cls.from_mapping(values)


CONTROL_PARAMETERS = _CONTROL_FIELDS


def load_parameter_file(path: str | Path) -> dict[str, Any]:
    """The simulator's parameters in a ROS 2 parameter file (its own section over ``/**``)."""
    return load_ros_parameters(path, NODE_SIMULATOR)


#: Parameters of the simulator node beyond the model's (docs/parameters.md, "Simulator node").
#: ``runtime`` marks the ones that may change while the node runs.
SIMULATOR_NODE_SPECS: dict[str, tuple[ParamSpec, Any, bool]] = {
    "block_duration": (
        ParamSpec("s", "simulated time covered by one published block", 1.0e-3, 1.0),
        0.01,
        False,
    ),
    "real_time_factor": (
        ParamSpec(
            "-",
            "pace: simulated s per wall s; 1 = wall time, 0 = as fast as possible "
            "(then simulated clock)",
            0.0,
            1.0e3,
        ),
        1.0,
        True,
    ),
    "speed_ramp_rate": (
        ParamSpec(
            "rad/s^2",
            "shaft acceleration used for run-time shaft_speed changes",
            0.0,
            1.0e6,
            low_inclusive=False,
        ),
        500.0,
        True,
    ),
    "probe_angles_deg": (
        ParamSpec(
            "deg",
            "stator-fixed angles of the proximity probes from the xi axis (list, 1-8 probes)",
            -360.0,
            360.0,
        ),
        [0.0, 120.0, 240.0],
        False,
    ),
    "probe_radius": (
        ParamSpec("m", "radius of the proximity probes; 0 = the outer radius", 0.0, 2.0),
        0.0,
        False,
    ),
    "probe_noise_std": (
        ParamSpec(
            "m",
            "Gaussian noise (standard deviation) added to h_min, the probe gaps and u_z",
            0.0,
            1.0e-5,
        ),
        0.0,
        True,
    ),
    "tilt_noise_std": (
        ParamSpec("rad", "Gaussian noise added to gamma_xi and gamma_eta", 0.0, 1.0e-3),
        0.0,
        True,
    ),
    "probe_resolution": (
        ParamSpec("m", "quantisation step of h_min, the probe gaps and u_z; 0 = none", 0.0, 1.0e-5),
        0.0,
        True,
    ),
    "noise_seed": (
        ParamSpec("-", "seed of the instrument noise generator", 0, 2**31 - 1, integer=True),
        0,
        False,
    ),
    "end_time": (
        ParamSpec(
            "s",
            "data time at which a scenario ends: the stream then goes on at the last operating "
            "point paced to wall time, so consumers hold their state until stopped; 0 = none",
            0.0,
            1.0e7,
        ),
        0.0,
        False,
    ),
    "wait_for_subscribers": (
        ParamSpec(
            "-",
            "start streaming only once this many subscribers are matched on each block topic",
            0,
            64,
            integer=True,
        ),
        0,
        False,
    ),
}


def _coerce(values: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, v in values.items():
        spec = PARAMETER_SPECS.get(name)
        if spec is None:
            raise ParameterError(f"unknown parameter '{name}'")
        if spec.boolean:
            if isinstance(v, str) and v.strip().lower() in ("true", "false"):
                v = v.strip().lower() == "true"
            elif isinstance(v, np.bool_):
                v = bool(v)
        elif spec.choices is None:
            if isinstance(v, str):
                try:
                    v = float(v)
                except ValueError:
                    raise ParameterError(
                        f"parameter '{name}' = {v!r} is not a number: must be {spec.range_text()}"
                    ) from None
            if (
                spec.integer
                and isinstance(v, (float, np.floating))
                and math.isfinite(v)
                and v == int(v)
            ):
                v = int(v)
            elif not spec.integer and isinstance(v, (int, np.integer)) and not isinstance(v, bool):
                v = float(v)
        out[name] = v
    return out


# ---------------------------------------------------------------------- derived quantities
@dataclass(frozen=True)
class Derived:
    """Quantities derived once from a parameter set (SI)."""

    balance_radius: float  #: r_b (m), from F_o(C0) = F_cls (Eqs. 16-17)
    closing_force: float  #: F_cls (N), Eq. 17
    angular_stiffness: float  #: K_s = K_sz r_s^2 / 2 (N m/rad)
    angular_damping: float  #: D_s = D_sz r_s^2 / 2 (N m s/rad)
    moment_of_inertia: float  #: I_t = m r_g^2 (kg m^2)
    yield_strength: float  #: S_y (Pa), from the plasticity index
    critical_interference: float  #: omega_c (m), Jackson-Green
    jg_exponent_b: float  #: B = 0.14 exp(23 S_y / E)
    asperity_sigma: float  #: sigma_s (m), McCool
    asperity_offset: float  #: y_s (m), McCool
    c_nu: float  #: C(nu) = 1.295 exp(0.736 nu)

    def summary_dict(self) -> dict[str, float]:
        """The derived quantities under the names summary.json uses."""
        return {
            "r_b": self.balance_radius,
            "F_cls": self.closing_force,
            "K_s": self.angular_stiffness,
            "D_s": self.angular_damping,
            "I_t": self.moment_of_inertia,
            "S_y": self.yield_strength,
            "omega_c": self.critical_interference,
            "B": self.jg_exponent_b,
            "sigma_s": self.asperity_sigma,
            "y_s": self.asperity_offset,
        }


def static_pressure(p: SealParameters, r: np.ndarray | float, h_i: float, h_o: float) -> np.ndarray:
    """Hydrostatic pressure, Eq. 15, for an axisymmetric gap varying linearly from h_i to h_o.

    ``narrow_seal``: the regular form of docs/model.md,
    P_s = P_o - (P_o - P_i)(1 - s) h_i^2 (h_o + h) / (h^2 (h_o + h_i)),  s = (r - r_i)/(r_o - r_i);
    ``tilt_free`` (flat face only): the linear profile P_s = P_o - (P_o - P_i)(1 - s). For the
    flat face at rest (h_i = h_o) the two are the same profile.
    """
    s = (np.asarray(r) - p.inner_radius) / (p.outer_radius - p.inner_radius)
    if p.hydrostatic_model == "tilt_free":
        return p.outer_pressure - (p.outer_pressure - p.inner_pressure) * (1.0 - s)
    h = h_i + (h_o - h_i) * s
    return p.outer_pressure - (p.outer_pressure - p.inner_pressure) * (1.0 - s) * h_i**2 * (
        h_o + h
    ) / (h**2 * (h_o + h_i))


#: the 64-node Gauss-Legendre rule of :func:`opening_force_at_rest`, computed once (an eigenvalue
#: problem of 2-3 ms: it made the validation of a sweep's cases, each through :func:`derive`, cost
#: minutes for 10,000 cases)
_GAUSS_LEGENDRE_64 = np.polynomial.legendre.leggauss(64)


def opening_force_at_rest(p: SealParameters) -> float:
    """F_o(C0), Eq. 16, at zero tilt and u_z = 0 with the case's own coning (N).

    Gauss-Legendre with 64 nodes across the dam: the integrand is rational in r with its pole
    (h = 0) outside the dam, so the rule is exact to rounding for any allowed coning (it agrees
    with adaptive quadrature to 1e-14 on the presets, tests/test_contact_table.py).
    """
    h_i = p.clearance
    h_o = p.clearance + p.coning * (p.outer_radius - p.inner_radius)
    x, w = _GAUSS_LEGENDRE_64
    half = 0.5 * (p.outer_radius - p.inner_radius)
    r = p.inner_radius + half * (x + 1.0)
    return 2.0 * math.pi * half * float(np.sum(w * static_pressure(p, r, h_i, h_o) * r))


def derive(p: SealParameters) -> Derived:
    """Derived quantities of docs/model.md (balance radius, support, Jackson-Green constants)."""
    f_open = opening_force_at_rest(p)
    rb2 = (
        p.outer_pressure * p.outer_radius**2
        - p.inner_pressure * p.inner_radius**2
        - (f_open - p.spring_force) / math.pi
    ) / (p.outer_pressure - p.inner_pressure)
    if not (p.inner_radius**2 < rb2 < p.outer_radius**2):
        raise ParameterError(
            f"no balance radius inside the dam: r_b^2 = {rb2:.6g} m^2 is outside "
            f"[{p.inner_radius**2:.6g}, {p.outer_radius**2:.6g}] m^2 for 'spring_force' = "
            f"{p.spring_force!r} "
            "and these pressures; lower spring_force or widen the pressure difference"
        )
    r_b = math.sqrt(rb2)
    f_cls = p.spring_force + math.pi * (
        p.outer_pressure * (p.outer_radius**2 - rb2) + p.inner_pressure * (rb2 - p.inner_radius**2)
    )
    c_nu = 1.295 * math.exp(0.736 * p.poisson_ratio)
    eta_r = p.asperity_density * p.asperity_radius
    sigma_s = math.sqrt(p.surface_sigma**2 - 3.717e-4 / eta_r**2)
    y_s = 0.045944 / eta_r
    s_y = (
        2.0
        * p.elastic_modulus
        * math.sqrt(sigma_s / p.asperity_radius)
        / (math.pi * c_nu * p.plasticity_index)
    )
    omega_c = (math.pi * c_nu * s_y / (2.0 * p.elastic_modulus)) ** 2 * p.asperity_radius
    b_exp = 0.14 * math.exp(23.0 * s_y / p.elastic_modulus)
    return Derived(
        balance_radius=r_b,
        closing_force=f_cls,
        angular_stiffness=p.axial_stiffness * r_b**2 / 2.0,
        angular_damping=p.axial_damping * r_b**2 / 2.0,
        moment_of_inertia=p.moment_of_inertia,
        yield_strength=s_y,
        critical_interference=omega_c,
        jg_exponent_b=b_exp,
        asperity_sigma=sigma_s,
        asperity_offset=y_s,
        c_nu=c_nu,
    )
