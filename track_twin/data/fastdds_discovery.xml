<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant defaults for the twin's processes (loaded through
  FASTRTPS_DEFAULT_PROFILES_FILE, which track_twin.ros_env sets when the user has not set it).

  Only the participant announcements change; rmw_fastrtps applies ROS_AUTOMATIC_DISCOVERY_RANGE
  (LOCALHOST: no multicast, 127.0.0.1 as the only peer) on top of this profile, so isolation is
  unchanged.  Fast DDS's defaults are 5 announcements 100 ms apart, then one every 3 s: when the
  graph's six participants start together on a busy machine, one that is not listening yet during
  another's first 0.5 s finds it only at the next 3 s announcement, which made the graph connect
  in ~4.3 s instead of ~2 s (docs/ros.md).  Announcing for the first 2 s and then every second
  closes that gap for the price of a few more small UDP datagrams on the loopback interface.

  Reliable writers send a heartbeat every 100 ms instead of every 3 s: a sample lost on a busy
  machine is repaired within 0.1 s, and Publisher.wait_for_all_acked (the player's end of
  playback) returns within 0.1 s of the last acknowledgement instead of up to 3 s later.  The
  ROS QoS of each publisher (reliability, durability, history, depth) is still set by rmw on top.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="track_twin_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>20</count>
            <period><sec>0</sec><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="track_twin_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
