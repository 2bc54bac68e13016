<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS defaults for every Hawk-eye process (hawkeye_common.dds points FASTRTPS_DEFAULT_PROFILES_FILE at this
     file, or at its twin for discovery beyond the host, unless the user set their own file).
     This one is for discovery ranges beyond the host: UDP on every interface, as Fast DDS's own default.
     - Shared memory with segments that hold a camera frame: Fast DDS's default 512 KB segment is smaller than one
       512x512 rgb8 image (786 KB), so every frame went over UDP in 64 KB fragments (9 ms image to detector in
       lockstep; 0.8 ms with these, docs/experiments/realtime.md).
     - A reliable writer learns that its last sample arrived, or that it must be sent again, only at its next
       heartbeat: Fast DDS's default period of 3 s made every node's final report wait 3 s for its
       acknowledgement, and a sample lost right after discovery arrive seconds late. 100 ms costs a few hundred
       small loopback packets per second for the whole graph. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>hawkeye_shm</transport_id>
      <type>SHM</type>
      <segment_size>16777216</segment_size>
      <maxMessageSize>4194304</maxMessageSize>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>hawkeye_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="hawkeye_default_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>hawkeye_shm</transport_id>
        <transport_id>hawkeye_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <data_writer profile_name="hawkeye_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
