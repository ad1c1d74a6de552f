"""A slow consumer of the monitor's alarm, as its own process (tests/test_alarm_history.py).

Usage: ``python slow_alarm_consumer.py TOPIC DEPTH BLOCK_S BLOCK_AT...``

It subscribes to TOPIC (reliable, transient-local, keep-last DEPTH: ``seal/alarm_changes`` with
the history's depth, or the latched ``seal/contact_alarm`` as a trip logic subscribed before
the history existed) and blocks BLOCK_S seconds inside its callback on the level changes it
sees numbered BLOCK_AT (1 = the first level it sees): a trip logic busy for a moment. Each
message it takes is printed as one JSON line (sequence, stream, level, data time, arrival), each
block as ``{"blocked": [start, end]}`` in ``time.monotonic()`` (one clock for every process on
a machine).
"""

import json
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


class SlowConsumer(Node):
    def __init__(self, topic: str, depth: int, block_s: float, block_at: set[int]) -> None:
        super().__init__("slow_alarm_consumer")
        self.block_s = block_s
        self.block_at = block_at
        self.changes = 0
        self.level: int | None = None
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.create_subscription(DiagnosticStatus, topic, self.on_alarm, qos)

    def on_alarm(self, msg: DiagnosticStatus) -> None:
        values = {kv.key: kv.value for kv in msg.values}
        level = msg.level[0]
        if level != self.level:
            self.changes += 1
            self.level = level
        line = {
            "change": self.changes,
            "sequence": int(values.get("sequence", "0")),
            "stream": values.get("stream_id", ""),
            "level": level,
            "t": float(values.get("data_time_s", "nan")),
            "arrived": time.monotonic(),
        }
        print(json.dumps(line), flush=True)
        if self.changes in self.block_at:  # busy for a moment, inside the callback
            self.block_at.discard(self.changes)
            start = time.monotonic()
            time.sleep(self.block_s)
            print(json.dumps({"blocked": [start, time.monotonic()]}), flush=True)


def main() -> None:
    topic, depth, block_s = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    block_at = {int(a) for a in sys.argv[4:]}
    rclpy.init()
    node = SlowConsumer(topic, depth, block_s, block_at)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
