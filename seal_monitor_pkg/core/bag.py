"""A recorded rig run as the offline tools see it: rosbag2 bags read with ``rosbags`` (no ROS)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rosbags.interfaces import ConnectionExtRosbag2
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from seal_sim_pkg.interface.blocks import unpack_block
from seal_sim_pkg.interface.contract import BLOCK_KIND, TOPIC_ALARM, TOPIC_DIAGNOSTICS, absolute

__all__ = ["BAG_BLOCK_TOPICS", "BagRun", "read_bag"]

#: absolute block topic in a bag -> the monitor core's name for it
BAG_BLOCK_TOPICS = {absolute(topic): kind for topic, kind in BLOCK_KIND.items()}


@dataclass
class BagRun:
    """What a bag holds, in data time."""

    blocks: dict[str, list[tuple[tuple[str, ...], np.ndarray]]] = field(default_factory=dict)
    order: list[tuple[str, int]] = field(default_factory=list)  # (kind, index) in recorded order
    alarms: list[dict[str, Any]] = field(default_factory=list)  # recorded /seal/contact_alarm
    diagnostics: list[dict[str, Any]] = field(default_factory=list)
    topics: dict[str, dict[str, Any]] = field(default_factory=dict)  # name -> {msgtype, count, qos}
    storage: str = ""
    version: int = 0

    def series(self, kind: str) -> tuple[tuple[str, ...], np.ndarray]:
        """Channels and all rows of one stream kind ("tilt", "film", "contact"), concatenated."""
        parts = self.blocks.get(kind, [])
        if not parts:
            return (), np.empty((0, 0))
        return parts[0][0], np.concatenate([a for _, a in parts])


def read_bag(path: str | Path) -> BagRun:
    """Read a rig bag (any rosbag2 storage) with the Jazzy type store."""
    store = get_typestore(Stores.ROS2_JAZZY)
    run = BagRun()
    info = yaml.safe_load((Path(path) / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    run.storage = info["storage_identifier"]
    run.version = int(info["version"])
    with Reader(Path(path)) as reader:
        for c in reader.connections:
            run.topics[c.topic] = {
                "msgtype": c.msgtype,
                "count": c.msgcount,
                "qos": (
                    c.ext.offered_qos_profiles if isinstance(c.ext, ConnectionExtRosbag2) else []
                ),
                "msgdef": c.msgdef.data,
                "rihs01": c.digest,
            }
        alarm_topic = absolute(TOPIC_ALARM)
        wanted = [
            c
            for c in reader.connections
            if c.topic in BAG_BLOCK_TOPICS or c.topic in (alarm_topic, TOPIC_DIAGNOSTICS)
        ]
        for conn, ts, raw in reader.messages(connections=wanted):
            msg: Any = store.deserialize_cdr(raw, conn.msgtype)
            if conn.topic in BAG_BLOCK_TOPICS:
                kind = BAG_BLOCK_TOPICS[conn.topic]
                channels, rows = unpack_block(msg)
                run.blocks.setdefault(kind, []).append((channels, np.array(rows)))
                run.order.append((kind, len(run.blocks[kind]) - 1))
            elif conn.topic == alarm_topic:
                run.alarms.append(
                    {
                        "stamp_ns": ts,
                        "level": int(msg.level),
                        "message": msg.message,
                        "values": {kv.key: kv.value for kv in msg.values},
                    }
                )
            else:
                for st in msg.status:
                    run.diagnostics.append(
                        {
                            "stamp_ns": ts,
                            "name": st.name,
                            "hardware_id": st.hardware_id,
                            "level": int(st.level),
                            "message": st.message,
                            "values": {kv.key: kv.value for kv in st.values},
                        }
                    )
    return run
