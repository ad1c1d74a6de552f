"""Writing blocks of the rig's full-rate streams.

The layout: :mod:`seal_sim_pkg.interface.blocks`.
"""

from __future__ import annotations

import array

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ..interface.blocks import BlockFormatError
from ..interface.contract import BLOCK_ROW_LABEL

__all__ = ["pack_block"]


def pack_block(
    channels: tuple[str, ...], rows: np.ndarray, row_label: str = BLOCK_ROW_LABEL
) -> Float64MultiArray:
    """A ``Float64MultiArray`` holding ``rows`` (N x C, row by row) with the block layout."""
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    n, c = rows.shape
    if c != len(channels):
        raise BlockFormatError(f"{c} columns for {len(channels)} channels {channels}")
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=row_label, size=n, stride=n * c),
        MultiArrayDimension(label=",".join(channels), size=c, stride=c),
    ]
    msg.layout.data_offset = 0
    # array.array from bytes takes rclpy's buffer fast path; a numpy array would be copied
    # element by element (measured: docs/performance.md, "Transport").
    msg.data = array.array("d", rows.tobytes())
    return msg
