<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile for one-machine graphs with large images (loaded through
     FASTDDS_DEFAULT_PROFILES_FILE by scripts/env.sh). A lost fragment of a reliable
     sample is otherwise repaired only at the next heartbeat, 3 s later by default; here
     writers send heartbeats every 50 ms and sockets get buffers for several frames. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="oval_participant" is_default_profile="true">
      <rtps>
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
