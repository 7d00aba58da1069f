"""Where the tests find the repository's files, wherever a test module sits under test/."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "scenarios"
