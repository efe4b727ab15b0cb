<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile for a graph on one machine with large images (exported by
     scripts/env.sh and the mission as FASTRTPS_DEFAULT_PROFILES_FILE; for a graph across
     machines use fastdds_subnet.xml, the same profile without the loopback-only UDP).

     Shared memory carries the samples between processes. Fast DDS's default segment
     (512 KiB per participant) does not hold one frame of three 320x240 images (~850 KB):
     a sample that finds no room is lost and repaired at the next heartbeat, which made
     about one step in three 50 ms slower (benchmarks/bench_system.py). A 16 MiB segment
     holds several 640x480 frames; tmpfs pages are taken only as they are written.
     UDP, for discovery and whatever cannot go through shared memory, listens and sends on
     the loopback only. Writers heartbeat every 50 ms (default 3 s) so that a sample that is
     still lost is repaired quickly; sockets get buffers for several frames. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>oval_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>oval_udp_loopback</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="oval_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>oval_shm</transport_id>
          <transport_id>oval_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
      </rtps>
    </participant>
    <data_writer profile_name="oval_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
      <qos>
        <publishMode>
          <kind>ASYNCHRONOUS</kind>
        </publishMode>
      </qos>
    </data_writer>
  </profiles>
</dds>
