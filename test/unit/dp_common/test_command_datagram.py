"""The thruster command datagram (dp_common/command_datagram.py): what is encoded decodes to the
same command for any order of the thrusters, and anything else is refused naming what is wrong."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from dp_common.command_datagram import decode, encode
from dp_common.nmea0183 import checksum

NAMES = ["stern_port", "stern_starboard", "bow"]


def frame(body: str) -> str:
    return f"${body}*{checksum(body)}\r\n"


def test_a_command_round_trips_with_its_angles_or_without() -> None:
    text = encode(7, NAMES, [1.5, -2.25, 0.125])
    assert text.startswith("$PDPHT,7,stern_port,1.5,,") and text.endswith("\r\n")
    command = decode(text, NAMES)
    assert (command.seq, command.thrust, command.angles) == (7, (1.5, -2.25, 0.125), None)
    with_angles = decode(encode(8, NAMES, [1.0, 2.0, 3.0], [0.1, -0.2, math.pi / 2]), NAMES)
    assert with_angles.angles == pytest.approx((0.1, -0.2, math.pi / 2), abs=1e-6)


def test_the_thrusters_may_come_in_any_order() -> None:
    text = frame("PDPHT,3,bow,0.5,,stern_port,1,,stern_starboard,2,")
    assert decode(text, NAMES).thrust == (1.0, 2.0, 0.5)


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("PDPHT,1,stern_port,1,,stern_starboard,1,,bow,1,", "not an NMEA 0183 sentence"),
        ("$PDPHT,1,stern_port,1,,stern_starboard,1,,bow,1,*00", "checksum 00 does not hold"),
        (frame("GPGGA,1,2,3"), "not a PDPHT command"),
        (frame("PDPHT,-1,stern_port,1,,stern_starboard,1,,bow,1,"), "seq must be an integer"),
        (frame("PDPHT,1,stern_port,1,,stern_starboard,1,,bow,1"), "name,thrust,angle"),
        (frame("PDPHT,1,stern_port,1,,stern_port,1,,bow,1,"), "'stern_port' twice"),
        (frame("PDPHT,1,stern_port,1,,tunnel,1,,bow,1,"), "unknown thruster 'tunnel'"),
        (frame("PDPHT,1,stern_port,1,,bow,1,"), r"no command for \['stern_starboard'\]"),
        (frame("PDPHT,1,stern_port,nan,,stern_starboard,1,,bow,1,"), "stern_port thrust"),
        (frame("PDPHT,1,stern_port,x,,stern_starboard,1,,bow,1,"), "'x' is no number"),
        (frame("PDPHT,1,stern_port,1,10,stern_starboard,1,,bow,1,"), "every thruster has an"),
    ],
)
def test_anything_else_is_refused_by_name(text: str, reason: str) -> None:
    with pytest.raises(ValueError, match=reason):
        decode(text, NAMES)


def test_a_seq_out_of_range_is_not_encoded() -> None:
    with pytest.raises(ValueError, match="seq must be"):
        encode(2**32, NAMES, [0.0, 0.0, 0.0])


def test_the_documented_example_is_a_valid_command() -> None:
    doc = (Path(__file__).resolve().parents[3] / "docs" / "hil_interfaces.md").read_text()
    example = next(line for line in doc.splitlines() if line.startswith("$PDPHT,17"))
    assert decode(example, NAMES).thrust == (1.25, 1.25, -0.4)
