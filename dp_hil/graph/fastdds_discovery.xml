<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS participant profile for dp_hil graphs (set by `dp-hil run` unless
  FASTRTPS_DEFAULT_PROFILES_FILE is already set). A participant announces itself 5 times in its
  first 0.5 s by default, then every 3 s; a node process that starts later than that (five
  processes starting on two cores) is often discovered only at the next 3 s announcement.
  Announcing every 0.1 s for the first 3 s brought the graph's discovery from 3.6-3.9 s to
  0.6-0.8 s on the 2-core test machine.
  A participant that dies without saying goodbye (kill -9) stays in everyone's discovery for its
  lease: 20 s by default, measured 19.9 s here; with a 4 s lease and an announcement every
  0.5 s it is gone in about 4 s. The one-source rule (dp_hil.ros.sources) does not wait for
  that: the chain's writers assert liveliness with a 0.5 s lease (dp_hil.ros.qos), a killed
  one is dead to its readers within ~1 s, and a respawned node beside it is trusted then.
  A process stalled longer than the lease (SIGSTOP) is dropped and rediscovered when it goes on.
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
            <leaseDuration><sec>4</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
