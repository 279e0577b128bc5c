<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for camera images across processes on one host (docs/line_detector.md).

  The default shared-memory segment (512 kB) is smaller than one 640x480 rgb8/bgr8 frame
  (921.6 kB): such frames then go over UDP fragments, where best-effort QoS loses most of them
  and reliable QoS adds ~15 ms of repair traffic. An 8 MB segment holds several frames, so both
  QoS settings deliver every frame through shared memory (~3.6 ms measured).

  Use:  export FASTRTPS_DEFAULT_PROFILES_FILE=$(ros2 pkg prefix visionpf_ros)/share/visionpf_ros/config/fastdds_shm.xml
  (or the source tree's config/fastdds_shm.xml) in every process of the system.
  UDPv4 stays enabled for discovery and for processes on other hosts.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>visionpf_shm</transport_id>
        <type>SHM</type>
        <!-- bytes: room for several 921.6 kB colour frames plus the smaller messages -->
        <segment_size>8388608</segment_size>
        <!-- a whole frame in one shared-memory message, no fragmentation -->
        <maxMessageSize>4194304</maxMessageSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>visionpf_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="visionpf_large_shm" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>visionpf_shm</transport_id>
          <transport_id>visionpf_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
