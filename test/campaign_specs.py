"""A small campaign the campaign tests run: two scenarios, two controllers, two thrust limits,
two seeds (16 short cells)."""

from pathlib import Path

from test.paths import SCENARIOS

TINY = f"""
name: tiny
duration_s: 0.5
axes:
  scenario: {{paper: {SCENARIOS / "paper.yaml"}, calm: {SCENARIOS / "sea_calm.yaml"}}}
  controller:
    bs: {{control_law: backstepping}}
    pid: {{control_law: pid, observer: none}}
  thrust_limits_N: {{wide: [10, 10, 5], narrow: [4, 4, 2]}}
  seed: [1, 2]
"""


def write_spec(directory: Path, text: str, name: str = "c.yaml") -> Path:
    path = directory / name
    path.write_text(text)
    return path
