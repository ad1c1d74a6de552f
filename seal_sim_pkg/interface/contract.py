"""The stream interface contract of the rig: the one place every name and number of it is defined.

The simulator, the monitor, the recorder, the player, ``seal-rig run``, the offline analysis
and the tests all import these; nothing else spells a topic name, a channel list, a queue
depth, an alarm level or a hardware id. docs/interfaces.md and docs/alarms.md describe the
same contract for users.

Standard library only: consumers of the contract (ROS nodes, bag readers, users' tools)
import it without pulling in the physics or ROS.
"""

from __future__ import annotations

from typing import Final

__all__ = [
    "ALARM_CHANGES_QOS_DEPTH",
    "ALARM_QOS_DEPTH",
    "BLOCK_KIND",
    "BLOCK_QOS_DEPTH",
    "BLOCK_ROW_LABEL",
    "BLOCK_TOPICS",
    "CLOCK_QOS_DEPTH",
    "CONTACT_CHANNELS",
    "CONTACT_FORCE_THRESHOLD_N",
    "DIAGNOSTICS_QOS_DEPTH",
    "ERROR",
    "LEVEL_CODES",
    "LEVEL_NAMES",
    "METER_CHANNELS",
    "METER_KIND",
    "METER_QOS_DEPTH",
    "MONITOR_HARDWARE_ID",
    "MONITOR_OUTPUT_TOPICS",
    "MONITOR_STATUS_NAME",
    "NODE_MONITOR",
    "NODE_RECORDER",
    "NODE_SIMULATOR",
    "NODE_VIEW",
    "OK",
    "RECORDED_TOPICS",
    "RECORDER_HARDWARE_ID",
    "RECORDER_STATUS_NAME",
    "SEAL_REPORT_KEYS",
    "SERVICE_ALARM_RESET",
    "SERVICE_INJECT_FAULT",
    "SERVICE_PAUSE",
    "SERVICE_QOS_DEPTH",
    "SERVICE_RESET",
    "SHARED_SEAL_PARAMETERS",
    "SIMULATOR_HARDWARE_ID",
    "SIMULATOR_STATUS_NAME",
    "SPECTRUM_CHANNELS",
    "SPECTRUM_QOS_DEPTH",
    "SPECTRUM_ROW_LABEL",
    "STALE",
    "STREAM_KINDS",
    "TILT_CHANNELS",
    "TOPIC_ALARM",
    "TOPIC_ALARM_CHANGES",
    "TOPIC_CLOCK",
    "TOPIC_CONTACT",
    "TOPIC_DIAGNOSTICS",
    "TOPIC_FILM",
    "TOPIC_INDICATOR_ALARMS",
    "TOPIC_INDICATOR_CHANGES",
    "TOPIC_METERS",
    "TOPIC_SPECTRUM",
    "TOPIC_TILT",
    "TOPIC_TREND_CONTACT",
    "TOPIC_TREND_FILM",
    "TOPIC_TREND_METERS",
    "TOPIC_TREND_SPEED",
    "TOPIC_TREND_TILT_MAX",
    "TOPIC_TREND_TILT_MIN",
    "TOPIC_TRUTH",
    "TOPIC_TYPES",
    "TREND_PERIOD_S",
    "TREND_QOS_DEPTH",
    "TREND_TOPICS",
    "TRUTH_HARDWARE_ID",
    "TRUTH_STATUS_NAME",
    "WARN",
    "absolute",
    "film_channels",
    "monitor_indicator_status_name",
]

# ---------------------------------------------------------------------- node names
NODE_SIMULATOR: Final = "simulator"
NODE_MONITOR: Final = "monitor"
NODE_RECORDER: Final = "recorder"
#: the live view (Rerun, docs/viewing.md)
NODE_VIEW: Final = "view"

# ---------------------------------------------------------------------- topics and services
# Relative names: a node's namespace applies (absolute in bags and for graph queries).
TOPIC_TILT: Final = "seal/tilt"
TOPIC_FILM: Final = "seal/film_thickness"
TOPIC_CONTACT: Final = "seal/contact_force"
TOPIC_ALARM: Final = "seal/contact_alarm"
#: every level change of the overall alarm, in order, numbered (``sequence``): the alarm history
#: a slow consumer cannot miss (docs/interfaces.md, "The alarm history")
TOPIC_ALARM_CHANGES: Final = "seal/alarm_changes"
#: every level change of each indicator, in order, numbered (one sequence over all indicators)
TOPIC_INDICATOR_CHANGES: Final = "seal/indicator_changes"
#: the current state of every indicator (a DiagnosticArray, latched): for late joiners
TOPIC_INDICATOR_ALARMS: Final = "seal/indicator_alarms"
TOPIC_SPECTRUM: Final = "seal/spectrum"
#: the bench's meters beyond the probes: leakage, friction torque and power, face temperature
TOPIC_METERS: Final = "seal/meters"
#: the answer key of alarm tests: what the model (not the instruments) says, per block
TOPIC_TRUTH: Final = "seal/truth"
#: the trends for ROS plotters (Foxglove, PlotJuggler, rqt_plot): standard stamped messages,
#: one of each per TREND_PERIOD_S of data time (docs/interfaces.md, "Trends")
TOPIC_TREND_TILT_MIN: Final = "seal/trend/tilt_min"
TOPIC_TREND_TILT_MAX: Final = "seal/trend/tilt_max"
TOPIC_TREND_FILM: Final = "seal/trend/film"
TOPIC_TREND_CONTACT: Final = "seal/trend/contact"
TOPIC_TREND_METERS: Final = "seal/trend/meters"
TOPIC_TREND_SPEED: Final = "seal/trend/speed"
TOPIC_DIAGNOSTICS: Final = "/diagnostics"
TOPIC_CLOCK: Final = "/clock"

SERVICE_RESET: Final = "seal/reset"
SERVICE_PAUSE: Final = "seal/pause"
SERVICE_INJECT_FAULT: Final = "seal/inject_fault"
SERVICE_ALARM_RESET: Final = "seal/alarm_reset"


def absolute(topic: str) -> str:
    """The absolute name of a topic in the root namespace (as bags and graph queries use it)."""
    return topic if topic.startswith("/") else "/" + topic


#: the full-rate block streams, in the order the simulator publishes them
BLOCK_TOPICS: Final = (TOPIC_TILT, TOPIC_FILM, TOPIC_CONTACT)
#: block topic -> the monitor core's name for it
BLOCK_KIND: Final = {TOPIC_TILT: "tilt", TOPIC_FILM: "film", TOPIC_CONTACT: "contact"}
#: the meter stream: blocks of the meters' own samples (every k-th sample, docs/interfaces.md);
#: optional for its consumers (a bag recorded before it has none)
METER_KIND: Final = "meters"
#: the trend topics, in the order the simulator publishes them
TREND_TOPICS: Final = (
    TOPIC_TREND_TILT_MIN,
    TOPIC_TREND_TILT_MAX,
    TOPIC_TREND_FILM,
    TOPIC_TREND_CONTACT,
    TOPIC_TREND_METERS,
    TOPIC_TREND_SPEED,
)
#: data time each trend message sums up (s): 10 messages a second of each at x1
TREND_PERIOD_S: Final = 0.1
#: the simulator's streams by their kind, in the order it publishes each block of them
STREAM_KINDS: Final = ("tilt", "film", "contact", METER_KIND)
#: what the monitor publishes (not replayed from a bag into a monitor under test)
MONITOR_OUTPUT_TOPICS: Final = (
    TOPIC_ALARM,
    TOPIC_ALARM_CHANGES,
    TOPIC_INDICATOR_CHANGES,
    TOPIC_INDICATOR_ALARMS,
    TOPIC_SPECTRUM,
    TOPIC_DIAGNOSTICS,
)
#: what the recorder records by default (absolute names): not the trends, which are formed from
#: the block streams (a recorder asked for them knows their types: TOPIC_TYPES)
RECORDED_TOPICS: Final = tuple(
    absolute(t)
    for t in (
        *BLOCK_TOPICS,
        TOPIC_METERS,
        TOPIC_ALARM,
        TOPIC_ALARM_CHANGES,
        TOPIC_INDICATOR_CHANGES,
        TOPIC_INDICATOR_ALARMS,
        TOPIC_SPECTRUM,
        TOPIC_TRUTH,
        TOPIC_DIAGNOSTICS,
        TOPIC_CLOCK,
    )
)
#: message type of every rig topic (absolute names)
TOPIC_TYPES: Final = {
    absolute(TOPIC_TILT): "std_msgs/msg/Float64MultiArray",
    absolute(TOPIC_FILM): "std_msgs/msg/Float64MultiArray",
    absolute(TOPIC_CONTACT): "std_msgs/msg/Float64MultiArray",
    absolute(TOPIC_METERS): "std_msgs/msg/Float64MultiArray",
    absolute(TOPIC_ALARM): "diagnostic_msgs/msg/DiagnosticStatus",
    absolute(TOPIC_ALARM_CHANGES): "diagnostic_msgs/msg/DiagnosticStatus",
    absolute(TOPIC_INDICATOR_CHANGES): "diagnostic_msgs/msg/DiagnosticStatus",
    absolute(TOPIC_INDICATOR_ALARMS): "diagnostic_msgs/msg/DiagnosticArray",
    absolute(TOPIC_SPECTRUM): "std_msgs/msg/Float64MultiArray",
    absolute(TOPIC_TRUTH): "diagnostic_msgs/msg/DiagnosticStatus",
    absolute(TOPIC_TREND_TILT_MIN): "geometry_msgs/msg/Vector3Stamped",
    absolute(TOPIC_TREND_TILT_MAX): "geometry_msgs/msg/Vector3Stamped",
    absolute(TOPIC_TREND_FILM): "geometry_msgs/msg/Vector3Stamped",
    absolute(TOPIC_TREND_CONTACT): "geometry_msgs/msg/WrenchStamped",
    absolute(TOPIC_TREND_METERS): "geometry_msgs/msg/Vector3Stamped",
    absolute(TOPIC_TREND_SPEED): "geometry_msgs/msg/TwistStamped",
    TOPIC_DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
    TOPIC_CLOCK: "rosgraph_msgs/msg/Clock",
}

# ---------------------------------------------------------------------- block layout
#: label of ``layout.dim[0]`` of a stream block (rows are samples) and of the spectrum (orders)
BLOCK_ROW_LABEL: Final = "sample"
SPECTRUM_ROW_LABEL: Final = "order"
TILT_CHANNELS: Final = ("t", "shaft_angle", "gamma_xi", "gamma_eta", "u_z")
CONTACT_CHANNELS: Final = ("t", "f_z", "m_xi", "m_eta")
SPECTRUM_CHANNELS: Final = ("order", "gamma_xi", "gamma_eta", "whirl")
#: the meter stream's channels (SI: s, rad/s, m^3/s, N m, W, K, rad)
METER_CHANNELS: Final = (
    "t",
    "shaft_speed",
    "leakage",
    "friction_torque",
    "friction_power",
    "face_temperature",
    "coning",
)


def film_channels(n_probes: int) -> tuple[str, ...]:
    """Channels of the film-thickness stream: t, h_min, probe_0 ... probe_{n-1}."""
    return ("t", "h_min", *(f"probe_{i}" for i in range(n_probes)))


# ---------------------------------------------------------------------- QoS depths (ros/qos.py)
#: Reliable keep-last history of the block streams: 10 s of blocks at the default 100 blocks/s,
#: so a subscriber that stalls for seconds still loses nothing.
BLOCK_QOS_DEPTH: Final = 1000
#: The meter stream: one message per block like the block streams, the same 10 s of history.
METER_QOS_DEPTH: Final = 1000
#: The alarm is transient-local with depth 1: a late subscriber gets the current state.
ALARM_QOS_DEPTH: Final = 1
#: The alarm history (overall and per-indicator change streams): reliable, transient-local,
#: keep-last this many changes. A consumer that subscribes as deep loses no change unless it
#: falls this many changes behind (at the fastest, one change per 10 ms frame: 10 s); a late
#: joiner gets the last this many changes, the monitor's current state the last of them.
ALARM_CHANGES_QOS_DEPTH: Final = 1000
CLOCK_QOS_DEPTH: Final = 10
DIAGNOSTICS_QOS_DEPTH: Final = 10
SPECTRUM_QOS_DEPTH: Final = 10
#: The trends: 10 messages a second of each; plotters take the newest
TREND_QOS_DEPTH: Final = 10
#: requests a service queues: a burst of this many sent without waiting is answered in full
SERVICE_QOS_DEPTH: Final = 100

# ---------------------------------------------------------------------- alarm levels
#: diagnostic_msgs/DiagnosticStatus levels; the monitor's alert level is WARN, its danger ERROR.
OK: Final = 0
WARN: Final = 1
ERROR: Final = 2
STALE: Final = 3
LEVEL_NAMES: Final = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}
LEVEL_CODES: Final = {name: code for code, name in LEVEL_NAMES.items()}

# ---------------------------------------------------------------------- diagnostics identity
SIMULATOR_HARDWARE_ID: Final = "seal_rig_simulator"
#: default of the monitor's ``hardware_id`` parameter
MONITOR_HARDWARE_ID: Final = "seal_rig"
SIMULATOR_STATUS_NAME: Final = "seal_rig simulator: stream"
TRUTH_HARDWARE_ID: Final = "seal_rig_truth"
TRUTH_STATUS_NAME: Final = "seal_rig truth"
MONITOR_STATUS_NAME: Final = "seal_rig monitor: contact"
#: the recorder's status on /diagnostics (can it write the bag; what the bag holds)
RECORDER_HARDWARE_ID: Final = "seal_rig_recorder"
RECORDER_STATUS_NAME: Final = "seal_rig recorder: bag"


def monitor_indicator_status_name(indicator: str) -> str:
    """Name of the monitor's per-indicator status on /diagnostics."""
    return f"seal_rig monitor: {indicator}"


# ---------------------------------------------------------------------- shared parameters
#: the seal's parameters every node of the rig reads (a preset's ``/**`` section): the monitor
#: needs the seal's roughness, clearance, dam and probe geometry as much as the simulator does
SHARED_SEAL_PARAMETERS: Final = (
    "surface_sigma",
    "clearance",
    "inner_radius",
    "outer_radius",
    "coning",
    "probe_angles_deg",
    "probe_radius",
)

#: the key under which the simulator's diagnostics and the monitor's status report each of
#: them (SI units in the key)
SEAL_REPORT_KEYS: Final = {
    "surface_sigma": "surface_sigma_m",
    "clearance": "clearance_m",
    "inner_radius": "inner_radius_m",
    "outer_radius": "outer_radius_m",
    "coning": "coning_rad",
    "probe_angles_deg": "probe_angles_deg",
    "probe_radius": "probe_radius_m",
}

# ---------------------------------------------------------------------- ground truth
#: Axial asperity contact force above which the faces count as in contact (N): the definition of
#: "contact" in summaries, reports, detection statistics and ground truth.
CONTACT_FORCE_THRESHOLD_N: Final = 1.0e-3
