"""A recorded rig run as the offline tools see it: rosbag2 bags read with ``rosbags`` (no ROS)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_typestore

from seal_sim_pkg.interface.bags import open_bag
from seal_sim_pkg.interface.blocks import BlockFormatError, unpack_block
from seal_sim_pkg.interface.contract import (
    BLOCK_KIND,
    TOPIC_ALARM,
    TOPIC_DIAGNOSTICS,
    TOPIC_TRUTH,
    absolute,
)

from .analyser import block_problem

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
    #: damaged splits that could not be read, with the recording time they covered
    damaged: list[str] = field(default_factory=list)
    #: messages in the readable splits that did not deserialise or unpack
    undecodable: int = 0
    #: the recorded ground truth (seal/truth), one mapping of its values per block
    truth: list[dict[str, str]] = field(default_factory=list)

    def series(self, kind: str) -> tuple[tuple[str, ...], np.ndarray]:
        """Channels and all rows of one stream kind ("tilt", "film", "contact"), concatenated.

        Only the blocks the analyser can use, in the layout of the first of them.
        """
        parts = [
            (ch, a) for ch, a in self.blocks.get(kind, []) if block_problem(kind, ch, a) is None
        ]
        if not parts:
            return (), np.empty((0, 0))
        channels = parts[0][0]
        return channels, np.concatenate([a for ch, a in parts if ch == channels])


def read_bag(path: str | Path) -> BagRun:
    """Read a rig bag with the Jazzy type store; a damaged bag is salvaged split by split.

    Raises :class:`~seal_sim_pkg.interface.bags.BagError` when nothing can be read.
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    run = BagRun()
    alarm_topic = absolute(TOPIC_ALARM)
    truth_topic = absolute(TOPIC_TRUTH)
    with open_bag(path) as bag:
        run.storage, run.version = bag.storage, bag.version
        run.damaged = [d.describe() for d in bag.damaged]
        for topic, info in bag.topics.items():
            run.topics[topic] = {
                "msgtype": info.msgtype,
                "count": info.count,
                "qos": info.qos,
                "msgdef": info.msgdef,
                "rihs01": info.digest,
            }
        wanted = [*BAG_BLOCK_TOPICS, alarm_topic, truth_topic, TOPIC_DIAGNOSTICS]
        for topic, msgtype, ts, raw in bag.messages(wanted):
            try:
                msg: Any = store.deserialize_cdr(raw, msgtype)
            except Exception:  # a message that does not deserialise is skipped
                run.undecodable += 1
                continue
            if topic in BAG_BLOCK_TOPICS:
                kind = BAG_BLOCK_TOPICS[topic]
                try:
                    channels, rows = unpack_block(msg)
                except BlockFormatError:
                    run.undecodable += 1
                    continue
                run.blocks.setdefault(kind, []).append((channels, np.array(rows)))
                run.order.append((kind, len(run.blocks[kind]) - 1))
            elif topic == truth_topic:
                run.truth.append({kv.key: kv.value for kv in msg.values})
            elif topic == alarm_topic:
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
