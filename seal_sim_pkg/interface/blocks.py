"""Reading the block format of the rig's full-rate streams (docs/interfaces.md); no ROS needed.

One message per sample cannot reach rig rates in Python (~200 us per message in a
subscriber), so full-rate data travels in blocks: a ``std_msgs/msg/Float64MultiArray``
whose ``layout.dim[0]`` is {label "sample", size N, stride N*C} and ``layout.dim[1]``
is {label: the comma-separated channel names, size C, stride C}; data row by row,
the first channel ``t`` being each sample's time (s). Writing blocks needs the message
class: :func:`seal_sim_pkg.ros.blocks.pack_block`.

:func:`unpack_block` is duck-typed: it reads messages from rclpy subscriptions and
messages deserialised from bags by ``rosbags`` alike.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .contract import BLOCK_ROW_LABEL

__all__ = ["BlockFormatError", "unpack_block"]


class BlockFormatError(ValueError):
    """A message that does not follow the block layout."""


def unpack_block(msg: Any, row_label: str = BLOCK_ROW_LABEL) -> tuple[tuple[str, ...], np.ndarray]:
    """Channel names and the (N, C) array of a block message (a view when possible).

    ``row_label``: the expected ``layout.dim[0].label`` ("sample" for the streams,
    "order" for the spectrum).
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
    return channels, flat[off : off + n * c].reshape(n, c)
