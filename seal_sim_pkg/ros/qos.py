"""QoS profiles of the rig's topics, one per stream (depths from the stream contract).

=============  ===========  ================  =====  ===========================================
stream         reliability  durability        depth  why
=============  ===========  ================  =====  ===========================================
block streams  reliable     volatile          1000   full-rate data: a subscriber that stalls
                                                     for seconds must still lose nothing
meters         reliable     volatile          1000   one message per block, as the block streams
contact alarm  reliable     transient-local   1      a late subscriber gets the current state
alarm history  reliable     transient-local   1000   every level change (overall, per indicator),
                                                     numbered: a slow consumer misses none
indicators     reliable     transient-local   1      the current state of every indicator
/clock         reliable     volatile          10     sim time; only the newest matters
/diagnostics   reliable     volatile          10     the ROS convention for diagnostics
spectrum       reliable     volatile          10     2 Hz snapshots; only the newest matters
ground truth   reliable     volatile          1000   one per block: a test's answer key loses
                                                     nothing either
services       reliable     volatile          100    a burst of requests is answered in full
=============  ===========  ================  =====  ===========================================
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..interface.contract import (
    ALARM_CHANGES_QOS_DEPTH,
    ALARM_QOS_DEPTH,
    BLOCK_QOS_DEPTH,
    CLOCK_QOS_DEPTH,
    DIAGNOSTICS_QOS_DEPTH,
    METER_QOS_DEPTH,
    SERVICE_QOS_DEPTH,
    SPECTRUM_QOS_DEPTH,
)

__all__ = [
    "alarm_changes_qos",
    "alarm_qos",
    "alarm_subscriber_qos",
    "block_qos",
    "clock_qos",
    "diagnostics_qos",
    "indicator_alarms_qos",
    "meter_qos",
    "service_qos",
    "spectrum_qos",
    "truth_qos",
]


def _reliable(depth: int, latched: bool = False) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def block_qos() -> QoSProfile:
    """The block streams: reliable, keep-last ``BLOCK_QOS_DEPTH``, volatile."""
    return _reliable(BLOCK_QOS_DEPTH)


def meter_qos() -> QoSProfile:
    """The meter stream: reliable, keep-last ``METER_QOS_DEPTH``, volatile (as the blocks)."""
    return _reliable(METER_QOS_DEPTH)


def truth_qos() -> QoSProfile:
    """The ground truth: a status per block, reliable keep-last ``BLOCK_QOS_DEPTH`` (as blocks)."""
    return _reliable(BLOCK_QOS_DEPTH)


def alarm_qos() -> QoSProfile:
    """The contact alarm as published: reliable, transient-local, depth 1."""
    return _reliable(ALARM_QOS_DEPTH, latched=True)


def alarm_subscriber_qos(depth: int = 100) -> QoSProfile:
    """A subscriber of the alarm that keeps every level change it receives (transient-local)."""
    return _reliable(depth, latched=True)


def alarm_changes_qos() -> QoSProfile:
    """The alarm history (``seal/alarm_changes``, ``seal/indicator_changes``), both ends.

    Reliable, transient-local, keep-last ``ALARM_CHANGES_QOS_DEPTH``: a subscriber with this
    profile receives every change in order unless it falls that many changes behind, and on
    joining late the last that many.
    """
    return _reliable(ALARM_CHANGES_QOS_DEPTH, latched=True)


def indicator_alarms_qos() -> QoSProfile:
    """The indicators' current state (``seal/indicator_alarms``): reliable, latched, depth 1."""
    return _reliable(ALARM_QOS_DEPTH, latched=True)


def clock_qos() -> QoSProfile:
    """The /clock stream: reliable, keep-last ``CLOCK_QOS_DEPTH``, volatile."""
    return _reliable(CLOCK_QOS_DEPTH)


def diagnostics_qos() -> QoSProfile:
    """The diagnostics stream: reliable, keep-last ``DIAGNOSTICS_QOS_DEPTH``, volatile."""
    return _reliable(DIAGNOSTICS_QOS_DEPTH)


def spectrum_qos() -> QoSProfile:
    """The spectrum stream: reliable, keep-last ``SPECTRUM_QOS_DEPTH``, volatile."""
    return _reliable(SPECTRUM_QOS_DEPTH)


def service_qos() -> QoSProfile:
    """The rig's services: reliable, ``SERVICE_QOS_DEPTH`` requests queued (ROS's default is 10)."""
    return _reliable(SERVICE_QOS_DEPTH)
