<?xml version="1.0" encoding="UTF-8"?>
<!--
  deltanav's default Fast DDS profile: every DDS socket of a node on 127.0.0.1 (or a multicast group joined on
  loopback only), shared memory between processes of the same machine. ./deltanav uses it when neither
  FASTRTPS_DEFAULT_PROFILES_FILE nor ROS_AUTOMATIC_DISCOVERY_RANGE is set. To spread nodes over several machines,
  set ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (then this profile is not used) or give your own profile.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>deltanav_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>deltanav_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="deltanav_loopback_only" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>deltanav_shm</transport_id>
          <transport_id>deltanav_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
