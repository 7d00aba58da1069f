"""NMEA 0183 framing shared by the vessel's sensor sentences (dp_plant/nmea.py) and the thruster
command datagram (dp_common/command_datagram.py): `$<address>,<fields>*<checksum>` + CR LF, the
checksum the XOR of every character between '$' and '*' in two hex digits."""

from __future__ import annotations


def checksum(body: str) -> str:
    """The XOR of the characters between '$' and '*', two hex digits."""
    value = 0
    for ch in body:
        value ^= ord(ch)
    return f"{value:02X}"


def sentence(talker: str, kind: str, fields: list[str]) -> str:
    body = ",".join([talker + kind, *fields])
    return f"${body}*{checksum(body)}\r\n"


def fields_of(text: str) -> list[str]:
    """The fields of one sentence (the address first); ValueError naming what is wrong: no
    '$', no checksum, a checksum that does not hold."""
    line = text.strip()
    if not line.startswith("$") or len(line) < 4 or line[-3] != "*":
        raise ValueError(f"not an NMEA 0183 sentence ($...*hh): {line[:40]!r}")
    body, stated = line[1:-3], line[-2:].upper()
    if checksum(body) != stated:
        raise ValueError(f"checksum {stated} does not hold (the sentence's is {checksum(body)})")
    return body.split(",")
