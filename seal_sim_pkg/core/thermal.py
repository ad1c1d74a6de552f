"""Lumped thermal model of the stator face ring and the thermal coning it causes.

One thermal node, the stator face ring (heat capacity C_th = ``face_heat_capacity``), heated by
the part q = ``stator_heat_fraction`` of the friction power P(t) (viscous shear and asperity
friction, :func:`seal_sim_pkg.core.model.film_losses`) and cooled to the sealed fluid at
T_f = ``fluid_temperature`` through the conductance G_th = ``face_heat_conductance``:

    C_th d(dT)/dt = q P(t) - G_th dT,        dT = T - T_f,  tau_th = C_th / G_th.      (T1)

With P held over a meter interval dt (the meters evaluate it every k-th sample) the exact
solution over the interval is

    dT(t + dt) = dT(t) e^(-dt/tau_th) + q P R_th (1 - e^(-dt/tau_th)),  R_th = 1 / G_th.  (T2)

Thermal coning (``thermal_coning``): beta(t) = beta_0 + k_beta dT(t) (T3), k_beta =
``thermal_coning_coefficient``. Why an update between integration steps is accurate: tau_th is
seconds to minutes, a revolution is milliseconds, so over one update interval (10 ms,
``CONING_UPDATE_S``) dT and beta change by about 10 ms / tau_th of their distance to steady
state (< 0.3 % for tau_th >= 3 s); the film sees beta as a constant over many revolutions, as the
paper itself argues for its fixed coning (its Fig. 8 discussion, time-scale separation). The
model lags the continuous one by at most one meter interval in its input (P is held).
Defaults and sources: docs/model.md, "Friction, leakage and face temperature".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import SealParameters

__all__ = ["CONING_UPDATE_S", "ThermalModel"]

#: Interval (s) at which thermal coning writes beta(t) into the kernel's constants (Eq. T3): the
#: integrator lands on these times, so chunked runs equal one long run.
CONING_UPDATE_S = 0.01


@dataclass(frozen=True)
class ThermalModel:
    """The face ring's lumped model (Eq. T1), SI."""

    heat_capacity_J_K: float
    conductance_W_K: float
    heat_fraction: float
    fluid_temperature_K: float
    coning_coefficient_rad_K: float

    @classmethod
    def from_params(cls, p: SealParameters) -> ThermalModel:
        """The model of a parameter set."""
        return cls(
            p.face_heat_capacity,
            p.face_heat_conductance,
            p.stator_heat_fraction,
            p.fluid_temperature,
            p.thermal_coning_coefficient,
        )

    @property
    def time_constant_s(self) -> float:
        """tau_th = C_th / G_th (s)."""
        return self.heat_capacity_J_K / self.conductance_W_K

    def steady_rise_K(self, power_W: float) -> float:
        """DT at steady state under a constant friction power: q P / G_th (K)."""
        return self.heat_fraction * power_W / self.conductance_W_K

    def decay_gain(self, dt_s: float) -> tuple[float, float]:
        """(e^(-dt/tau), q R (1 - e^(-dt/tau))) of Eq. T2 for a hold of ``dt_s``."""
        decay = math.exp(-dt_s / self.time_constant_s)
        return decay, self.heat_fraction / self.conductance_W_K * (1.0 - decay)

    def step_response_K(self, power_W: float, t_s: np.ndarray) -> np.ndarray:
        """dT(t) from dT(0) = 0 at constant power: q P R (1 - e^(-t/tau)), the closed form of T1."""
        return self.steady_rise_K(power_W) * (1.0 - np.exp(-np.asarray(t_s) / self.time_constant_s))

    def coning_rad(self, coning0_rad: float, rise_K: float) -> float:
        """Beta = beta_0 + k_beta dT (Eq. T3), kept within the parameter range of ``coning``."""
        from .params import PARAMETER_SPECS

        hi = PARAMETER_SPECS["coning"].high
        beta = coning0_rad + self.coning_coefficient_rad_K * rise_K
        return min(max(beta, 0.0), float(hi if hi is not None else beta))
