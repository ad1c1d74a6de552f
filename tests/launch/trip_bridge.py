"""A protection-system bridge: trips, latched, when the seal monitor reports ERROR.

It subscribes to the monitor's alarm history, ``seal/alarm_changes``: every level change, in
order, numbered (reliable, transient-local, keep-last 1000: however busy this node is for a
moment, it gets each change, and on joining the changes so far). A gap in the numbers would be
a change it never got: it says so. It publishes the trip on ``trip`` (std_msgs/Bool, latched).
"""

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool

HISTORY = QoSProfile(
    depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


class TripBridge(Node):
    def __init__(self) -> None:
        super().__init__("trip_bridge")
        self.tripped = False
        self.ready = False
        self.stream = None  # the monitor's life (a restarted monitor numbers from 1 again)
        self.last = 0  # the last change number taken
        self.trip_pub = self.create_publisher(Bool, "trip", LATCHED)
        self.create_subscription(DiagnosticStatus, "seal/alarm_changes", self.on_change, HISTORY)

    def on_change(self, msg: DiagnosticStatus) -> None:
        values = {kv.key: kv.value for kv in msg.values}
        if not self.ready:  # the monitor's first change (its state at start): we are on the rig
            self.ready = True
            print("ready", flush=True)
        seq = int(values["sequence"])
        if values["stream_id"] != self.stream:
            self.stream, self.last = values["stream_id"], 0
        if seq != self.last + 1:
            print(f"GAP: changes {self.last + 1}..{seq - 1} never arrived", flush=True)
        self.last = seq
        print(f"level {msg.level[0]} at data time {values['data_time_s']} s", flush=True)
        if msg.level == DiagnosticStatus.ERROR and not self.tripped:
            self.tripped = True
            self.trip_pub.publish(Bool(data=True))
            print(f"TRIP at data time {values['data_time_s']} s: {msg.message}", flush=True)


def main() -> None:
    rclpy.init()
    node = TripBridge()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
