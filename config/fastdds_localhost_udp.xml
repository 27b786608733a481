<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS on one machine without its shared-memory transport: UDP on the loopback interface
  only, discovery by unicast to the local ports as ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  does it.  Use it with the automatic discovery range left to this file:

    export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
    export FASTDDS_DEFAULT_PROFILES_FILE=<this file>     # Kilted
    export FASTRTPS_DEFAULT_PROFILES_FILE=<this file>    # Jazzy

  With the shared-memory transport that LOCALHOST adds, Fast DDS sometimes holds every
  message from a node for 0.3 s at its participant's first periodic announcement (the
  section "A known pause" in docs/nodes.md); over UDP alone it does not.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="udp_loopback" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>udp_loopback</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList><locator/></metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
