"""The block format of seal_rig's full-rate streams (see docs/interfaces.md).

One message per sample cannot reach rig rates in Python (~200 us per message in a
subscriber), so full-rate data travels in blocks: a ``std_msgs/msg/Float64MultiArray``
whose ``layout.dim[0]`` is {label "sample", size N, stride N*C} and ``layout.dim[1]``
is {label: the comma-separated channel names, size C, stride C}; data row by row,
the first channel ``t`` being each sample's time (s).

:func:`unpack_block` is duck-typed: it reads messages from rclpy subscriptions and
messages deserialised from bags by ``rosbags`` alike, and needs no ROS import.
"""

from __future__ import annotations

import array

import numpy as np

__all__ = [
    "TOPIC_TILT",
    "TOPIC_FILM",
    "TOPIC_CONTACT",
    "TILT_CHANNELS",
    "CONTACT_CHANNELS",
    "film_channels",
    "BlockFormatError",
    "pack_block",
    "unpack_block",
    "block_qos",
]

#: Relative topic names (the node's namespace applies).
TOPIC_TILT = "seal/tilt"
TOPIC_FILM = "seal/film_thickness"
TOPIC_CONTACT = "seal/contact_force"

TILT_CHANNELS = ("t", "shaft_angle", "gamma_xi", "gamma_eta", "u_z")
CONTACT_CHANNELS = ("t", "f_z", "m_xi", "m_eta")
#: Depth of the reliable keep-last history of the block streams: 10 s of blocks at the
#: default 100 blocks/s, so a subscriber that stalls for seconds still loses nothing.
BLOCK_QOS_DEPTH = 1000


def film_channels(n_probes: int) -> tuple[str, ...]:
    """Channels of ``seal/film_thickness``: t, h_min, probe_0 ... probe_{n-1}."""
    return ("t", "h_min", *(f"probe_{i}" for i in range(n_probes)))


class BlockFormatError(ValueError):
    """A message that does not follow the block layout."""


def pack_block(channels: tuple[str, ...], rows: np.ndarray):
    """A ``Float64MultiArray`` holding ``rows`` (N x C, row by row) with the block layout."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    rows = np.ascontiguousarray(rows, dtype=np.float64)
    n, c = rows.shape
    if c != len(channels):
        raise BlockFormatError(f"{c} columns for {len(channels)} channels {channels}")
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label="sample", size=n, stride=n * c),
        MultiArrayDimension(label=",".join(channels), size=c, stride=c),
    ]
    msg.layout.data_offset = 0
    # array.array from bytes takes rclpy's buffer fast path (a numpy array would be
    # copied element by element; ../shared/ROS_ON_PYPI.md).
    msg.data = array.array("d", rows.tobytes())
    return msg


def unpack_block(msg, row_label: str = "sample") -> tuple[tuple[str, ...], np.ndarray]:
    """Channel names and the (N, C) array of a block message (a view when possible).

    ``row_label``: the expected ``layout.dim[0].label`` ("sample" for the streams,
    "order" for ``seal/spectrum``).
    """
    dims = msg.layout.dim
    if len(dims) != 2 or dims[0].label != row_label:
        raise BlockFormatError(f"layout.dim must be [{row_label}, channels]")
    n, c = int(dims[0].size), int(dims[1].size)
    channels = tuple(dims[1].label.split(","))
    if len(channels) != c:
        raise BlockFormatError(f"dim[1] label names {len(channels)} channels, size says {c}")
    data = msg.data
    flat = np.frombuffer(data, dtype=np.float64) if not isinstance(data, np.ndarray) else data
    off = int(msg.layout.data_offset)
    if flat.size < off + n * c:
        raise BlockFormatError(f"data holds {flat.size} values, layout needs {off + n * c}")
    return channels, flat[off:off + n * c].reshape(n, c)


def block_qos():
    """QoS of the block streams: reliable, keep-last ``BLOCK_QOS_DEPTH``, volatile."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=BLOCK_QOS_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
