<!-- The rig on a ROS 2 install, for XML launch files: seal_rig.launch.py with the same arguments
     (tests/test_ros2_cli.py holds the two in step).
       ros2 launch seal_rig seal_rig.launch.xml config:=set1_light_contact record:=true bag:=/tmp/run1
     In your own XML launch: <include file="$(find-pkg-share seal_rig)/launch/seal_rig.launch.xml">
     with <arg name="..." value="..."/> for the arguments you set. -->
<launch>
  <arg name="config" default="set2_heavy_contact" description="the seal: a preset name (share/seal_rig/config) or a params file; its '/**' section (the seal's sigma, C0, dam, probes) goes to the monitor too. Ignored with scenario:="/>
  <arg name="monitor_config" default="" description="the monitor's params file (default: share/seal_rig/config/monitor.yaml)"/>
  <arg name="namespace" default="" description="namespace of the rig's nodes and topics (e.g. rig1: /rig1/seal/tilt); /diagnostics and /clock go into it too, so two rigs on one domain stay apart"/>
  <arg name="record" default="false" description="also start the recorder (rosbag2 MCAP bag): true or false"/>
  <arg name="bag" default="seal_rig_bag" description="the bag folder when record:=true (must not exist or be empty)"/>
  <arg name="pace" default="" description="the simulator's real_time_factor: 1 = wall time, 0 = as fast as possible, 4 = four times wall time (default: 1; a scenario's own pace with scenario:=)"/>
  <arg name="use_sim_time" default="false" description="the monitor and the recorder follow the simulator's /clock (true needs pace other than 1: the simulator publishes /clock only then)"/>
  <arg name="paused" default="false" description="start the simulator paused: its stream begins on the seal/pause service (std_srvs/SetBool, data false), e.g. once a test's subscriptions are matched"/>
  <arg name="scenario" default="" description="play a catalogue scenario (name or file, see seal-rig scenario list): its seal, timeline and instrument faults; ground truth on seal/truth. Service calls of its timeline are left out (seal-rig scenario run plays them)"/>
  <include file="$(find-pkg-share seal_rig)/launch/seal_rig.launch.py">
    <arg name="config" value="$(var config)"/>
    <arg name="monitor_config" value="$(var monitor_config)"/>
    <arg name="namespace" value="$(var namespace)"/>
    <arg name="record" value="$(var record)"/>
    <arg name="bag" value="$(var bag)"/>
    <arg name="pace" value="$(var pace)"/>
    <arg name="use_sim_time" value="$(var use_sim_time)"/>
    <arg name="paused" value="$(var paused)"/>
    <arg name="scenario" value="$(var scenario)"/>
  </include>
</launch>
