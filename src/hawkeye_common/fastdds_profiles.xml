<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS defaults for every Hawk-eye process (hawkeye_common.dds points FASTRTPS_DEFAULT_PROFILES_FILE here
     unless the user set their own file). A reliable writer learns that its last sample arrived, or that it must be
     sent again, only at its next heartbeat: Fast DDS's default period of 3 s made every node's final report wait
     3 s for its acknowledgement, and a sample lost right after discovery arrive seconds late. 100 ms costs a few
     hundred small loopback packets per second for the whole graph. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="hawkeye_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
