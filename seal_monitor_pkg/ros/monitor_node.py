"""ROS 2 node ``monitor``: contact detection and alarms for the seal rig (docs/alarms.md).

A thin adapter over :class:`seal_monitor_pkg.analyser.SealAnalyser`:

* subscribes to ``seal/tilt``, ``seal/film_thickness`` and ``seal/contact_force`` (blocks,
  docs/interfaces.md; reliable keep-last 1000 like the publisher), taken as their CDR bytes and
  read straight into arrays (:func:`read_block`), and spins on rclpy's events executor (a
  third of the default executor's CPU per message, docs/performance.md);
* publishes ``seal/contact_alarm`` (diagnostic_msgs/DiagnosticStatus; reliable,
  transient-local, depth 1: a late subscriber gets the current state) on every level
  change and at 5 Hz; the same status and one per indicator on ``/diagnostics`` (on every
  change and at 1 Hz);
* the alarm history: ``seal/alarm_changes`` (every overall level change) and
  ``seal/indicator_changes`` (every indicator's), each numbered (``sequence``, from 1 = the
  state at start; ``stream_id`` names this monitor's life), reliable, transient-local,
  keep-last 1000: a consumer as deep misses none, however slow its callback for a moment;
  ``seal/indicator_alarms`` (DiagnosticArray, latched) the indicators' current state;
  ``seal/spectrum`` (Float64MultiArray, layout in docs/alarms.md) at ``spectrum_rate_hz``;
* service ``seal/alarm_reset`` (std_srvs/Trigger) clears latched alarms whose condition is gone;
* parameters: ``config/monitor.yaml`` (setpoints, delays, analysis settings), changeable
  at run time with validation.

The status refresh and the no-data (STALE) check run on a steady (wall) clock, so a stalled
stream is reported even when ``/clock`` stops with it.

Run: ``ros2 run seal_rig monitor --ros-args --params-file config/monitor.yaml``.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from seal_sim_pkg.interface.blocks import block_from_cdr, unpack_block
from seal_sim_pkg.interface.contract import (
    BLOCK_KIND,
    BLOCK_TOPICS,
    METER_KIND,
    MONITOR_HARDWARE_ID,
    MONITOR_STATUS_NAME,
    NODE_MONITOR,
    SERVICE_ALARM_RESET,
    SIMULATOR_HARDWARE_ID,
    SPECTRUM_CHANNELS,
    SPECTRUM_ROW_LABEL,
    TOPIC_ALARM,
    TOPIC_ALARM_CHANGES,
    TOPIC_CONTACT,
    TOPIC_DIAGNOSTICS,
    TOPIC_INDICATOR_ALARMS,
    TOPIC_INDICATOR_CHANGES,
    TOPIC_METERS,
    TOPIC_SPECTRUM,
    monitor_indicator_status_name,
)
from seal_sim_pkg.interface.paramspec import ParamSpec
from seal_sim_pkg.ros.blocks import pack_block
from seal_sim_pkg.ros.nodeutil import (
    accept_integers_for_doubles,
    descriptor,
    run_node,
    unknown_parameters,
    warn_unknown_overrides,
)
from seal_sim_pkg.ros.qos import (
    alarm_changes_qos,
    alarm_qos,
    block_qos,
    diagnostics_qos,
    indicator_alarms_qos,
    meter_qos,
    service_qos,
    spectrum_qos,
)

from ..core.alarms import LEVEL_NAMES, AlarmEvent
from ..core.analyser import SealAnalyser, Status
from ..core.settings import (
    INDICATORS,
    NODE_ONLY_PARAMETERS,
    SETTING_SPECS,
    MonitorSettings,
    SettingsError,
)

__all__ = ["MonitorNode", "main"]

#: the alarm status is refreshed (and the no-data check run) this often, wall time (s): a
#: consumer, or a test runner, sees the monitor's progress within 0.2 s
HEARTBEAT_PERIOD_S = 0.2
#: /diagnostics goes out every this many heartbeats (1 Hz), and on every level change
DIAGNOSTICS_EVERY_BEATS = 5


def _descriptor(name: str, description: str, spec: ParamSpec | None = None) -> ParameterDescriptor:
    if spec is not None:
        return descriptor(name, spec, description=description)
    return ParameterDescriptor(name=name, description=description)


def _declare_parameters(node: Node) -> dict[str, Any]:
    """Declare the monitor's parameters on ``node`` (descriptors: unit, range, meaning).

    Returns the settings' defaults by flat name (``film_margin.alert``, ...).
    """
    defaults = MonitorSettings().flat()
    accept_integers_for_doubles(
        node,
        {n for n, v in defaults.items() if isinstance(v, float)}
        | {"spectrum_rate_hz", "probe_angles_deg"},
    )
    for name, value in defaults.items():
        if name in SETTING_SPECS:
            spec = SETTING_SPECS[name]
            node.declare_parameter(
                name, value, _descriptor(name, f"{spec.description} [{spec.unit}]", spec)
            )
        elif name == "probe_angles_deg":
            node.declare_parameter(
                name,
                value,
                _descriptor(name, "stator-fixed angles of the proximity probes from xi [deg]"),
            )
        elif name == "latching":
            node.declare_parameter(
                name, value, _descriptor(name, f"latch alarms until {SERVICE_ALARM_RESET}")
            )
        else:
            ind, key = name.split(".", 1)
            indicator = INDICATORS[ind]
            desc = {
                "alert": "alert setpoint (WARN)",
                "danger": "danger setpoint (ERROR)",
                "deadband": "deadband for clearing",
                "enabled": "indicator takes part in the alarm",
            }[key]
            unit = "" if key == "enabled" else f" [{indicator.unit}]"
            node.declare_parameter(name, value, _descriptor(name, f"{ind}: {desc}{unit}"))
    node.declare_parameter(
        "use_contact_channel",
        True,
        _descriptor(
            "use_contact_channel",
            f"analyse the {TOPIC_CONTACT} channel (a load/AE channel on an instrumented rig)",
        ),
    )
    node.declare_parameter(
        "hardware_id",
        MONITOR_HARDWARE_ID,
        _descriptor("hardware_id", "hardware_id in the diagnostics"),
    )
    node.declare_parameter(
        "spectrum_rate_hz",
        2.0,
        _descriptor("spectrum_rate_hz", f"{TOPIC_SPECTRUM} publish rate [Hz]"),
    )
    warn_unknown_overrides(node)
    return defaults


def _diagnostic(
    level: int, name: str, message: str, hardware_id: str, values: dict[str, str]
) -> DiagnosticStatus:
    """A ``DiagnosticStatus`` of the monitor: its level as the one byte the message holds."""
    return DiagnosticStatus(
        level=level.to_bytes(1, "little"),
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=k, value=v) for k, v in values.items()],
    )


def _indicator_values(
    name: str, level: int, t: float, onset: float, value: float, alert: float, danger: float
) -> dict[str, str]:
    """The values of a change of indicator ``name`` (seal/indicator_changes, docs/interfaces.md)."""
    return {
        "indicator": name,
        "level": LEVEL_NAMES[level],
        "data_time_s": f"{t:.6f}",
        "onset_time_s": f"{onset:.6f}",
        "value": f"{value:.6g}",
        "unit": INDICATORS[name].unit,
        "alert": f"{alert:g}",
        "danger": f"{danger:g}",
    }


class MonitorNode(Node):
    """Machinery-protection style monitor of the seal rig."""

    def __init__(self, **kwargs: Any) -> None:
        # undeclared names are refused by our own callback, which names them (rclpy's does not)
        super().__init__(NODE_MONITOR, allow_undeclared_parameters=True, **kwargs)
        defaults = _declare_parameters(self)

        flat = {name: self.get_parameter(name).value for name in defaults}
        self.settings = MonitorSettings.from_flat(flat)  # raises SettingsError before anything runs
        self.hardware_id = str(self.get_parameter("hardware_id").value)
        rate = float(self.get_parameter("spectrum_rate_hz").value)
        if not 0.0 < rate <= 100.0:
            raise SettingsError(
                f"parameter 'spectrum_rate_hz' = {rate!r} is out of range: must be in (0, 100] Hz"
            )
        self.analyser = SealAnalyser(
            self.settings, bool(self.get_parameter("use_contact_channel").value)
        )

        self.pub_alarm = self.create_publisher(DiagnosticStatus, TOPIC_ALARM, alarm_qos())
        self.pub_diag = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, diagnostics_qos())
        self.pub_spectrum = self.create_publisher(Float64MultiArray, TOPIC_SPECTRUM, spectrum_qos())
        # the alarm history: every level change, numbered, deep enough for a slow consumer
        self.pub_changes = self.create_publisher(
            DiagnosticStatus, TOPIC_ALARM_CHANGES, alarm_changes_qos()
        )
        self.pub_indicator_changes = self.create_publisher(
            DiagnosticStatus, TOPIC_INDICATOR_CHANGES, alarm_changes_qos()
        )
        self.pub_indicators = self.create_publisher(
            DiagnosticArray, TOPIC_INDICATOR_ALARMS, indicator_alarms_qos()
        )
        #: names this monitor's life: a consumer tells a restarted monitor (its sequence begins
        #: again at 1) from changes it missed
        self.stream_id = f"{time.time_ns()}-{os.getpid()}"
        self._change_seq = 0
        self._indicator_seq = 0
        self._overall_seen = 0  # analyser.overall_events already published as changes
        self._events_seen = 0  # analyser.events (per indicator) already published
        for topic in BLOCK_TOPICS:
            self.create_subscription(
                Float64MultiArray, topic, self._make_callback(topic), block_qos(), raw=True
            )
        # the meters (torque, temperature): optional, a rig without them leaves their
        # indicators unset
        self.create_subscription(
            Float64MultiArray,
            TOPIC_METERS,
            self._make_callback(TOPIC_METERS),
            meter_qos(),
            raw=True,
        )
        # the simulator's status carries the seal's own sigma and C0: a monitor set to another
        # seal's says so (status values, log)
        self._reported_seal: dict[str, str] | None = None
        self.create_subscription(
            DiagnosticArray, TOPIC_DIAGNOSTICS, self._on_diagnostics, diagnostics_qos()
        )
        self.create_service(Trigger, SERVICE_ALARM_RESET, self._on_reset, qos_profile=service_qos())
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._t_start = time.monotonic()
        self._published_level: int | None = None
        self._beats = 0
        self.blocks_received = 0
        self.busy_s = 0.0
        # the timers, and the same work done from the block callbacks when a timer is late by
        # more than its period: behind the stream (a backlog of blocks), the events executor
        # runs the subscriptions' events before the timers', and the status (with its data
        # time, which a scenario runner waits on) would stop until the backlog is gone
        self._spectrum_period_s = 1.0 / rate
        now = time.monotonic()
        self._last_beat = self._last_spectrum = now
        self.create_timer(HEARTBEAT_PERIOD_S, self._on_heartbeat_timer, clock=self._steady)
        self.create_timer(self._spectrum_period_s, self._on_spectrum_timer, clock=self._steady)
        self._publish_initial_states()
        self._publish_status(force=True)
        self.get_logger().info(
            f"monitoring seal/* with sigma = {self.settings.surface_sigma:g} m, "
            f"C0 = {self.settings.clearance:g} m; "
            f"film margin alert/danger {self.settings.setpoints('film_margin').alert:g}/"
            f"{self.settings.setpoints('film_margin').danger:g} sigma"
        )

    # ------------------------------------------------------------------ input
    def _make_callback(self, topic: str) -> Callable[[bytes], None]:
        kind = METER_KIND if topic == TOPIC_METERS else BLOCK_KIND[topic]

        def cb(raw: bytes) -> None:
            t0 = time.perf_counter()
            self.blocks_received += 1
            try:
                channels, rows = read_block(raw)
            except Exception as exc:  # any message it cannot read is bad data, never the end
                self._unusable(kind, f"{kind}: malformed block: {exc}")
                return
            lost_before = self.analyser.frames_incomplete
            unusable_before = sum(self.analyser.unusable.values())
            try:
                events = self.analyser.feed(kind, channels, rows, wall_time_s=time.monotonic())
            except Exception as exc:  # a defect, not data: logged, counted, and the node goes on
                self.get_logger().error(
                    f"analysis failed on a {kind} block: {exc!r}", throttle_duration_sec=5.0
                )
                self._unusable(kind, f"{kind}: analysis failed: {exc}")
                return
            if sum(self.analyser.unusable.values()) > unusable_before:
                self.get_logger().warning(
                    f"unusable {kind} block: {self.analyser.last_unusable}",
                    throttle_duration_sec=5.0,
                )
            if self.analyser.frames_incomplete > lost_before:
                self.get_logger().warn(
                    f"{self.analyser.frames_incomplete} frame(s) dropped so far: "
                    "a tilt or film block never arrived "
                    "(this monitor fell more than its queue behind the stream; "
                    "pace the simulator lower)",
                    throttle_duration_sec=5.0,
                )
            for ev in events:
                self.get_logger().info(
                    f"{ev.indicator}: {LEVEL_NAMES[ev.previous]} -> {LEVEL_NAMES[ev.level]} "
                    f"at t = {ev.t:.4f} s "
                    f"(onset {ev.onset_t:.4f} s): {ev.reason}"
                )
            if events:
                self._publish_indicator_changes()
            if (
                self.analyser.overall_level != self._published_level
                or self.analyser.changes_pending
            ):
                self._publish_status()
            self.busy_s += time.perf_counter() - t0
            self._timers_overdue()

        return cb

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.hardware_id != SIMULATOR_HARDWARE_ID:
                continue
            values = {kv.key: kv.value for kv in st.values}
            if "surface_sigma_m" not in values:
                continue
            self._reported_seal = values
            self._check_seal()

    def _check_seal(self) -> None:
        if self._reported_seal is None:
            return
        if self.analyser.note_seal(self._reported_seal):
            if self.analyser.seal_mismatch:
                self.get_logger().warning(
                    f"monitor settings differ from the seal's: {self.analyser.seal_mismatch} "
                    "(give the monitor the seal's preset, e.g. --params-file <preset>.yaml)"
                )
            else:
                self.get_logger().info("monitor settings match the seal's parameters")
            self._publish_status(force=True)

    def _unusable(self, kind: str, reason: str) -> None:
        self.analyser.reject(kind, reason)
        self.get_logger().warning(f"unusable message: {reason}", throttle_duration_sec=5.0)

    # ------------------------------------------------------------------ output
    def _on_heartbeat_timer(self) -> None:
        if time.monotonic() - self._last_beat >= 0.5 * HEARTBEAT_PERIOD_S:
            self._heartbeat()

    def _on_spectrum_timer(self) -> None:
        if time.monotonic() - self._last_spectrum >= 0.5 * self._spectrum_period_s:
            self._publish_spectrum()

    def _timers_overdue(self) -> None:
        """The timers' work, when the executor has not run them for more than their period."""
        now = time.monotonic()
        if now - self._last_beat >= 2.0 * HEARTBEAT_PERIOD_S:
            self._heartbeat()
        if now - self._last_spectrum >= 2.0 * self._spectrum_period_s:
            self._publish_spectrum()

    def _heartbeat(self) -> None:
        self._last_beat = time.monotonic()
        self.analyser.check_stale(time.monotonic())
        self._beats += 1
        self._publish_status(force=True, diagnostics=self._beats % DIAGNOSTICS_EVERY_BEATS == 0)

    def _status_msg(
        self, st: Status, name: str, extra: dict[str, Any] | None = None
    ) -> DiagnosticStatus:
        values = dict(st.values, **(extra or {}))
        return _diagnostic(st.level, name, st.message, self.hardware_id, values)

    def _publish_status(self, force: bool = False, diagnostics: bool = True) -> None:
        st = self.analyser.status()
        wall = max(time.monotonic() - self._t_start, 1e-9)
        extra = {
            "blocks_received": str(self.blocks_received),
            "processing_busy_fraction": f"{self.busy_s / wall:.4f}",
        }
        # every level change of the frames analysed since the last status, at its own data time
        # (one block can complete many frames when a stream catches up; the status after them
        # alone would date a trip at the end of the batch); each also goes out on the history
        self._publish_indicator_changes()
        changes = self._take_changes(extra)
        for ch in changes:
            if ch.level != self._published_level:
                self.pub_alarm.publish(self._status_msg(ch, MONITOR_STATUS_NAME, extra))
                self._published_level = ch.level
        changed = st.level != self._published_level or bool(changes)
        if not force and st.level == self._published_level:
            if changed:
                self._publish_diagnostics(self._status_msg(st, MONITOR_STATUS_NAME, extra))
            return
        self._published_level = st.level
        overall = self._status_msg(st, MONITOR_STATUS_NAME, extra)
        self.pub_alarm.publish(overall)
        if diagnostics or changed:
            self._publish_diagnostics(overall)

    def _publish_diagnostics(self, overall: DiagnosticStatus) -> None:
        indicators = self._indicator_statuses()
        arr = DiagnosticArray(status=[overall, *indicators])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(arr)
        self._publish_indicator_state(indicators)

    # ------------------------------------------------------------------ the alarm history
    def _indicator_statuses(self) -> list[DiagnosticStatus]:
        return [
            self._status_msg(
                self.analyser.indicator_status(name), monitor_indicator_status_name(name)
            )
            for name in INDICATORS
        ]

    def _publish_indicator_state(self, indicators: list[DiagnosticStatus] | None = None) -> None:
        """The indicators' current state on the latched ``seal/indicator_alarms``."""
        arr = DiagnosticArray(status=indicators or self._indicator_statuses())
        arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_indicators.publish(arr)

    def _history_values(self, seq: int, previous: int | None) -> dict[str, str]:
        return {
            "sequence": str(seq),
            "stream_id": self.stream_id,
            "previous_level": "" if previous is None else LEVEL_NAMES[previous],
        }

    def _publish_change(self, st: Status, previous: int | None, extra: dict[str, str]) -> None:
        self._change_seq += 1
        values = dict(extra, **self._history_values(self._change_seq, previous))
        self.pub_changes.publish(self._status_msg(st, MONITOR_STATUS_NAME, values))

    def _take_changes(self, extra: dict[str, str]) -> list[Status]:
        """The overall level changes since the last call, each published on the history.

        The analyser keeps the full status of at most ``MAX_KEPT_CHANGES`` changes between two
        calls; its ``overall_events`` holds every change (data time, level, previous, message),
        so a change beyond those is published too, with the values it has.
        """
        kept = self.analyser.take_changes()
        events = self.analyser.overall_events
        if len(events) < self._overall_seen:  # the analyser's list was replaced: start over
            self._overall_seen = max(len(events) - len(kept), 0)
        new = events[self._overall_seen :]
        self._overall_seen = len(events)
        out: list[Status] = []
        for i, (t, level, previous, message) in enumerate(new):
            st = kept[i] if i < len(kept) and kept[i].level == level else None
            if st is None:
                st = Status(
                    level,
                    message,
                    t,
                    {"level": LEVEL_NAMES[level], "data_time_s": f"{t:.6f}"},
                )
            self._publish_change(st, previous, extra)
            out.append(st)
        return out

    def _indicator_change_msg(
        self,
        name: str,
        level: int,
        previous: int | None,
        reason: str,
        t: float,
        onset: float,
        value: float,
    ) -> DiagnosticStatus:
        self._indicator_seq += 1
        sp = self.analyser.channels[name].setpoints
        values = {
            **self._history_values(self._indicator_seq, previous),
            **_indicator_values(name, level, t, onset, value, sp.alert, sp.danger),
        }
        status_name = monitor_indicator_status_name(name)
        return _diagnostic(level, status_name, reason, self.hardware_id, values)

    def _publish_indicator_changes(self) -> None:
        """Every indicator level change not yet published, in order, on the history."""
        events: list[AlarmEvent] = self.analyser.events
        if len(events) < self._events_seen:  # the analyser's list was replaced: start over
            self._events_seen = 0
        new = events[self._events_seen :]
        if not new:
            return
        self._events_seen = len(events)
        for ev in new:
            self.pub_indicator_changes.publish(
                self._indicator_change_msg(
                    ev.indicator, ev.level, ev.previous, ev.reason, ev.t, ev.onset_t, ev.value
                )
            )
        self._publish_indicator_state()

    def _publish_initial_states(self) -> None:
        """Sequence 1 of each history: the monitor's state at start (before any data)."""
        st = self.analyser.status()
        self._overall_seen = len(self.analyser.overall_events)
        self._events_seen = len(self.analyser.events)
        self._publish_change(st, None, {})
        for name, ch in self.analyser.channels.items():
            self.pub_indicator_changes.publish(
                self._indicator_change_msg(
                    name,
                    ch.level,
                    None,
                    ch.describe(),
                    self.analyser.t,
                    ch.onset_t,
                    self.analyser.values.get(name, float("nan")),
                )
            )
        self._publish_indicator_state()

    def _publish_spectrum(self) -> None:
        self._last_spectrum = time.monotonic()
        sp = self.analyser.spectrum
        if sp is None:
            return
        max_order = self.settings.max_order
        full_sel = np.abs(sp.full_orders) <= max_order + 1e-9
        orders = sp.full_orders[full_sel]
        one = np.full((orders.size, 2), np.nan)
        pos = orders >= -1e-12
        idx = np.searchsorted(sp.orders, orders[pos] - 1e-9)
        one[pos, 0] = sp.gamma_xi[idx]
        one[pos, 1] = sp.gamma_eta[idx]
        rows = np.column_stack((orders, one, sp.full[full_sel]))
        msg = pack_block(SPECTRUM_CHANNELS, rows, row_label=SPECTRUM_ROW_LABEL)
        self.pub_spectrum.publish(msg)

    # ------------------------------------------------------------------ services / parameters
    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        events = self.analyser.reset_alarms()
        still = [ch.name for ch in self.analyser.channels.values() if ch.level > 0]
        response.success = True
        response.message = (
            f"cleared {', '.join(e.indicator for e in events) or 'nothing latched'}"
            + (f"; still active: {', '.join(still)}" if still else "")
        )
        self.get_logger().info(f"alarm reset: {response.message}")
        self._publish_status(force=True)
        return response

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        unknown = unknown_parameters(self, params)
        if unknown:
            reason = (
                f"unknown parameter(s) {', '.join(repr(n) for n in unknown)} of the monitor "
                "(see docs/alarms.md)"
            )
            self.get_logger().warning(f"rejected parameter change: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        changes = {p.name: p.value for p in params if p.name in self.settings.flat()}
        for p in params:
            if p.name in NODE_ONLY_PARAMETERS:
                return SetParametersResult(
                    successful=False, reason=f"parameter '{p.name}' is read-only at run time"
                )
        if not changes:
            return SetParametersResult(successful=True)
        try:
            new = self.settings.replace(**changes)
        except (SettingsError, ValueError) as exc:
            self.get_logger().warning(f"rejected parameter change: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self.settings = new
        self.analyser.configure(new)
        self._check_seal()
        self.get_logger().info(
            "settings changed: " + ", ".join(f"{k} = {v}" for k, v in changes.items())
        )
        return SetParametersResult(successful=True)


def read_block(raw: bytes) -> tuple[tuple[str, ...], np.ndarray]:
    """A block message's (channels, rows) from its CDR bytes: what ``unpack_block`` gives.

    A little-endian ``Float64MultiArray`` in the block layout is read straight from the bytes
    (:func:`seal_sim_pkg.interface.blocks.block_from_cdr`, as the report reads bags: 8 us a message
    against 25 us for rclpy's deserialisation to a message and ``unpack_block``); anything else
    takes rclpy's deserialiser and ``unpack_block`` (which reads it, or says what is wrong).
    The rows are read-only (a view of the message's bytes): the analyser copies them.
    """
    block = block_from_cdr(raw)
    if block is not None:
        return block
    return unpack_block(deserialize_message(raw, Float64MultiArray))


def main(args: list[str] | None = None) -> int:
    """Run the monitor node until Ctrl-C / SIGTERM; returns the exit code (2 on bad settings)."""
    return run_node(
        MonitorNode, NODE_MONITOR, (SettingsError,), args, executor_factory=EventsExecutor
    )


if __name__ == "__main__":
    sys.exit(main())
