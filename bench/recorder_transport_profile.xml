<?xml version="1.0" encoding="UTF-8" ?>
<!--
  A Fast DDS (rmw_fastrtps_cpp) transport profile measured by bench/recorder_stall_bench.py
  for the recorder and not kept: the built-in transports (shared memory + UDPv4) with a larger
  shared-memory listening port and a longer health check. Fast DDS 2.14 defaults in brackets.

  * port_queue_capacity: messages a port holds while its receive thread does not run [512,
    1.8 s of the ~280 messages/s a flight sends the recorder]: 8192.
  * healthy_check_timeout_ms: T. Every process that has the port open checks its listeners
    about every T; a listener that did not wait again since the last check is taken for dead,
    the port is marked failed and every message queued in it is dropped [1000 ms]. The cost:
    a process that opens the port may wait up to T/3 for the listener's next wake-up.

  Measured (README "Reliability"): a recorder stopped 2.5 s lost the whole stall about as
  often with this profile as with the defaults, so the recorder runs with the defaults.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>debris_recorder_shm</transport_id>
        <type>SHM</type>
        <port_queue_capacity>8192</port_queue_capacity>
        <healthy_check_timeout_ms>3000</healthy_check_timeout_ms>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>debris_recorder_udpv4</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="debris_recorder" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>debris_recorder_shm</transport_id>
          <transport_id>debris_recorder_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
