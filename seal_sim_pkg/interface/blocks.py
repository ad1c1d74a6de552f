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

import struct
from typing import Any

import numpy as np

from .contract import BLOCK_ROW_LABEL

__all__ = ["BlockFormatError", "block_from_cdr", "unpack_block"]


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


_U32 = struct.Struct("<I")
_U32X2 = struct.Struct("<II")


def block_from_cdr(raw: bytes | memoryview) -> tuple[tuple[str, ...], np.ndarray] | None:
    """A block straight from its CDR bytes: what ``unpack_block(deserialize_cdr(raw))`` gives.

    For a little-endian ``std_msgs/msg/Float64MultiArray`` in the block layout, read with
    struct and np.frombuffer (8 us a message here, where rosbags' deserialiser and unpack_block
    take 25 us: a third of the cost of reading a bag). Anything else -- big-endian, another
    layout, a message short or long by a byte, a label that is not UTF-8 -- is None, and the
    caller takes rosbags' way (which reads it, or says why it cannot): only messages that way
    reads the same are read here (tests/test_report_streaming.py compares the two on whole bags
    and on damaged messages). The report's reader, its recording and the monitor node's raw
    subscription read blocks this way.
    """
    size = len(raw)
    if size < 8 or bytes(raw[:4]) != b"\x00\x01\x00\x00":
        return None
    body = 4  # CDR alignment counts from here
    pos = 0  # offset from body
    (ndim,) = _U32.unpack_from(raw, body)
    pos = 4
    if ndim != 2:
        return None
    labels = []
    dims = []
    for _ in range(2):
        pos = (pos + 3) & ~3
        if body + pos + 4 > size:
            return None
        (n_str,) = _U32.unpack_from(raw, body + pos)
        end = body + pos + 4 + n_str
        if n_str < 1 or end > size or raw[end - 1] != 0:
            return None
        try:
            labels.append(bytes(raw[body + pos + 4 : end - 1]).decode())
        except UnicodeDecodeError:
            return None
        pos = (pos + 4 + n_str + 3) & ~3
        if body + pos + 8 > size:
            return None
        dims.append(_U32X2.unpack_from(raw, body + pos))
        pos += 8
    if body + pos + 8 > size:
        return None
    (offset,) = _U32.unpack_from(raw, body + pos)
    (count,) = _U32.unpack_from(raw, body + pos + 4)
    if count == 0:  # an empty block: rosbags' way (whatever its alignment of no data)
        return None
    pos = (pos + 8 + 7) & ~7
    end = body + pos + 8 * count
    if end > size or end + 3 < size:
        return None
    if labels[0] != BLOCK_ROW_LABEL:
        return None
    n, c = dims[0][0], dims[1][0]
    channels = tuple(labels[1].split(","))
    if len(channels) != c or count < offset + n * c:
        return None
    flat = np.frombuffer(raw, dtype=np.float64, count=count, offset=body + pos)
    return channels, flat[offset : offset + n * c].reshape(n, c)
