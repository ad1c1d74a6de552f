"""The ``seal/trend/*`` topics: the rig's trends in standard stamped messages, for ROS plotters.

:class:`TrendPublisher` takes the blocks a node publishes, reduces them with
:class:`~seal_sim_pkg.core.trend.TrendReducer` and publishes one message of each topic per
``TREND_PERIOD_S`` (0.1 s) of data time, stamped with the data time of the interval's end (the
samples' time base, as ``/clock``):

=======================  ===============================  ======================================
topic                    type                             fields
=======================  ===============================  ======================================
``seal/trend/tilt_min``  ``geometry_msgs/Vector3Stamped``  x gamma_xi, y gamma_eta (rad), z u_z
``seal/trend/tilt_max``                                    (m): least / greatest over the interval
``seal/trend/film``      ``geometry_msgs/Vector3Stamped``  x least h_min, y greatest h_min (m),
                                                           z least h_min / sigma
``seal/trend/contact``   ``geometry_msgs/WrenchStamped``   force.z f_z (N), torque.x m_xi,
                                                           torque.y m_eta (N m) at the greatest f_z
``seal/trend/meters``    ``geometry_msgs/Vector3Stamped``  means: x leakage (m^3/s), y friction
                                                           torque (N m), z face temperature (K)
``seal/trend/speed``     ``geometry_msgs/TwistStamped``    angular.z: mean shaft speed (rad/s)
=======================  ===============================  ======================================

QoS: reliable, keep-last 10, volatile (a plotter takes the newest; best-effort subscribers
match too). ``header.frame_id`` is ``seal_stator``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from geometry_msgs.msg import TwistStamped, Vector3, Vector3Stamped, WrenchStamped
from rclpy.node import Node
from std_msgs.msg import Header

from ..core.trend import TrendRecord, TrendReducer
from ..interface.contract import (
    TOPIC_TREND_CONTACT,
    TOPIC_TREND_FILM,
    TOPIC_TREND_METERS,
    TOPIC_TREND_SPEED,
    TOPIC_TREND_TILT_MAX,
    TOPIC_TREND_TILT_MIN,
    TREND_QOS_DEPTH,
)
from .nodeutil import time_msg

__all__ = ["FRAME_ID", "TrendPublisher", "trend_messages"]

#: ``header.frame_id`` of the trend messages
FRAME_ID = "seal_stator"


def _vec(x: float, y: float, z: float) -> Vector3:
    return Vector3(x=float(x), y=float(y), z=float(z))


def trend_messages(record: TrendRecord) -> dict[str, Any]:
    """Topic -> message of one trend record (the meters' topics only when it has meter rows)."""
    header = Header(stamp=time_msg(record.t), frame_id=FRAME_ID)
    f_z, m_xi, m_eta = record.contact
    wrench = WrenchStamped(header=header)
    wrench.wrench.force = _vec(0.0, 0.0, f_z)
    wrench.wrench.torque = _vec(m_xi, m_eta, 0.0)
    out: dict[str, Any] = {
        TOPIC_TREND_TILT_MIN: Vector3Stamped(header=header, vector=_vec(*record.tilt_min)),
        TOPIC_TREND_TILT_MAX: Vector3Stamped(header=header, vector=_vec(*record.tilt_max)),
        TOPIC_TREND_FILM: Vector3Stamped(header=header, vector=_vec(*record.film)),
        TOPIC_TREND_CONTACT: wrench,
    }
    speed, leakage, torque, temperature = record.meters
    if np.isfinite(speed):
        out[TOPIC_TREND_METERS] = Vector3Stamped(
            header=header, vector=_vec(leakage, torque, temperature)
        )
        twist = TwistStamped(header=header)
        twist.twist.angular = _vec(0.0, 0.0, speed)
        out[TOPIC_TREND_SPEED] = twist
    return out


class TrendPublisher:
    """Publishes the trends of the blocks given to :meth:`add` on ``node``'s trend topics."""

    TYPES: ClassVar[dict[str, Any]] = {
        TOPIC_TREND_TILT_MIN: Vector3Stamped,
        TOPIC_TREND_TILT_MAX: Vector3Stamped,
        TOPIC_TREND_FILM: Vector3Stamped,
        TOPIC_TREND_CONTACT: WrenchStamped,
        TOPIC_TREND_METERS: Vector3Stamped,
        TOPIC_TREND_SPEED: TwistStamped,
    }

    def __init__(self, node: Node, surface_sigma: float) -> None:
        self.reducer = TrendReducer(surface_sigma)
        self.publishers = {
            topic: node.create_publisher(kind, topic, TREND_QOS_DEPTH)
            for topic, kind in self.TYPES.items()
        }
        #: trend records published
        self.published = 0

    def add(
        self, tilt: np.ndarray, film: np.ndarray, contact: np.ndarray, meters: np.ndarray
    ) -> None:
        """One block of each stream (rows in the contract's channel order, ``t`` first)."""
        for record in self.reducer.add(tilt, film, contact, meters):
            for topic, msg in trend_messages(record).items():
                self.publishers[topic].publish(msg)
            self.published += 1
