"""The rig on a ROS 2 install: simulator and monitor, and the recorder with record:=true.

    ros2 launch seal_rig seal_rig.launch.py --show-args      # every argument, its default
    ros2 launch seal_rig seal_rig.launch.py config:=set1_light_contact record:=true bag:=/tmp/run1
    ros2 launch seal_rig seal_rig.launch.py scenario:=heavy_contact namespace:=rig1
    ros2 launch seal_rig seal_rig.launch.py pace:=0 use_sim_time:=true

What each argument gives each node is worked out (and checked, a bad value named before any node
starts) by seal_sim_pkg.app.launch_setup; docs/ros2.md describes them. seal_rig.launch.xml is the
same launch for XML launch files. Without launch, `seal-rig run` does the same job.
"""

from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription
from seal_sim_pkg.app.launch_setup import ARGUMENTS, rig_launch, sigint_through_launch_loop


def _rig(context):
    rig = rig_launch(**{name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS})
    return [LogInfo(msg=note) for note in rig.notes] + [
        Node(
            package="seal_rig",
            executable=node.executable,
            name=node.executable,
            namespace=rig.namespace,
            output="screen",
            parameters=[node.parameters],
            remappings=rig.remappings,
        )
        for node in rig.nodes
    ]


def generate_launch_description():
    # a Ctrl-C or `timeout -s INT` reaches launch through its event loop only: Python's
    # KeyboardInterrupt, raised as well, could leave launch waiting for good after its nodes
    sigint_through_launch_loop()
    return LaunchDescription(
        [
            *(
                DeclareLaunchArgument(name, default_value=default, description=description)
                for name, (default, description) in ARGUMENTS.items()
            ),
            OpaqueFunction(function=_rig),
        ]
    )
