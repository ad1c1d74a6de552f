"""Validated settings of the monitor (docs/alarms.md); ROS-free.

The same names are the monitor node's parameters (``config/monitor.yaml``); indicator
setpoints are nested: ``film_margin.alert``, ``film_margin.danger``, ...
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from seal_sim_pkg.interface.contract import NODE_MONITOR
from seal_sim_pkg.interface.files import load_ros_parameters
from seal_sim_pkg.interface.paramspec import ParameterError, ParamSpec

from .alarms import Setpoints

__all__ = [
    "INDICATORS",
    "NODE_ONLY_PARAMETERS",
    "SETTING_SPECS",
    "IndicatorSpec",
    "MonitorSettings",
    "SettingsError",
]


#: parameters of the monitor node that are not analysis settings (read-only at run time)
NODE_ONLY_PARAMETERS = ("use_contact_channel", "hardware_id", "spectrum_rate_hz")


class SettingsError(ParameterError):
    """A monitor setting outside its allowed range (names setting, value, range)."""


@dataclass(frozen=True)
class IndicatorSpec:
    """A contact indicator: unit, direction, default setpoints and why they are what they are."""

    name: str
    unit: str
    high_is_bad: bool
    alert: float
    danger: float
    deadband: float
    description: str
    why: str


#: Default setpoints of the meter indicators (measured: docs/alarms.md, "The meters")
TORQUE_RISE_ALERT = 0.15  # live without contact up to 0.102 (docs/alarms.md)
TORQUE_RISE_DANGER = 0.5
TORQUE_RISE_DEADBAND = 0.02
TEMPERATURE_RATE_ALERT = 4.0
TEMPERATURE_RATE_DANGER = 10.0
TEMPERATURE_RATE_DEADBAND = 0.5

#: The contact indicators, their default setpoints and the reason for them (docs/alarms.md).
INDICATORS: dict[str, IndicatorSpec] = {
    s.name: s
    for s in (
        IndicatorSpec(
            "film_margin",
            "sigma",
            False,
            4.0,
            3.0,
            0.25,
            "minimum film thickness over the window divided by the composite roughness sigma",
            "the paper's 3 sigma / 4 sigma lines: above 4 sigma hardly an asperity reaches across "
            "the film; at 3 sigma the asperity contact pressure (Jackson-Green) carries "
            "measurable load",
        ),
        IndicatorSpec(
            "contact_force",
            "N",
            True,
            1.0,
            50.0,
            0.5,
            "largest asperity contact axial force over the window (load / AE channel)",
            "1 N is far above the channel's numerical floor (no-contact runs: < 1e-6 N) and marks "
            "sustained asperity contact; 50 N is several percent of the closing force, the "
            "heavy-contact regime of set 2 (hundreds of N per impact)",
        ),
        IndicatorSpec(
            "nonsync_fraction",
            "-",
            True,
            0.05,
            0.15,
            0.01,
            "fraction of the tilt vibration energy (orders > 0.25) away from integer shaft orders",
            "a noncontacting seal tracks its rotor run-out: nearly all energy at order 1 and its "
            "harmonics; impacts add aperiodic, broadband energy",
        ),
        IndicatorSpec(
            "harmonic_count",
            "-",
            True,
            2.0,
            4.0,
            0.5,
            "number of integer orders 2..20 whose amplitude exceeds harmonic_threshold of order 1",
            "contact forces are impulsive once per revolution or more: they excite harmonics "
            "that a "
            "film-borne stator (nearly linear) does not have",
        ),
        IndicatorSpec(
            "poincare_scatter",
            "-",
            True,
            0.02,
            0.08,
            0.005,
            "best return error of the once-per-revolution tilt points over periods 1..8, "
            "relative to the orbit size",
            "periodic motion (contact-free or light, period-k) returns to within solver noise "
            "(< 1 %); "
            "heavy contact makes the motion aperiodic (several % to tens of %)",
        ),
        IndicatorSpec(
            "torque_rise",
            "-",
            True,
            TORQUE_RISE_ALERT,
            TORQUE_RISE_DANGER,
            TORQUE_RISE_DEADBAND,
            "friction torque over n J (the film's apparent viscosity, J its shear integral) over "
            "its running baseline, minus 1 (meter stream; the baseline follows with "
            "torque_baseline_s and holds while alarmed)",
            "viscous torque is mu n J, so T / (n J) stays put without contact whatever the speed "
            "and the film; asperity friction adds torque at once (docs/alarms.md)",
        ),
        IndicatorSpec(
            "temperature_rate",
            "K/s",
            True,
            TEMPERATURE_RATE_ALERT,
            TEMPERATURE_RATE_DANGER,
            TEMPERATURE_RATE_DEADBAND,
            "rate of rise of the face temperature, least squares over temperature_rate_window_s "
            "(meter stream)",
            "frictional heating of contact warms the face faster than the viscous film does "
            "once running; set above the fastest warm-up of a start (docs/alarms.md)",
        ),
    )
}


#: Ranges of the monitor's settings (the simulator's ParamSpec: same messages, same range text).
SETTING_SPECS: dict[str, ParamSpec] = {
    "surface_sigma": ParamSpec(
        "m",
        "composite roughness sigma of the monitored seal (film margin unit)",
        0.0,
        1e-5,
        low_inclusive=False,
    ),
    "clearance": ParamSpec(
        "m",
        "set-point clearance C0 of the monitored seal (h_min / C0 in the status)",
        0.0,
        1e-3,
        low_inclusive=False,
    ),
    "samples_per_revolution": ParamSpec(
        "-", "order-tracking resolution (samples per shaft revolution)", 16, 1024, integer=True
    ),
    "spectrum_revolutions": ParamSpec(
        "rev", "revolutions per spectrum segment (order resolution 1/this)", 2, 256, integer=True
    ),
    "spectrum_averages": ParamSpec(
        "-", "segments averaged per spectrum (50 % overlap)", 1, 64, integer=True
    ),
    "max_order": ParamSpec(
        "-", "highest shaft order in the published spectrum", 1, 100, integer=True
    ),
    "poincare_points": ParamSpec(
        "-", "once-per-revolution points kept for the scatter measure", 10, 4096, integer=True
    ),
    "harmonic_threshold": ParamSpec(
        "-",
        "harmonic counted when above this fraction of the order-1 amplitude",
        0.0,
        1.0,
        low_inclusive=False,
    ),
    "on_delay_s": ParamSpec(
        "s", "alarm on-delay: a setpoint must be violated this long (data time)", 0.0, 60.0
    ),
    "off_delay_s": ParamSpec(
        "s", "alarm off-delay: back inside setpoint - deadband this long to clear", 0.0, 600.0
    ),
    "stale_timeout_s": ParamSpec("s", "no data for this long (node clock) -> STALE", 0.05, 600.0),
    "keyphasor_timeout_s": ParamSpec(
        "s", "no shaft revolution for this long (data time) -> keyphasor lost", 0.01, 600.0
    ),
    "stuck_time_s": ParamSpec(
        "s", "a tilt or film channel exactly constant this long -> stuck channel", 0.01, 600.0
    ),
    "clock_fault_hold_s": ParamSpec(
        "s",
        "after the data clock went back or repeated: STALE until it has run forward this long",
        0.0,
        600.0,
    ),
    "tilt_ok_max_rad": ParamSpec(
        "rad",
        "tilt transducer OK range: |gamma_xi|, |gamma_eta| up to this",
        0.0,
        1.0,
        low_inclusive=False,
    ),
    "gap_ok_min_C0": ParamSpec(
        "C0", "film-thickness transducer OK range: lower end, in units of C0", -100.0, 0.0
    ),
    "gap_ok_max_C0": ParamSpec(
        "C0",
        "film-thickness transducer OK range: upper end, in units of C0",
        0.0,
        1.0e4,
        low_inclusive=False,
    ),
    "film_source": ParamSpec(
        "-",
        "the film margin from the model's h_min channel, or from the proximity probes (the plane "
        "through the three gaps, extended over the dam with the known coning), as a rig has it",
        choices=("h_min", "probes"),
    ),
    "inner_radius": ParamSpec("m", "inner radius of the sealing dam r_i (probe film)", 1.0e-3, 2.0),
    "outer_radius": ParamSpec("m", "outer radius of the sealing dam r_o (probe film)", 1.0e-3, 2.0),
    "coning": ParamSpec("rad", "face coning beta (probe film)", 0.0, 0.01),
    "probe_radius": ParamSpec(
        "m", "radius of the proximity probes; 0 = the outer radius", 0.0, 2.0
    ),
    "probe_consistency_C0": ParamSpec(
        "C0",
        "a probe reading farther than this from what the other channels imply is not OK",
        0.0,
        10.0,
        low_inclusive=False,
    ),
    "contact_force_ok_max_N": ParamSpec(
        "N", "contact (load) channel OK range: up to this", 0.0, 1.0e9, low_inclusive=False
    ),
    "torque_baseline_s": ParamSpec(
        "s",
        "time constant of the friction torque's running baseline (torque_rise; data time)",
        0.0,
        3600.0,
        low_inclusive=False,
    ),
    "temperature_rate_window_s": ParamSpec(
        "s",
        "window of the face temperature's rate of rise (temperature_rate; data time; it must "
        "hold 3 meter blocks: 0.03 s at the simulator's 10 ms blocks)",
        0.03,
        600.0,
    ),
}


@dataclass(frozen=True)
class MonitorSettings:
    """Validated settings of the monitor (the monitor node's parameters, config/monitor.yaml)."""

    surface_sigma: float = 7.0e-7
    clearance: float = 5.0e-6
    samples_per_revolution: int = 64
    spectrum_revolutions: int = 8
    spectrum_averages: int = 4
    max_order: int = 10
    poincare_points: int = 32
    harmonic_threshold: float = 0.02
    on_delay_s: float = 0.0
    off_delay_s: float = 1.0
    stale_timeout_s: float = 1.0
    keyphasor_timeout_s: float = 0.5
    stuck_time_s: float = 0.5
    clock_fault_hold_s: float = 0.5
    tilt_ok_max_rad: float = 0.05
    gap_ok_min_C0: float = -1.0
    gap_ok_max_C0: float = 400.0
    contact_force_ok_max_N: float = 1.0e5
    film_source: str = "h_min"
    inner_radius: float = 0.03
    outer_radius: float = 0.04
    coning: float = 1.0e-4
    probe_radius: float = 0.0
    probe_consistency_C0: float = 0.1
    torque_baseline_s: float = 10.0
    temperature_rate_window_s: float = 1.0
    #: stator-fixed angles of the proximity probes from the xi axis (deg), as the simulator's
    probe_angles_deg: tuple[float, ...] = (0.0, 120.0, 240.0)
    latching: bool = False
    #: per indicator: {"alert", "danger", "deadband", "enabled"}
    indicators: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, spec in SETTING_SPECS.items():
            try:
                spec.check(name, getattr(self, name))
            except ParameterError as exc:
                raise SettingsError(str(exc)) from None
        if not isinstance(self.latching, bool):
            raise SettingsError(f"parameter 'latching' = {self.latching!r} must be true or false")
        angles = tuple(self.probe_angles_deg)
        if not 1 <= len(angles) <= 8:
            raise SettingsError(
                f"parameter 'probe_angles_deg' = {list(angles)!r} must list 1-8 angles"
            )
        for a in angles:
            try:
                ParamSpec("deg", "probe angle", -360.0, 360.0).check("probe_angles_deg", a)
            except ParameterError as exc:
                raise SettingsError(str(exc)) from None
        object.__setattr__(self, "probe_angles_deg", tuple(float(a) for a in angles))
        if not self.inner_radius < self.outer_radius:
            raise SettingsError(
                f"parameter 'inner_radius' = {self.inner_radius!r} must be below 'outer_radius' "
                f"= {self.outer_radius!r}"
            )
        if self.probe_radius and not self.inner_radius <= self.probe_radius <= self.outer_radius:
            raise SettingsError(
                f"parameter 'probe_radius' = {self.probe_radius!r} must be on the dam "
                f"[{self.inner_radius:g}, {self.outer_radius:g}] m (0: the outer radius)"
            )
        if self.film_source == "probes" and len(angles) < 3:
            raise SettingsError("parameter 'film_source' = 'probes' needs at least 3 probes")
        for ind, vals in self.indicators.items():
            if ind not in INDICATORS:
                raise SettingsError(f"unknown indicator '{ind}'; known: {', '.join(INDICATORS)}")
            unknown = set(vals) - {"alert", "danger", "deadband", "enabled"}
            if unknown:
                raise SettingsError(
                    f"unknown setting(s) {', '.join(sorted(unknown))} of indicator '{ind}'"
                )
        for ind in INDICATORS:
            try:
                self.setpoints(ind)
            except ValueError as exc:
                raise SettingsError(f"indicator '{ind}': {exc}") from None

    def indicator_value(self, ind: str, key: str) -> Any:
        """One setting (alert, danger, deadband, enabled) of an indicator, default if not set."""
        spec = INDICATORS[ind]
        default = {
            "alert": spec.alert,
            "danger": spec.danger,
            "deadband": spec.deadband,
            "enabled": True,
        }[key]
        return self.indicators.get(ind, {}).get(key, default)

    def enabled(self, ind: str) -> bool:
        """Whether the indicator takes part in the alarm."""
        return bool(self.indicator_value(ind, "enabled"))

    def setpoints(self, ind: str) -> Setpoints:
        """The alarm setpoints of an indicator with the shared delays and latching."""
        spec = INDICATORS[ind]
        return Setpoints(
            alert=float(self.indicator_value(ind, "alert")),
            danger=float(self.indicator_value(ind, "danger")),
            high_is_bad=spec.high_is_bad,
            deadband=float(self.indicator_value(ind, "deadband")),
            on_delay_s=self.on_delay_s,
            off_delay_s=self.off_delay_s,
            latching=self.latching,
        )

    def replace(self, **changes: Any) -> MonitorSettings:
        """A copy with flat (``film_margin.alert``) or plain names changed, validated."""
        plain = {k: v for k, v in changes.items() if "." not in k}
        inds = {k: dict(v) for k, v in self.indicators.items()}
        for k, v in changes.items():
            if "." in k:
                ind, key = k.split(".", 1)
                if ind not in INDICATORS:
                    raise SettingsError(f"unknown indicator '{ind}' in parameter '{k}'")
                inds.setdefault(ind, {})[key] = v
        unknown = set(plain) - set(SETTING_SPECS) - {"latching", "probe_angles_deg"}
        if unknown:
            raise SettingsError(f"unknown monitor parameter(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, indicators=inds, **plain)

    @classmethod
    def from_flat(cls, values: Mapping[str, Any]) -> MonitorSettings:
        """Settings from flat names (``film_margin.alert``), as the node declares them."""
        return cls().replace(**dict(values))

    def flat(self) -> dict[str, Any]:
        """All settings with flat names (as the node declares them)."""
        out: dict[str, Any] = {name: getattr(self, name) for name in SETTING_SPECS}
        out["latching"] = self.latching
        out["probe_angles_deg"] = list(self.probe_angles_deg)
        for ind in INDICATORS:
            for key in ("alert", "danger", "deadband", "enabled"):
                v = self.indicator_value(ind, key)
                out[f"{ind}.{key}"] = bool(v) if key == "enabled" else float(v)
        return out


def load_monitor_file(path: str | Path, node_name: str = NODE_MONITOR) -> dict[str, Any]:
    """Flat parameter names from the ``monitor`` (or ``/**``) section of a ROS 2 params file."""
    try:
        return load_ros_parameters(path, node_name)
    except ParameterError as exc:
        raise SettingsError(str(exc)) from None
