<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant defaults for seal_rig's own runs (seal-rig run, scenario run, the test
  harness): set as FASTRTPS_DEFAULT_PROFILES_FILE unless that is set already (docs/ros2.md,
  "Discovery"). Only the periodic participant announcement changes, 3 s -> 0.25 s: a participant
  that joins a running rig (the simulator after its consumers) was often matched only at the
  others' next announcement, 1-4 s later; now within about 0.3 s. Localhost traffic of a few
  hundred bytes per participant per announcement; the lease (20 s) stays Fast DDS's default.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="seal_rig_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>250000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
