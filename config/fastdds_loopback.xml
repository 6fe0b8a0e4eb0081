<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the project: every participant uses shared memory and
  UDPv4 on the loopback interface only, so no DDS packet leaves the machine.
  scripts/env.sh points FASTDDS_DEFAULT_PROFILES_FILE here unless the user
  set it; ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST is set as well.  With that
  range rmw_fastrtps (9.3) replaces the profile's transports by its own
  localhost pair, shared memory and UDPv4 (checked: a participant of a
  UDP-only copy of this profile still maps its shared-memory ports); the
  profile is what keeps DDS on loopback when a user picks another range.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hga_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaces>
          <allowlist>
            <interface name="127.0.0.1"/>
          </allowlist>
        </interfaces>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>hga_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hga_loopback_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>hga_shm</transport_id>
          <transport_id>hga_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
