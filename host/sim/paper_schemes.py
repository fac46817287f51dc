"""The paper's four installations (the orthogonal reference and the
non-orthogonal schemes 1-3 of Tables 1 and 2) and where their scenarios
live: scenarios/paper/NAME.toml.  The one list every command and analysis
takes them from."""

from __future__ import annotations

from pathlib import Path

SCENARIO_DIR = Path(__file__).resolve().parents[2] / "scenarios" / "paper"
SCHEMES = ("orthogonal", "scheme1", "scheme2", "scheme3")


def scenario_path(scheme: str, scenario_dir: Path | None = None) -> Path:
    """scenarios/paper/<scheme>.toml (or in scenario_dir)."""
    return (scenario_dir or SCENARIO_DIR) / f"{scheme}.toml"
