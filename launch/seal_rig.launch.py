"""The rig on a real ROS 2 install: simulator + monitor (+ optional recorder).

    ros2 launch seal_rig seal_rig.launch.py
    ros2 launch seal_rig seal_rig.launch.py config:=set1_light_contact record:=true bag:=/tmp/run1

`config` names a preset in share/seal_rig/config (or is a path to a params file). Both the
simulator and the monitor read it: its `/**` section holds the seal's sigma and C0, so the monitor
is set for the same seal; the monitor also reads share/seal_rig/config/monitor.yaml. On machines
without `launch`, `seal-rig run` does the same job (docs/interfaces.md).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def _nodes(context):
    share = get_package_share_directory("seal_rig")
    config = LaunchConfiguration("config").perform(context)
    params_file = (
        config if os.path.isfile(config) else os.path.join(share, "config", f"{config}.yaml")
    )
    monitor_file = os.path.join(share, "config", "monitor.yaml")
    nodes = [
        Node(
            package="seal_rig",
            executable="simulator",
            name="simulator",
            output="screen",
            parameters=[params_file, {"wait_for_subscribers": 1}],
        ),
        Node(
            package="seal_rig",
            executable="monitor",
            name="monitor",
            output="screen",
            parameters=[monitor_file, params_file],  # the preset last: the seal's sigma, C0
        ),
    ]
    if LaunchConfiguration("record").perform(context).lower() in ("true", "1", "yes"):
        nodes[0] = Node(
            package="seal_rig",
            executable="simulator",
            name="simulator",
            output="screen",
            parameters=[params_file, {"wait_for_subscribers": 2}],
        )
        nodes.append(
            Node(
                package="seal_rig",
                executable="recorder",
                name="recorder",
                output="screen",
                parameters=[{"bag_path": LaunchConfiguration("bag").perform(context)}],
            )
        )
    return nodes


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "config",
                default_value="set2_heavy_contact",
                description="preset name or params file",
            ),
            DeclareLaunchArgument("record", default_value="false", description="also record a bag"),
            DeclareLaunchArgument(
                "bag", default_value="seal_rig_bag", description="bag folder when record:=true"
            ),
            OpaqueFunction(function=_nodes),
        ]
    )
