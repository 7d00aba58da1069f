"""Two hosts on one machine: the vessel and the control computer in their own network namespaces,
joined by a veth pair (`dp-hil run --split netns`).

    [vessel netns]  plant ── veth 10.231.<n>.1/30 ══ 10.231.<n>.2/30 veth ── [control netns]
                                                          observer, controller, allocator,
                                                          recorder, the launcher's own node

Each side gets a Fast DDS profile (`split_profile`) without the shared-memory transport (or the
two sides would talk through /dev/shm, not the link), with UDPv4 on its veth address only and
unicast discovery to a fixed list of peers: the other side's address and its own (its own
processes find each other through it); no multicast. The nodes run with
ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT so that the profile rules: nothing can leave the
two namespaces, which have no other interface.

Needs root (CAP_NET_ADMIN and CAP_SYS_ADMIN for setns); `unavailable()` says why not. The
namespaces are deleted when the context ends, also after an error or an interrupt, and the
launcher's thread is returned to its own namespace.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from dp_hil.graph.link import LinkSpec
from dp_hil.ros.roster import Host

SIDES = tuple(str(h) for h in Host)  # the roster's hosts: the plant on the vessel side
# Participants per side the unicast discovery looks for (the well-known ports of participant
# ids 0..N-1 on each address): the control side has up to seven (four nodes, recorder,
# launcher, a respawned node) and rclpy's lifecycle manager; room to spare.
MAX_PARTICIPANTS = 16
HEARTBEAT_NS = 50_000_000  # reliable writers' heartbeat on the link: repairs within ~50 ms


class SplitError(RuntimeError):
    """The namespaces could not be made; the message says what failed."""


@dataclass(frozen=True)
class Side:
    name: str  # vessel | control
    netns: str  # the namespace's name (`ip netns list`)
    device: str  # its end of the veth pair
    address: str  # its veth address
    peer: str  # the other side's
    profile: Path  # its Fast DDS profile

    def link_counters(self) -> dict[str, int]:
        """Bytes and packets sent and received on this side's veth (what crossed the link)."""
        proc = subprocess.run(
            ["ip", "-n", self.netns, "-s", "-j", "link", "show", "dev", self.device],
            capture_output=True,
            text=True,
        )
        if proc.returncode != 0:
            raise SplitError(f"link counters of {self.device}: {proc.stderr.strip()}")
        stats = json.loads(proc.stdout)[0]["stats64"]
        return {
            "tx_bytes": int(stats["tx"]["bytes"]),
            "tx_packets": int(stats["tx"]["packets"]),
            "rx_bytes": int(stats["rx"]["bytes"]),
            "rx_packets": int(stats["rx"]["packets"]),
        }


def unavailable() -> str:
    """Why --split netns cannot run here ("" if it can)."""
    if os.geteuid() != 0:
        return "needs root (network namespaces, veth and setns need CAP_NET_ADMIN/CAP_SYS_ADMIN)"
    if shutil.which("ip") is None:
        return "needs iproute2's `ip` on PATH"
    return ""


def _ip(*args: str) -> None:
    proc = subprocess.run(["ip", *args], capture_output=True, text=True)
    if proc.returncode != 0:
        raise SplitError(f"`ip {' '.join(args)}` failed: {proc.stderr.strip()}")


def split_profile(address: str, peer: str, lease_s: int = 4) -> str:
    """The Fast DDS profile of one side: UDPv4 on its address only, unicast discovery to
    itself and its peer, no shared memory, no multicast."""
    peers = "\n".join(
        f"            <locator><udpv4><address>{a}</address></udpv4></locator>"
        for a in (peer, address)
    )
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- dp_hil --split netns: one side's participant profile (dp_hil/graph/netns.py) -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>dp_hil_link</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>{MAX_PARTICIPANTS}</maxInitialPeersRange>
        <interfaceWhiteList><address>{address}</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <!-- a reliable sample lost on the link is repaired after the writer's next heartbeat
         (3 s by default): every 50 ms here, and readers answer at once -->
    <data_writer profile_name="dp_hil_split_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>{HEARTBEAT_NS}</nanosec></heartbeatPeriod>
        <nackResponseDelay><sec>0</sec><nanosec>0</nanosec></nackResponseDelay>
      </times>
    </data_writer>
    <data_reader profile_name="dp_hil_split_reader" is_default_profile="true">
      <times>
        <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
      </times>
    </data_reader>
    <participant profile_name="dp_hil_split" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>dp_hil_link</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>30</count>
              <period><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
            <leaseDuration><sec>{lease_s}</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>{address}</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
{peers}
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>{address}</address></udpv4></locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


@contextmanager
def two_hosts(
    out_dir: Path, tag: str | None = None, link: LinkSpec | None = None
) -> Iterator[dict[str, Side]]:
    """Create the vessel and control namespaces joined by a veth pair (the subnet and names
    from tag, default this process's id), write each side's profile into out_dir, and delete
    both namespaces at the end. link: join them instead through TUN devices and the user-space
    wire of dp_hil.graph.link with that delay, jitter and loss; its counters are written to
    out_dir/link.json at the end."""
    why = unavailable()
    if why:
        raise SplitError(f"--split netns {why}")
    tag = tag or str(os.getpid())
    octet = int(tag) % 250 + 1 if tag.isdigit() else sum(tag.encode()) % 250 + 1
    names = {side: f"dph_{side[0]}{tag}" for side in SIDES}
    addresses = {"vessel": f"10.231.{octet}.1", "control": f"10.231.{octet}.2"}
    veth = {side: f"dph{side[0]}{tag}"[:15] for side in SIDES}
    made: list[str] = []
    wire: subprocess.Popen[str] | None = None
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        for side in SIDES:
            _ip("netns", "add", names[side])
            made.append(names[side])
        if link is None:
            _ip("link", "add", veth["vessel"], "type", "veth", "peer", "name", veth["control"])
        for side in SIDES:
            ns, dev = names[side], veth[side]
            other = SIDES[1 - SIDES.index(side)]
            if link is None:
                _ip("link", "set", dev, "netns", ns)
                _ip("-n", ns, "addr", "add", f"{addresses[side]}/30", "dev", dev)
            else:  # a point-to-point TUN device; the wire process carries its packets
                _ip("-n", ns, "tuntap", "add", "dev", dev, "mode", "tun")
                _ip("-n", ns, "addr", "add", addresses[side], "peer", addresses[other], "dev", dev)
            _ip("-n", ns, "link", "set", "lo", "up")
        if link is not None:
            wire = _start_wire(names, veth, out_dir / "link.json", link)
        for side in SIDES:
            _ip("-n", names[side], "link", "set", veth[side], "up")
        sides = {}
        for side in SIDES:
            other = SIDES[1 - SIDES.index(side)]
            profile = out_dir / f"fastdds_{side}.xml"
            profile.write_text(split_profile(addresses[side], addresses[other]))
            sides[side] = Side(
                side, names[side], veth[side], addresses[side], addresses[other], profile
            )
        yield sides
    finally:
        if wire is not None:
            wire.terminate()
            try:
                wire.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                wire.kill()
                wire.wait()
        for ns in made:  # the veth pair (or the TUN devices) go with them
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        if link is None:  # a veth pair left in this namespace by a failure half-way
            subprocess.run(["ip", "link", "del", veth["vessel"]], capture_output=True)


def _start_wire(
    names: dict[str, str], devices: dict[str, str], stats: Path, link: LinkSpec
) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "dp_hil.graph.link", names["vessel"], devices["vessel"]]
    cmd += [names["control"], devices["control"], str(stats), link.argument()]
    wire = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert wire.stdout is not None
    line = wire.stdout.readline()
    if line.strip() != "ready":
        wire.kill()
        _, err = wire.communicate()
        raise SplitError(f"the link emulator did not start: {err.strip()[-500:] or line}")
    return wire


