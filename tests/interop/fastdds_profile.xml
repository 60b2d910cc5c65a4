<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of the interop tests (FASTDDS_DEFAULT_PROFILES_FILE, set by
     tests/interop/conftest.py), after ../shared/ros2-python-interop.md:
     - a 0.2 s heartbeat instead of 3 s, so a RustDDS reader matched before an rclpy
       writer has published gets the first samples at once, not ~3 s late;
     - 4 MiB socket buffers, so messages of a few hundred kB (the largest hcas message,
       /viz, is about 134 kB on the paper scenario) are not lost;
     - participant id 120, so rclpy's ports (7400 + 250·domain + 10 + 2·id …) are never
       among those the 27 RustDDS participants of a launch take (ids from 0 up). -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="hcas_interop_participant" is_default_profile="true">
      <rtps>
        <participantID>120</participantID>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
      </rtps>
    </participant>
    <data_writer profile_name="hcas_interop_writer" is_default_profile="true">
      <times>
        <heartbeat_period>
          <sec>0</sec>
          <nanosec>200000000</nanosec>
        </heartbeat_period>
      </times>
    </data_writer>
  </profiles>
</dds>
