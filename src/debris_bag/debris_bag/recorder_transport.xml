<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS (rmw_fastrtps_cpp) transport profile of the recorder's participant: the built-in
  transports (shared memory + UDPv4) with a shared-memory listening port that survives a stalled
  recorder. Loaded by debris_bag.transport only when the environment names no profile of its
  own. Fast DDS 2.14 defaults in brackets.

  * port_queue_capacity: messages the recorder's port holds while its receive thread does not
    run [512, 1.8 s of the ~280 messages/s a flight sends the recorder]: 8192, about 29 s.
  * healthy_check_timeout_ms: T. Every process that has the port open checks its listeners
    about every T; a listener that did not wait again since the last check is taken for dead,
    the port is marked failed and every message queued in it is dropped [1000 ms: a recorder
    whose threads did not run for ~2 s lost all its best-effort samples of that time]. Meant to
    keep a stall shorter than T from failing the port (make bench-stall measured 3 of 8
    trials losing a 2.5 s stall against 5 of 8 with the defaults: something else drops it too). The cost: a process that opens the port (a node that
    starts or restarts) may wait up to T/3 for the listener's next wake-up. 3000 ms: a stall up
    to 3 s, as long as a sender's default 512 KB segment holds its traffic anyway (about 2.9 s
    of the flight-computer stand-in's), and at most 1 s for a node starting.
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
