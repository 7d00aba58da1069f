"""The thruster command datagram of a DP computer that does not speak ROS (ROS-free; documented
in docs/hil_interfaces.md). One UDP datagram, one command, as an NMEA 0183 proprietary sentence:

    $PDPHT,<seq>,<name>,<thrust_N>,<angle_deg>,<name>,<thrust_N>,<angle_deg>,...*hh<CR><LF>

- seq: the sender's command counter, an integer 0 .. 2^32 - 1 that increases by any step from
  one command to the next (a datagram whose seq is not above the last one taken is stale: a
  duplicate or overtaken on the way); a silence of `restart_s` starts a new count (a restarted
  DP computer).
- every thruster of the vessel exactly once, in any order: its name as the vessel's
  configuration names it, its thrust [N] (signed; the plant saturates it), its angle [deg] (the
  direction of the thrust in the body frame, as thrust/command's position has it) or an empty
  field for a thruster that does not turn. Either every thruster has an angle or none has.
- hh: the NMEA checksum (XOR of everything between '$' and '*'), two hex digits.
Decoding refuses anything else with a ValueError naming what is wrong.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from dp_common.nmea0183 import fields_of, sentence

ADDRESS = "PDPHT"  # P: proprietary, DPH: dp_hil, T: thrust
MAX_SEQ = 2**32 - 1


@dataclass(frozen=True)
class Command:
    seq: int
    thrust: tuple[float, ...]  # [N], ordered like the vessel's thrusters
    angles: tuple[float, ...] | None  # [rad], None: no thruster turns


def encode(
    seq: int, names: Sequence[str], thrust: Sequence[float], angles: Sequence[float] | None = None
) -> str:
    """The datagram of one command (angles [rad], None: fixed thrusters)."""
    if not 0 <= seq <= MAX_SEQ:
        raise ValueError(f"seq must be 0..{MAX_SEQ}, got {seq}")
    fields = [str(seq)]
    for i, name in enumerate(names):
        angle = "" if angles is None else repr(math.degrees(angles[i]))
        fields += [name, repr(float(thrust[i])), angle]  # repr: the float back bit for bit
    return sentence("P", ADDRESS[1:], fields)


def decode(text: str, names: Sequence[str]) -> Command:
    """The command a datagram carries for a vessel with these thrusters; ValueError naming what
    is wrong (framing, checksum, address, seq, a thruster missing, twice or unknown, a value that
    is no finite number, angles for some thrusters only)."""
    fields = fields_of(text)
    if fields[0] != ADDRESS:
        raise ValueError(f"not a {ADDRESS} command: {fields[0]!r}")
    if len(fields) < 2 or not fields[1].isdigit() or int(fields[1]) > MAX_SEQ:
        raise ValueError(f"seq must be an integer 0..{MAX_SEQ}, got {fields[1:2]}")
    triples = fields[2:]
    if len(triples) % 3:
        raise ValueError(f"expected name,thrust,angle per thruster; {len(triples)} fields")
    given: dict[str, tuple[float, float | None]] = {}
    for i in range(0, len(triples), 3):
        name, thrust, angle = triples[i : i + 3]
        if name in given:
            raise ValueError(f"thruster {name!r} twice")
        if name not in names:
            raise ValueError(f"unknown thruster {name!r}; the vessel has {list(names)}")
        given[name] = (_finite(thrust, f"{name} thrust"), _angle(angle, f"{name} angle"))
    missing = [n for n in names if n not in given]
    if missing:
        raise ValueError(f"no command for {missing}")
    with_angle = [given[n][1] is not None for n in names]
    if any(with_angle) and not all(with_angle):
        raise ValueError("either every thruster has an angle or none has")
    angles = tuple(math.radians(given[n][1] or 0.0) for n in names) if all(with_angle) else None
    return Command(int(fields[1]), tuple(given[n][0] for n in names), angles)


def _angle(text: str, what: str) -> float | None:
    return None if text == "" else _finite(text, what)


def _finite(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{what}: {text!r} is no number") from None
    if not math.isfinite(value):
        raise ValueError(f"{what}: {text!r} is not finite")
    return value
