<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant defaults for every process of a run (quadsil/processes.py sets
  FASTRTPS_DEFAULT_PROFILES_FILE to this file unless you set your own).

  Why: with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, discovery is unicast to the first
  few participant ports on 127.0.0.1. A run has five participants that start within a
  fraction of a second, and about half the runs here lost an announcement and waited
  for the next periodic one, 3 s later (start-up 4 s instead of 1 s). Announcing for
  longer at start and every 0.5 s afterwards removes those stalls; the extra traffic is
  a few small datagrams per second on loopback.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="quadsil_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>20</count>
            <period><nanosec>50000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
