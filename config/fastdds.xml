<?xml version="1.0" encoding="UTF-8" ?>
<!-- The graph's Fast DDS profile (docs/architecture.md, "Shared memory: a segment with room").
     Loaded through FASTRTPS_DEFAULT_PROFILES_FILE (scripts/env.sh, icub_ros.transport), unless
     the user names a profile of their own. It changes one thing: the shared-memory transport
     gets an 8 MiB segment instead of Fast DDS's 512 KiB. With the LOCALHOST discovery range
     rmw_fastrtps adds its own transports (shared memory, UDP on 127.0.0.1) beside this one;
     this one, registered first, is the shared memory the participant sends through. -->
<dds>
  <profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>icub_shm</transport_id>
        <type>SHM</type>
        <segment_size>8388608</segment_size>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="icub_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>icub_shm</transport_id>
        </userTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
