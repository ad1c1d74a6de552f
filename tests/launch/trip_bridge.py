"""A protection-system bridge: trips, latched, when the seal monitor reports ERROR.

It subscribes to the monitor's alarm (reliable, transient-local: it gets the monitor's current
state on joining) and publishes the trip on ``trip`` (std_msgs/Bool, latched).
"""

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool

LATCHED = QoSProfile(
    depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


class TripBridge(Node):
    def __init__(self) -> None:
        super().__init__("trip_bridge")
        self.tripped = False
        self.ready = False
        self.level = b""
        self.trip_pub = self.create_publisher(Bool, "trip", LATCHED)
        self.create_subscription(DiagnosticStatus, "seal/contact_alarm", self.on_alarm, LATCHED)

    def on_alarm(self, msg: DiagnosticStatus) -> None:
        if not self.ready:  # the monitor's first status: we are on the rig
            self.ready = True
            print("ready", flush=True)
        values = {kv.key: kv.value for kv in msg.values}
        if msg.level != self.level:  # every level it sees, for the test's log
            self.level = msg.level
            print(f"level {msg.level[0]} at data time {values.get('data_time_s')} s", flush=True)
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
