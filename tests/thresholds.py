"""tests/thresholds.toml and the check of a run summary against it (logic in wbc.results.thresholds)."""

from __future__ import annotations

from pathlib import Path

from wbc.results import thresholds as _thresholds
from wbc.results.thresholds import violations

PATH = Path(__file__).with_name("thresholds.toml")
__all__ = ["PATH", "load", "violations"]


def load() -> dict[tuple[str, str], dict[str, dict]]:
    return _thresholds.load(PATH)
