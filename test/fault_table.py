"""The fault table as the fault tests measure it (test/graph/test_faults.py fills it run by run);
the test run prints it at its end (test/conftest.py) and writes it to runs/fault_table.md."""

from pathlib import Path
from typing import Any

HEADER = (
    "| fault | detection | reaction | control back after | lost | off station |",
    "|---|---|---|---|---|---|",
)
# the rows of each run, in the table's order: the faults run, the time run, the runs that end
SECTIONS: dict[str, list[str]] = {"faults": [], "time": [], "ends": []}
NOTES: list[str] = []  # lines under the table
CONFIG_TABLE: list[str] = []  # "| file | result | message |" rows of the configuration errors


def state() -> dict[str, Any]:
    """Everything filled so far, as plain data (an xdist worker sends it to the controller)."""
    return {"sections": SECTIONS, "notes": NOTES, "config": CONFIG_TABLE}


def merge(other: dict[str, Any]) -> None:
    """Add what another process filled (state() of an xdist worker)."""
    for name, section in other["sections"].items():
        SECTIONS[name].extend(section)
    NOTES.extend(other["notes"])
    CONFIG_TABLE.extend(other["config"])


def rows() -> list[str]:
    return [row for section in SECTIONS.values() for row in section]


def table() -> list[str]:
    return [*HEADER, *rows()]


def write(path: Path = Path("runs/fault_table.md")) -> None:
    path.parent.mkdir(exist_ok=True)
    path.write_text("\n".join([*table(), "", *NOTES]) + "\n")
