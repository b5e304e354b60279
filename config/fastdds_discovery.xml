<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile for dftc_ros runs on one machine: announce a new participant
  every 50 ms for its first 1.5 s instead of Fast DDS's 5 x 100 ms followed by 3 s periods,
  so that nodes started together discover each other in well under a second (measured in
  docs/benchmarks.md: dftc_sim start-up 0.7-0.9 s instead of 1-5.4 s).
  dftc_sim and the tests use it through FASTRTPS_DEFAULT_PROFILES_FILE unless you set your own;
  for nodes started by hand:
    export FASTRTPS_DEFAULT_PROFILES_FILE=$PWD/config/fastdds_discovery.xml
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="dftc_fast_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>30</count>
            <period><nanosec>50000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
