<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>seal_rig</name>
  <version>0.1.0</version>
  <description>
    A simulated instrumented mechanical face seal test rig: flexibly mounted stator seal dynamics with
    fluid film and rough-surface contact (Varney and Green), streamed at rig rates, monitored for face
    contact, recorded as rosbag2 bags.
  </description>
  <maintainer email="dev@seal-rig.local">seal_rig developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- rosbags has only a pip key in rosdistro; on Ubuntu 24.04 rosdep's pip installs need
       PIP_BREAK_SYSTEM_PACKAGES=1 (PEP 668): see README, "On a real ROS 2 Jazzy install" -->
  <exec_depend>python3-rosbags-pip</exec_depend>

  <!-- the live view (seal-rig view, ros2 run seal_rig view) and the reports' recording.rrd need
       rerun-sdk (pip install rerun-sdk~=0.47.0); optional: the rig runs without it -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
