<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant settings of the test run (test/conftest.py points
  FASTRTPS_DEFAULT_PROFILES_FILE here unless it is set already).

  With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST a participant announces itself to a
  few localhost ports only; a participant that missed another's first announcements
  finds it at the next periodic one, 3 s later by default, and every test starts
  nodes and probes. Here the period is 0.25 s; nothing else differs from the
  defaults (lease duration, reliability and QoS are the node's own).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="manip_dynamics_tests" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>10</count>
            <period><sec>0</sec><nanosec>50000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
