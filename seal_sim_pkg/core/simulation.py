"""Chunked, streamable simulation of the FMS seal: the public Python API.

Example (no ROS needed)::

    from seal_sim_pkg import SealParameters, Simulation
    p = SealParameters.from_file("config/set1_light_contact.yaml", {"tau_end": 600.0})
    sim = Simulation(p)
    series = sim.run()               # or: block = sim.advance(t_stop) repeatedly
    print(sim.status, series.h_min.min())

Samples are taken at t_k = k / sample_rate (k = 0, 1, ...). Integration steps never
depend on where samples or chunk ends fall, so advancing in blocks yields exactly
the samples of one long run (the simulator node relies on this).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..interface.paramspec import ParameterError, ParamSpec
from . import kernels
from .kernels import (
    MAX_FACTOR,
    MAX_STEP_FRACTION_OF_REV,
    MAX_STEP_S,
    METER_COLUMNS,
    SAMPLE_COLUMNS,
)
from .model import (
    C_TQN,
    KernelArrays,
    ModelConstants,
    ModelSetup,
    initial_state,
    setup_model,
    shear_rule,
)
from .params import CONTROL_PARAMETERS, PARAMETER_SPECS, SealParameters
from .thermal import CONING_UPDATE_S, ThermalModel

__all__ = ["DEFAULT_PROBE_ANGLES_DEG", "Series", "Simulation"]

DEFAULT_PROBE_ANGLES_DEG = (0.0, 120.0, 240.0)


#: Run-time range of the shaft speed: 0 (stopped) is allowed while running.
RUNTIME_SHAFT_SPEED_SPEC = ParamSpec(
    "rad/s", "target shaft speed at run time", 0.0, PARAMETER_SPECS["shaft_speed"].high
)
#: Acceleration of speed changes (rad/s^2).
SPEED_RAMP_RATE_SPEC = ParamSpec(
    "rad/s^2", "shaft acceleration of speed changes", 0.0, 1.0e6, low_inclusive=False
)


@dataclass
class Series:
    """Sampled time series of a run (SI).

    Columns as in kernels.SAMPLE_COLUMNS, the probes, and the meters of kernels.METER_COLUMNS:
    ``leakage`` (m^3/s), ``viscous_torque``, ``contact_friction_torque``, ``friction_torque``
    (N m), ``friction_power`` (W), ``face_temperature`` (K), ``coning`` (rad, the beta in force).
    """

    data: np.ndarray  # (N, len(SAMPLE_COLUMNS))
    probes: np.ndarray  # (N, n_probes) gap at the proximity probes (m)
    probe_angles_rad: np.ndarray
    probe_radius_m: float
    meters: np.ndarray  # (N, len(METER_COLUMNS))

    def __getattr__(self, name: str) -> np.ndarray:
        if name in SAMPLE_COLUMNS:
            return self.data[:, SAMPLE_COLUMNS.index(name)]
        if name in METER_COLUMNS:
            return self.meters[:, METER_COLUMNS.index(name)]
        raise AttributeError(name)

    @property
    def shaft_angle_wrapped(self) -> np.ndarray:
        """Keyphasor angle n t wrapped to [0, 2 pi)."""
        return np.mod(self.shaft_angle, 2.0 * math.pi)

    def __len__(self) -> int:
        return self.data.shape[0]

    @staticmethod
    def concatenate(parts: list[Series]) -> Series:
        """One series of consecutive parts (the part itself when there is one)."""
        if not parts:
            raise ValueError("no series to concatenate")
        if len(parts) == 1:
            return parts[0]
        return Series(
            np.concatenate([p.data for p in parts]),
            np.concatenate([p.probes for p in parts]),
            parts[0].probe_angles_rad,
            parts[0].probe_radius_m,
            np.concatenate([p.meters for p in parts]),
        )


class Simulation:
    """One run of the seal model, advanced in chunks.

    Parameters
    ----------
    params:
        validated :class:`SealParameters`.
    probe_angles_deg, probe_radius_m:
        proximity probes (stator-fixed angles, degrees from xi; radius in m,
        default the outer radius).
    """

    def __init__(
        self,
        params: SealParameters,
        probe_angles_deg: tuple[float, ...] = DEFAULT_PROBE_ANGLES_DEG,
        probe_radius_m: float | None = None,
    ) -> None:
        self.params = params
        self.setup: ModelSetup = setup_model(params)
        self.derived = self.setup.derived
        #: the run's packed constant vector (the kernels'), read and written by name through
        #: :attr:`constants`
        self.const = self.setup.const.copy()
        self.constants = ModelConstants(self.const)
        r_probe = params.outer_radius if probe_radius_m is None else float(probe_radius_m)
        if not params.inner_radius <= r_probe <= params.outer_radius:
            raise ParameterError(
                f"parameter 'probe_radius' = {r_probe!r} is out of range: must be in "
                f"[{params.inner_radius:g}, {params.outer_radius:g}] m (on the sealing dam)"
            )
        self.probe_angles_rad = np.radians(np.asarray(probe_angles_deg, dtype=float))
        self.probe_radius_m = r_probe
        self._probe_sin = np.sin(self.probe_angles_rad)
        self._probe_cos = np.cos(self.probe_angles_rad)
        num = params.numerics()
        self.rtol = float(num["rtol"])
        self.atol = float(num["atol"])
        self.method = (
            kernels.METHOD_SHAMPINE4
            if num["integrator"] == "shampine4"
            else kernels.METHOD_ROS34PW2
        )
        #: step-size control of the Shampine method: growth limit per step and PI control (on)
        self.max_growth = MAX_FACTOR
        self.pi_control = 1.0
        n_ref = params.shaft_speed
        tilt = params.clearance / params.outer_radius
        self.scale = np.array(
            [
                tilt,
                tilt,
                params.clearance,
                tilt * n_ref,
                tilt * n_ref,
                params.clearance * n_ref,
                1.0,
                n_ref,
            ]
        )
        self.sample_rate = float(params.sample_rate)
        self._target_speed = float(params.shaft_speed)
        #: the meters (leakage, friction torque, face temperature): every meter_stride-th sample
        self.thermal = ThermalModel.from_params(params)
        self.meter_stride = max(1, round(self.sample_rate / params.meter_rate))
        self._shear_x, self._shear_w = shear_rule()
        decay, gain = self.thermal.decay_gain(self.meter_stride / self.sample_rate)
        self._meter_arrays = kernels.meter_arrays(
            self._shear_x,
            self._shear_w,
            decay,
            gain,
            params.friction_coefficient,
            params.fluid_temperature,
        )
        self._thermal_const = self._meter_arrays.thermal
        self.meter_state = self._meter_arrays.state
        self._meter_tuple = tuple(self._meter_arrays)  # kernels.advance's plain tuples
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the paper's initial state (t = 0), keeping the current operating conditions."""
        self.meter_state[:] = 0.0  # the face back at the fluid temperature
        self._coning_updates = 1  # next thermal coning update at 1 x CONING_UPDATE_S
        self.const[:] = self.setup.const
        #: the arrays every kernel of this run reads (of the setup in force)
        self.arrays: KernelArrays = self.setup.kernel_arrays(self.const)
        self._arrays_tuple = tuple(self.arrays)  # kernels.advance's plain tuples
        self._apply_operating_point(self.params)
        self.y0 = initial_state(self.params)
        self.y0[7] = self._target_speed
        self.y1 = self.y0.copy()
        self.f0 = np.zeros(8)
        self.f1 = np.zeros(8)
        self.fn = np.zeros(8)
        self.jac1 = np.zeros((8, 8))
        self.contact_ends = np.zeros((3, 6))  # kernels.advance's ``cl``
        self.ws = np.zeros(kernels.N_WS)
        self._integrator = kernels.IntegratorState(
            self.ws,
            self.scale,
            self.y0,
            self.f0,
            self.y1,
            self.f1,
            self.fn,
            self.jac1,
            self.contact_ends,
        )
        self._integrator_tuple = tuple(self._integrator)
        self.ws[kernels.W_METHOD] = self.method
        self.ws[kernels.W_GROW] = self.max_growth
        self.ws[kernels.W_PI] = self.pi_control
        self.ws[kernels.W_TLAND] = math.inf
        rev = 2.0 * math.pi / self.params.shaft_speed
        self.ws[kernels.W_H] = 1.0e-3 * rev
        self._eval_at_y1()
        self.f1[:] = self.fn
        self.f0[:] = self.fn
        self.contact_ends[0] = self.contact_ends[1] = self.contact_ends[2]
        self.next_sample = 0
        self.wall_time_s = 0.0
        self._ramp_end_t: float | None = None

    def _eval_at_y1(self) -> None:
        f, j, _, _ = kernels.eval_rhs(self.arrays, self.y1, True)
        self.fn[:] = f
        self.jac1[:] = j
        self.contact_ends[2] = kernels.eval_contact_end(self.arrays, self.y1)

    @property
    def time(self) -> float:
        """Time (s) of the last emitted sample."""
        return (self.next_sample - 1) / self.sample_rate if self.next_sample else 0.0

    @property
    def state(self) -> np.ndarray:
        """A copy of the state at the end of the last accepted step (see model.STATE_NAMES)."""
        return self.y1.copy()

    @property
    def status_code(self) -> int:
        """The integrator status (kernels.ST_*)."""
        return int(self.ws[kernels.W_STATUS])

    @property
    def failed(self) -> bool:
        """Whether the integrator has stopped (it stays stopped until :meth:`reset`)."""
        return self.status_code != kernels.ST_RUNNING

    @property
    def status(self) -> str:
        """``ok`` or ``failed: <why> at t = <s> s``."""
        if not self.failed:
            return "ok"
        return (
            f"failed: {kernels.STATUS_TEXT[self.status_code]} at t = {self.ws[kernels.W_T1]:.9g} s"
        )

    @property
    def counters(self) -> dict[str, int]:
        """Steps, rejected steps, right-hand sides, Jacobians so far; lines in force.

        ``theta_lines``: the circumferential lines in force (the grid refines itself:
        ``theta_refinements``, model.refine_grid).
        """
        w = self.ws
        return {
            "steps": int(w[kernels.W_NSTEP]),
            "rejected": int(w[kernels.W_NREJ]),
            "rhs_evaluations": int(w[kernels.W_NFEV]),
            "jacobians": int(w[kernels.W_NJEV]),
            "theta_lines": int(self.const[C_TQN]),
        }

    # ------------------------------------------------------------------ control
    def set_controls(self, **changes: float) -> None:
        """Change operating conditions from the current state on (t = end of the current step).

        Accepts shaft_speed (ramps at ``speed_ramp_rate`` rad/s^2 when given, else a step),
        rotor_runout, static_misalignment, inner_pressure, outer_pressure, coning.
        The closing force follows Eq. 17 at the design balance radius.
        """
        ramp = changes.pop("speed_ramp_rate", None)
        if ramp is not None:
            SPEED_RAMP_RATE_SPEC.check("speed_ramp_rate", ramp)
        unknown = set(changes) - set(CONTROL_PARAMETERS)
        if unknown:
            raise ParameterError(
                f"parameter(s) {', '.join(sorted(unknown))} cannot change while running; "
                f"runtime controls are: {', '.join(CONTROL_PARAMETERS)}"
            )
        speed = changes.pop("shaft_speed", None)
        if speed is not None:
            # A stopped shaft is a valid operating state at run time (start-up / shut-down);
            # the parameter set itself needs n > 0 (tau = n t), so 0 is kept out of it.
            RUNTIME_SHAFT_SPEED_SPEC.check("shaft_speed", speed)
            speed = float(speed)
            if speed > 0.0:
                changes["shaft_speed"] = speed
        candidate = self.params.replace(**changes)  # validates (combined checks included)
        self._apply_operating_point(candidate)
        k = self.constants
        if speed is not None:
            target = speed
            if ramp is None:  # a step (ramp, when given, is > 0: checked above)
                self.y1[7] = target
                k.shaft_acceleration = 0.0
                self._ramp_end_t = None
            else:
                dn = target - self.y1[7]
                k.shaft_acceleration = math.copysign(float(ramp), dn) if dn else 0.0
                self._ramp_end_t = self.ws[kernels.W_T1] + abs(dn) / float(ramp) if dn else None
            self._target_speed = target
        self.params = candidate
        self._eval_at_y1()

    @property
    def target_shaft_speed(self) -> float:
        """Shaft speed (rad/s) the current ramp ends at (or the steady speed)."""
        return self._target_speed

    def _apply_operating_point(self, p: SealParameters) -> None:
        """Write run-out, misalignment, coning, pressures, F_cls (Eq. 17, design r_b) to c."""
        k = self.constants
        k.rotor_runout = p.rotor_runout
        k.static_misalignment = p.static_misalignment
        k.coning = self._coning(p.coning)
        k.inner_pressure, k.outer_pressure = p.inner_pressure, p.outer_pressure
        design = self.setup.params
        if (p.inner_pressure, p.outer_pressure) == (design.inner_pressure, design.outer_pressure):
            # the design value, bit for bit
            k.closing_force = ModelConstants(self.setup.const).closing_force
        else:
            rb2 = self.derived.balance_radius**2
            k.closing_force = p.spring_force + math.pi * (
                p.outer_pressure * (p.outer_radius**2 - rb2)
                + p.inner_pressure * (rb2 - p.inner_radius**2)
            )

    def _coning(self, coning0: float) -> float:
        """The beta in force: coning0, plus the thermal coning of Eq. T3 when it is on."""
        if not self.params.thermal_coning:
            return coning0
        return self.thermal.coning_rad(coning0, float(self.meter_state[kernels.MS_DT]))

    @property
    def face_temperature_rise(self) -> float:
        """The face ring's temperature above the fluid at the last meter sample (K)."""
        return float(self.meter_state[kernels.MS_DT])

    # ------------------------------------------------------------------ stepping
    def advance(self, t_stop: float) -> Series:
        """Integrate to ``t_stop`` (s) and return the samples with time in (last, t_stop]."""
        t0 = time.perf_counter()
        parts = []
        while True:
            stop = t_stop
            hard = False
            if self._ramp_end_t is not None and self._ramp_end_t <= t_stop:
                stop, hard = self._ramp_end_t, True
            # thermal coning: land on its update times, then write beta(t) (core/thermal.py)
            cone_t = self._coning_updates * CONING_UPDATE_S if self.params.thermal_coning else None
            if cone_t is not None and cone_t <= stop:
                stop, hard = cone_t, True
            # the next landing, also when it lies beyond this chunk: no step crosses it
            lands = [x for x in (self._ramp_end_t, cone_t) if x is not None]
            self.ws[kernels.W_TLAND] = min(lands) if lands else math.inf
            parts.append(self._advance_kernel(stop, hard))
            if hard and not self.failed and self.ws[kernels.W_T1] >= stop:
                if self._ramp_end_t is not None and self._ramp_end_t <= stop:
                    self.y1[7] = self._target_speed
                    self.constants.shaft_acceleration = 0.0
                    self._ramp_end_t = None
                if cone_t is not None and cone_t <= stop:
                    self._coning_updates += 1
                    self.constants.coning = self._coning(self.params.coning)
                self._eval_at_y1()
                continue
            break
        self.wall_time_s += time.perf_counter() - t0
        return Series.concatenate(parts)

    def _advance_kernel(self, t_stop: float, hard: bool) -> Series:
        fs = self.sample_rate
        k_end = math.floor(t_stop * fs + 1e-9)
        ks = np.arange(self.next_sample, k_end + 1, dtype=np.float64)
        times = ks / fs
        out = np.empty((times.size, kernels.N_SAMPLE_COLS))
        n = max(abs(self.y1[7]), 1e-6)
        h_max = min(2.0 * math.pi / n * MAX_STEP_FRACTION_OF_REV, MAX_STEP_S)
        self.ws[kernels.W_HMAX] = -h_max if hard else h_max
        written = kernels.advance(
            self._arrays_tuple,
            self._integrator_tuple,
            self.rtol,
            self.atol,
            times,
            float(t_stop),
            out,
        )
        data = out[:written]
        meters = np.empty((written, kernels.N_METER_COLS))
        kernels.meters(
            self._arrays_tuple, self._meter_tuple, data, self.next_sample, self.meter_stride, meters
        )
        self.next_sample += written
        return Series(
            data, self._probe_gaps(data), self.probe_angles_rad, self.probe_radius_m, meters
        )

    def _probe_gaps(self, data: np.ndarray) -> np.ndarray:
        """Gap at the probes, Eq. 12 at (r_probe, theta_probe) (m)."""
        return kernels.probe_gaps(
            self.const, data, self._probe_sin, self._probe_cos, self.probe_radius_m
        )

    def run(
        self,
        tau_end: float | None = None,
        chunk_s: float = 0.05,
        progress: Callable[[float, float], None] | None = None,
    ) -> Series:
        """Run from the current state to tau_end (tau = n t, default params.tau_end).

        ``progress(fraction, sim_time_s)`` is called after every chunk. Stops early,
        keeping every sample so far, if the solver fails (see :attr:`status`).
        """
        tau_end = self.params.tau_end if tau_end is None else float(tau_end)
        t_end = tau_end / self.params.shaft_speed
        parts = []
        t = self.time
        while t < t_end - 1e-12 and not self.failed:
            t = min(t + chunk_s, t_end)
            parts.append(self.advance(t))
            if progress is not None:
                progress(min(1.0, t / t_end), t)
        if not parts:
            parts.append(self.advance(self.time))
        return Series.concatenate(parts)
