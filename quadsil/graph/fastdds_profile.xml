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

  Writers send a heartbeat every 0.1 s instead of every 3 s: a reliable reader asks for
  what it missed only when a heartbeat arrives, and a lockstep writer keeps only its last
  1000 samples (KEEP_LAST 1000, about 0.5-1 s of stepping). With 3 s, a sample lost on
  the way (seen with 3 runs at once on 2 cores: steps 72-77 of /clock and
  /quad/rotor_speeds never reached the recorder) was gone from the writer before the
  reader could ask for it, and the run ended "incomplete".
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
  <data_writer profile_name="quadsil_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
