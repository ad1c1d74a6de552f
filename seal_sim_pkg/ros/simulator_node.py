"""ROS 2 node ``simulator``: the instrumented seal test bench, streamed at rig rates.

A thin adapter over :class:`seal_sim_pkg.core.rig.Rig` (the simulation, its block framing,
instrument noise and faults, ground truth and outbox, without ROS): it publishes what the rig
yields (no physics, no block layout here):

* parameters: every model parameter of docs/parameters.md plus the node's own
  (``SIMULATOR_NODE_SPECS``), declared with descriptors and validated like the core;
  geometry, surface, grid and rates are read-only, the operating conditions
  (``CONTROL_PARAMETERS``), pace and instrument noise change at run time;
* streams ``seal/tilt``, ``seal/film_thickness``, ``seal/contact_force`` as blocks
  (seal_sim_pkg.blocks, docs/interfaces.md), reliable keep-last 1000;
* ``/clock`` whenever not paced to wall time (``real_time_factor`` != 1);
* ``/diagnostics``: achieved real-time factor, solver state, blocks published;
* services ``seal/reset`` (std_srvs/Trigger), ``seal/pause`` (std_srvs/SetBool) and
  ``seal/inject_fault`` (std_srvs/Trigger: make the solver fail, for testing consumers).

Run: ``ros2 run seal_rig simulator --ros-args --params-file config/set1_light_contact.yaml``
(or ``.venv/bin/simulator --ros-args ...`` without ros2cli).

Time: sample times ``t`` are simulated seconds since the node started (they keep
increasing across ``seal/reset``); with ``/clock`` on, ``/clock`` carries the same
time base, advanced to the end of each block once the block is published.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from ..core.instruments import FaultSet, parse_faults
from ..core.params import CONTROL_PARAMETERS, PARAMETER_SPECS, SIMULATOR_NODE_SPECS, SealParameters
from ..core.rig import InstrumentNoise, Outbox, Rig, StreamPace
from ..core.scenario import parse_schedule
from ..core.simulation import RUNTIME_SHAFT_SPEED_SPEC, Simulation
from ..interface.contract import (
    CONTACT_CHANNELS,
    METER_CHANNELS,
    NODE_SIMULATOR,
    SERVICE_INJECT_FAULT,
    SERVICE_PAUSE,
    SERVICE_RESET,
    SIMULATOR_HARDWARE_ID,
    SIMULATOR_STATUS_NAME,
    TILT_CHANNELS,
    TOPIC_CLOCK,
    TOPIC_CONTACT,
    TOPIC_DIAGNOSTICS,
    TOPIC_FILM,
    TOPIC_METERS,
    TOPIC_TILT,
    TOPIC_TRUTH,
    TRUTH_HARDWARE_ID,
    TRUTH_STATUS_NAME,
)
from ..interface.files import RosYamlLoader
from ..interface.paramspec import ParameterError, ParamSpec
from ..interface.seal import seal_values
from .blocks import pack_block
from .nodeutil import (
    accept_integers_for_doubles,
    descriptor,
    run_node,
    time_msg,
    unknown_parameters,
    warn_unknown_overrides,
)
from .qos import block_qos, clock_qos, diagnostics_qos, meter_qos, service_qos, truth_qos
from .trend import TrendPublisher

__all__ = ["SimulatorNode", "main"]

#: the seal's parameters (of the model's) reported with the probes' in the diagnostics
SEAL_GEOMETRY = ("surface_sigma", "clearance", "inner_radius", "outer_radius", "coning")

DIAGNOSTICS_PERIOD_S = 1.0
#: Blocks computed per timer callback at most, so services and parameter changes are
#: served between blocks even when running flat out or catching up.
MAX_BLOCKS_PER_CALLBACK = 8
#: Paced mode counts as falling behind once the stream lags its schedule by this much wall time.
LAG_TOLERANCE_S = 0.1
#: the node's parameters of the instrument noise (core.rig.InstrumentNoise's fields)
NOISE_PARAMETERS = ("probe_noise_std", "tilt_noise_std", "probe_resolution")


def _declare_parameters(node: Node) -> None:
    """Declare every parameter of the simulator, with its descriptor (docs/parameters.md)."""
    defaults = SealParameters()
    doubles = {
        n
        for n, sp in PARAMETER_SPECS.items()
        if sp.choices is None and not sp.integer and not sp.boolean
    }
    doubles |= {
        n for n, (sp, _, _) in SIMULATOR_NODE_SPECS.items() if sp.choices is None and not sp.integer
    }
    accept_integers_for_doubles(node, doubles)
    for name, spec in PARAMETER_SPECS.items():
        runtime = name in CONTROL_PARAMETERS
        if name == "shaft_speed":
            # 0 (stopped) is allowed at run time; the start needs > 0 (checked below)
            spec = ParamSpec(
                spec.unit,
                spec.description,
                RUNTIME_SHAFT_SPEED_SPEC.low,
                RUNTIME_SHAFT_SPEED_SPEC.high,
            )
        node.declare_parameter(
            name, getattr(defaults, name), descriptor(name, spec, read_only=not runtime)
        )
    for name, (spec, default, runtime) in SIMULATOR_NODE_SPECS.items():
        node.declare_parameter(
            name,
            default,
            descriptor(name, spec, read_only=not runtime, array=isinstance(default, list)),
        )
    for name, description in STRING_PARAMETERS.items():
        node.declare_parameter(
            name,
            "",
            ParameterDescriptor(
                name=name,
                description=description,
                read_only=name not in RUNTIME_STRING_PARAMETERS,
            ),
        )
    node.declare_parameter(
        "start_paused",
        False,
        ParameterDescriptor(
            name="start_paused",
            read_only=True,
            description=f"start paused: the stream begins on {SERVICE_PAUSE} false (a test's "
            "rig is up, its stream not yet started)",
        ),
    )


class SimulatorNode(Node):
    """The seal test bench: publishes the rig's blocks (core.rig) as its instruments send them."""

    def __init__(self, **kwargs: Any) -> None:
        # undeclared names are refused by our own callback, which names them (rclpy's does not)
        super().__init__(NODE_SIMULATOR, allow_undeclared_parameters=True, **kwargs)
        _declare_parameters(self)
        warn_unknown_overrides(self)

        # ---- validate everything before anything runs
        values = {name: self.get_parameter(name).value for name in PARAMETER_SPECS}
        self.seal_params = SealParameters.from_mapping(values)
        node_values = {name: self.get_parameter(name).value for name in SIMULATOR_NODE_SPECS}
        _check_node_values(node_values)
        self.block_duration = float(node_values["block_duration"])
        self._pace = StreamPace(float(node_values["real_time_factor"]))
        self.speed_ramp_rate = float(node_values["speed_ramp_rate"])
        self.wait_for_subscribers = int(node_values["wait_for_subscribers"])
        self.end_time = float(node_values["end_time"])
        self._fault_seed = int(node_values["noise_seed"])
        self.rig = _build_rig(
            self.seal_params,
            node_values,
            str(self.get_parameter("instrument_faults").value),
            str(self.get_parameter("schedule").value),
        )
        self.sim = self.rig.sim
        self.sample_rate = self.sim.sample_rate
        self.film_channels = self.rig.film_channels
        self._seal_values = seal_values(
            {
                **{n: getattr(self.seal_params, n) for n in SEAL_GEOMETRY},
                "probe_angles_deg": list(node_values["probe_angles_deg"]),
                "probe_radius": self.sim.probe_radius_m,
            }
        )
        self._make_interfaces()

        # ---- stream state
        self.blocks_published = 0
        self.samples_published = 0
        self._paused = bool(self.get_parameter("start_paused").value)
        #: blocks on their way out (late and lost blocks): (publisher, message)
        self._outbox: Outbox[tuple[Any, Any]] = Outbox()
        self._failure_reported = False
        self._behind = False
        self._last_lag_log = -math.inf
        self._rebase_pace()
        self._diag_mark = (time.monotonic(), self.node_time)
        self.achieved_real_time_factor = 0.0
        self._stream_timer: Timer | None = None
        self._make_stream_timer()
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics)
        self.get_logger().info(
            f"streaming {self.sample_rate:g} Hz in {self.block_duration * 1e3:g} ms blocks, "
            "fidelity "
            f"{self.seal_params.fidelity}, n = {self.seal_params.shaft_speed:g} rad/s, "
            + _pace_text(self._pace.real_time_factor)
            + (f", publishing {TOPIC_CLOCK}" if self.publishes_clock else "")
        )

    def _make_interfaces(self) -> None:
        """Publishers (QoS per stream: ros/qos.py), services and the parameter callback."""
        qos = block_qos()
        self.pub_tilt = self.create_publisher(Float64MultiArray, TOPIC_TILT, qos)
        self.pub_film = self.create_publisher(Float64MultiArray, TOPIC_FILM, qos)
        self.pub_contact = self.create_publisher(Float64MultiArray, TOPIC_CONTACT, qos)
        self.pub_meters = self.create_publisher(Float64MultiArray, TOPIC_METERS, meter_qos())
        self.pub_clock = self.create_publisher(Clock, TOPIC_CLOCK, clock_qos())
        self.pub_truth = self.create_publisher(DiagnosticStatus, TOPIC_TRUTH, truth_qos())
        self.pub_diag = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, diagnostics_qos())
        self.trend = TrendPublisher(self, self.seal_params.surface_sigma)  # seal/trend/*
        srv_qos = service_qos()
        self.create_service(Trigger, SERVICE_RESET, self._on_reset, qos_profile=srv_qos)
        self.create_service(SetBool, SERVICE_PAUSE, self._on_pause, qos_profile=srv_qos)
        self.create_service(
            Trigger, SERVICE_INJECT_FAULT, self._on_inject_fault, qos_profile=srv_qos
        )
        self.add_on_set_parameters_callback(self._on_set_parameters)

    # ------------------------------------------------------------------ time
    @property
    def publishes_clock(self) -> bool:
        """Whether the node publishes /clock (any real-time factor other than 1)."""
        return self._pace.real_time_factor != 1.0

    @property
    def node_time(self) -> float:
        """Simulated time (s) up to which samples have been published."""
        return self.rig.node_time

    def _due_time(self) -> float:
        """Node time the paced stream should have reached by now (paced modes only)."""
        return self._pace.due_time(time.monotonic())

    def _rebase_pace(self) -> None:
        self._pace.rebase(time.monotonic(), self.node_time)

    def _make_stream_timer(self) -> None:
        if self._stream_timer is not None:
            self.destroy_timer(self._stream_timer)
        period = 0.0 if self._pace.pace == 0.0 else min(self.block_duration / self._pace.pace, 0.05)
        self._stream_timer = self.create_timer(period, self._on_stream_timer)

    # ------------------------------------------------------------------ streaming
    def _on_stream_timer(self) -> None:
        self._flush_outbox()
        if self._paused or self.sim.failed:
            return
        if self._pace.stalled(time.monotonic(), self.node_time):
            return  # a stalled stream: nothing goes out, the data time waits
        if self.wait_for_subscribers:
            counts = [
                pub.get_subscription_count()
                for pub in (self.pub_tilt, self.pub_film, self.pub_contact)
            ]
            if min(counts) < self.wait_for_subscribers:
                return
            self.get_logger().info(f"{min(counts)} subscriber(s) matched on every stream: starting")
            self.wait_for_subscribers = 0
            self._rebase_pace()
        for _ in range(MAX_BLOCKS_PER_CALLBACK):
            if self._apply_schedule_and_stream_faults():
                return  # the pace changed or a stall began: the next callback goes on
            paced = self._pace.pace > 0.0
            if paced and self.node_time + self.block_duration > self._due_time() + 1e-9:
                break
            if self.end_time and not self._pace.ended and self.node_time >= self.end_time - 1e-9:
                # the scenario is over: hold the last operating point at wall-clock pace (the
                # clock topic, if published, stays published)
                self._pace.ended = True
                self._rebase_pace()
                self._make_stream_timer()
                self.get_logger().info(
                    f"end_time {self.end_time:g} s reached: holding the last operating point "
                    "at wall-clock pace"
                )
                self._publish_diagnostics()
                return
            if not self._publish_block():
                self._report_failure()
                return
        if self._pace.pace > 0.0:
            lag_wall = (self._due_time() - self.node_time) / self._pace.pace
            self._behind = lag_wall > LAG_TOLERANCE_S
            now = time.monotonic()
            if self._behind and now - self._last_lag_log > 5.0:
                self._last_lag_log = now
                self.get_logger().warning(
                    f"cannot keep up: achieved x{self.achieved_real_time_factor:.2f} "
                    f"of the requested x{self._pace.real_time_factor:g} real time, "
                    f"the stream lags its schedule by {lag_wall:.2f} s "
                    "(no sample is skipped; lower real_time_factor or use fidelity live)"
                )
        else:
            self._behind = False

    def _apply_schedule_and_stream_faults(self) -> bool:
        """Scheduled operating changes and stream faults due at the current node time.

        Returns True when publishing must wait (a stall began, or the pace changed).
        """
        t = self.node_time
        while (step := self.rig.schedule.take(t)) is not None:
            # atomically: set_parameters would apply them one by one, a speed before its ramp rate
            ok, why = True, ""
            if step.set:
                result = self.set_parameters_atomically(
                    [Parameter(k, value=v) for k, v in step.set.items()]
                )
                ok, why = result.successful, result.reason
            if not ok:
                self.get_logger().error(f"schedule step '{step.name}' refused: {why}")
            else:
                self.get_logger().info(f"schedule step '{step.name}' at node time {t:.4f} s")
            if step.hold:  # a scenario runner acts at this data time, then resumes the stream
                self._paused = True
                self._publish_diagnostics()
                return True
        stall_s = self.rig.take_stall(t)
        if stall_s is not None:
            self._pace.stall_until = time.monotonic() + stall_s
            self.get_logger().info(f"stalling the stream for {stall_s:g} s (fault)")
            return True
        factor = self.rig.pace_factor(t)
        if factor != self._pace.fault_factor:
            self._pace.fault_factor = factor
            self._rebase_pace()
            self._make_stream_timer()
            return True
        return False

    def _send(self, stream: str, pub: Any, msg: Any, t0: float) -> None:
        """Publish a block, or hold it back (late-block fault), or lose it (lost-block fault)."""
        item = self._outbox.send(self.rig.faults, stream, t0, (pub, msg), time.monotonic())
        if item is not None:
            pub.publish(msg)

    def _flush_outbox(self) -> None:
        for pub, msg in self._outbox.due(time.monotonic()):
            pub.publish(msg)

    def _publish_block(self) -> bool:
        """The rig's next block published (truth, then the streams); False: the solver failed."""
        block = self.rig.next_block()
        if block is not None:
            b = block.blocks
            t0 = b.t0
            self.pub_truth.publish(_truth_status(block.truth))
            self._send("tilt", self.pub_tilt, pack_block(TILT_CHANNELS, b.tilt), t0)
            self._send("film", self.pub_film, pack_block(self.film_channels, b.film), t0)
            self._send("contact", self.pub_contact, pack_block(CONTACT_CHANNELS, b.contact), t0)
            if len(b.meters):
                self._send("meters", self.pub_meters, pack_block(METER_CHANNELS, b.meters), t0)
            self.trend.add(b.tilt, b.film, b.contact, b.meters)
            self.blocks_published += 1
            self.samples_published += len(b)
        if not self.sim.failed and self.publishes_clock:
            self.pub_clock.publish(Clock(clock=time_msg(self.node_time)))
        return not self.sim.failed

    def _report_failure(self) -> None:
        if self._failure_reported:
            return
        self._failure_reported = True
        self.get_logger().error(
            f"solver {self.sim.status} of the current run "
            f"(node time {self.rig.clock.time_offset + self.sim.time:.6f} s); "
            f"stream stopped, call {SERVICE_RESET} to restart"
        )
        self._publish_diagnostics()

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        wall0, sim0 = self._diag_mark
        if now > wall0:
            self.achieved_real_time_factor = (self.node_time - sim0) / (now - wall0)
        self._diag_mark = (now, self.node_time)
        level, message = self._condition()
        counters = self.sim.counters
        values = {
            "sim_time_s": f"{self.node_time:.6f}",
            "achieved_real_time_factor": f"{self.achieved_real_time_factor:.4f}",
            "requested_real_time_factor": f"{self._pace.real_time_factor:g}",
            "solver_status": self.sim.status,
            "blocks_published": str(self.blocks_published),
            "samples_published": str(self.samples_published),
            "shaft_speed_rad_s": f"{self.sim.state[7]:.6g}",
            "target_shaft_speed_rad_s": f"{self.sim.target_shaft_speed:.6g}",
            "fidelity": self.seal_params.fidelity,
            "paused": str(self._paused).lower(),
            "ended": str(self._pace.ended).lower(),
            "solver_steps": str(counters["steps"]),
            "solver_rejected_steps": str(counters["rejected"]),
            # the seal's own roughness, clearance, dam and probes: what a monitor of this seal
            # must be set to
            **self._seal_values,
            "instrument_faults": (
                ",".join(self.rig.faults.active_names(self.node_time, self.node_time))
                if self.rig.faults
                else ""
            ),
            "blocks_lost_to_faults": str(self._outbox.lost),
            "scenario_step": self.rig.schedule.step_name,
        }
        st = DiagnosticStatus(
            level=level,
            name=SIMULATOR_STATUS_NAME,
            message=message,
            hardware_id=SIMULATOR_HARDWARE_ID,
            values=[KeyValue(key=k, value=v) for k, v in values.items()],
        )
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(arr)

    def _condition(self) -> tuple[int, str]:
        """The stream's diagnostic level and message."""
        if self.sim.failed:
            return (
                DiagnosticStatus.ERROR,
                f"solver {self.sim.status}; stream stopped ({SERVICE_RESET} restarts)",
            )
        if self._paused:
            return DiagnosticStatus.OK, "paused"
        if self.wait_for_subscribers:
            n = self.wait_for_subscribers
            return DiagnosticStatus.OK, f"waiting for {n} subscriber(s) on every stream"
        if self._behind:
            return DiagnosticStatus.WARN, (
                f"cannot keep up: x{self.achieved_real_time_factor:.2f} achieved, "
                f"x{self._pace.real_time_factor:g} requested"
            )
        if self._pace.ended:
            return DiagnosticStatus.OK, "holding after end_time (wall-clock pace)"
        return DiagnosticStatus.OK, "streaming"

    # ------------------------------------------------------------------ services
    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        # the new run starts on the next sample of the node's grid: t stays gapless
        t_node = self.rig.restart()
        self._failure_reported = False
        self._rebase_pace()
        response.success = True
        response.message = f"restarted from the initial state at node time {t_node:.6f} s"
        self.get_logger().info(response.message)
        self._publish_diagnostics()
        return response

    def _on_inject_fault(
        self, request: Trigger.Request, response: Trigger.Response
    ) -> Trigger.Response:
        """Fault injection for consumers' integration tests: a broken model input (NaN viscosity).

        The solver then fails at its next step exactly as it would on a real numerical
        failure: ERROR on /diagnostics, the stream stops, ``seal/reset`` restarts.
        """
        if self.sim.failed:
            response.success, response.message = False, f"solver already stopped: {self.sim.status}"
            return response
        self.sim.constants.viscosity = math.nan
        response.success = True
        response.message = (
            f"model input poisoned at node time {self.node_time:.6f} s; "
            "the solver fails at its next step"
        )
        self.get_logger().warning(response.message)
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        was = self._paused
        self._paused = bool(request.data)
        if was and not self._paused:
            self._rebase_pace()
        response.success = True
        response.message = (
            "paused" if self._paused else "running"
        ) + f" at node time {self.node_time:.6f} s"
        self._publish_diagnostics()
        return response

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        unknown = unknown_parameters(self, params)
        if unknown:
            reason = (
                f"unknown parameter(s) {', '.join(repr(n) for n in unknown)} of the simulator "
                "(see docs/parameters.md)"
            )
            self.get_logger().warning(f"rejected parameter change: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        # (in the order given: faults before a refused parameter are parsed first)
        controls, node_changes, fault_text, refused = _split_changes(params)
        new_faults = None
        if fault_text is not None:
            try:
                new_faults = self._parse_fault_text(fault_text, default_at=self.node_time)
            except ParameterError as exc:
                self.get_logger().warning(f"rejected instrument_faults: {exc}")
                return SetParametersResult(successful=False, reason=str(exc))
        if refused is not None:
            return SetParametersResult(
                successful=False, reason=f"parameter '{refused}' is read-only at run time"
            )
        try:
            _check_node_values(node_changes)
            if controls:
                ramp = float(node_changes.get("speed_ramp_rate", self.speed_ramp_rate))
                if "shaft_speed" in controls:
                    controls["speed_ramp_rate"] = ramp
                self.sim.set_controls(**controls)  # validates all first, then applies
        except ParameterError as exc:
            self.get_logger().warning(f"rejected parameter change: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        for name, value in node_changes.items():
            if name == "real_time_factor":
                self._pace.real_time_factor = float(value)
                self._rebase_pace()
                self._make_stream_timer()
            elif name == "speed_ramp_rate":
                self.speed_ramp_rate = float(value)
            else:
                setattr(self.rig.noise, name, float(value))
        if controls:
            self.seal_params = self.sim.params
            self.get_logger().info(
                "operating point changed: " + ", ".join(f"{k} = {v:g}" for k, v in controls.items())
            )
        if new_faults is not None:
            self.rig.faults = new_faults
            self.get_logger().info(
                "instrument faults: " + (", ".join(f.name for f in new_faults.faults) or "none")
            )
        return SetParametersResult(successful=True)

    def _parse_fault_text(self, text: str, default_at: float = 0.0) -> FaultSet:
        """Instrument faults from the ``instrument_faults`` parameter (a YAML list; '' = none)."""
        return _faults_from_text(text, len(self.sim.probe_angles_rad), self._fault_seed, default_at)


def _build_rig(
    seal_params: SealParameters, node_values: dict[str, Any], fault_text: str, schedule_text: str
) -> Rig:
    """The rig of the node's validated parameters: the simulation, its instruments, schedule."""
    probe_r = float(node_values["probe_radius"]) or None
    sim = Simulation(seal_params, tuple(node_values["probe_angles_deg"]), probe_r)
    # Compile the integrator before the pace schedule starts: the first run after an install
    # (empty numba cache) spends seconds compiling and would start the stream that far behind.
    Simulation(seal_params).advance(1.0 / sim.sample_rate)
    seed = int(node_values["noise_seed"])
    return Rig(
        sim,
        float(node_values["block_duration"]),
        InstrumentNoise(**{k: float(node_values[k]) for k in NOISE_PARAMETERS}),
        noise_seed=seed,
        faults=_faults_from_text(fault_text, len(sim.probe_angles_rad), seed, 0.0),
        schedule=parse_schedule(_yaml_list(schedule_text, "schedule")),
    )


def _faults_from_text(text: str, n_probes: int, seed: int, default_at: float) -> FaultSet:
    """The faults of an ``instrument_faults`` text; those without ``at`` begin at ``default_at``.

    Their random draws (spikes, noise, lost and late blocks) from a generator of ``seed`` + 1.
    """
    specs = _yaml_list(text, "instrument_faults")
    for spec in specs:
        if isinstance(spec, dict):
            spec.setdefault("at", default_at)
    return FaultSet(parse_faults(specs, n_probes), seed=seed + 1)


def _split_changes(
    params: list[Parameter],
) -> tuple[dict[str, Any], dict[str, Any], str | None, str | None]:
    """A parameter change sorted: (controls, the node's own, the fault text, a refused name).

    The refused name is the first parameter that is read-only at run time (None: none is);
    parameters that are not the simulator's (use_sim_time, ...) are the node's business.
    """
    controls: dict[str, Any] = {}
    node_changes: dict[str, Any] = {}
    fault_text = None
    for p in params:
        if p.name == "instrument_faults":
            fault_text = str(p.value)
        elif _read_only_at_run_time(p.name):
            return controls, node_changes, fault_text, p.name
        elif p.name in CONTROL_PARAMETERS:
            controls[p.name] = p.value
        elif p.name in SIMULATOR_NODE_SPECS:
            node_changes[p.name] = p.value
    return controls, node_changes, fault_text, None


def _read_only_at_run_time(name: str) -> bool:
    """Whether a parameter of the simulator is refused while it runs (a control is not)."""
    if name in STRING_PARAMETERS:
        return name not in RUNTIME_STRING_PARAMETERS
    if name == "start_paused":
        return True
    if name in SIMULATOR_NODE_SPECS:
        return not SIMULATOR_NODE_SPECS[name][2]
    return name in PARAMETER_SPECS and name not in CONTROL_PARAMETERS


def _truth_status(values: dict[str, str]) -> DiagnosticStatus:
    """The ``seal/truth`` message of a block's ground truth (core.rig.ground_truth)."""
    return DiagnosticStatus(
        level=DiagnosticStatus.OK,
        name=TRUTH_STATUS_NAME,
        hardware_id=TRUTH_HARDWARE_ID,
        message="contact" if values["contact"] == "true" else "no contact",
        values=[KeyValue(key=k, value=v) for k, v in values.items()],
    )


def _pace_text(real_time_factor: float) -> str:
    if real_time_factor == 1.0:
        return "paced to wall time"
    if real_time_factor == 0.0:
        return "as fast as possible"
    return f"x{real_time_factor:g} wall time"


#: string parameters of the node (YAML texts), beyond the ParamSpec'd ones
STRING_PARAMETERS = {
    "instrument_faults": "instrument faults, a YAML list of {type, channel or streams, at, "
    "duration, settings} (docs/alarm_testing.md); '' = none; changeable at run time",
    "schedule": "operating changes at data times, a YAML list of {at, name, set: {param: value}}",
}
RUNTIME_STRING_PARAMETERS = ("instrument_faults",)


def _yaml_list(text: str, name: str) -> list[Any]:
    if not text.strip():
        return []
    try:
        value = yaml.load(text, Loader=RosYamlLoader)
    except yaml.YAMLError as exc:
        raise ParameterError(f"parameter '{name}' is not valid YAML: {exc}") from None
    if isinstance(value, dict):
        value = [value]
    if not isinstance(value, list):
        raise ParameterError(f"parameter '{name}' = {text!r} must be a YAML list of mappings")
    return value


def _check_node_values(values: dict[str, Any]) -> None:
    for name, value in values.items():
        spec = SIMULATOR_NODE_SPECS[name][0]
        if name == "probe_angles_deg":
            vals = list(value)
            if not 1 <= len(vals) <= 8:
                raise ParameterError(
                    f"parameter 'probe_angles_deg' = {vals!r} must list 1 to 8 angles (deg)"
                )
            for v in vals:
                spec.check(name, v)
        else:
            spec.check(name, value)


def main(args: list[str] | None = None) -> int:
    """Run the simulator node until Ctrl-C / SIGTERM; returns the exit code (2: bad parameters)."""
    return run_node(SimulatorNode, NODE_SIMULATOR, (ParameterError,), args)


if __name__ == "__main__":
    sys.exit(main())
