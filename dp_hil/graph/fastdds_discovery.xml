<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS participant profile for dp_hil graphs (set by `dp-hil run` unless
  FASTRTPS_DEFAULT_PROFILES_FILE is already set). A participant announces itself 5 times in its
  first 0.5 s by default, then every 3 s; a node process that starts later than that (five
  processes starting on two cores) is often discovered only at the next 3 s announcement.
  Announcing every 0.1 s for the first 3 s brought the graph's discovery from 3.6-3.9 s to
  0.6-0.8 s on the 2-core test machine. Nothing else is changed.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="dp_hil_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>30</count>
              <period><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
