"""Read tests/thresholds.toml and check a run summary against it (used by the threshold tests)."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

PATH = Path(__file__).with_name("thresholds.toml")


def load() -> dict[tuple[str, str], dict[str, dict]]:
    data = tomllib.loads(PATH.read_text())
    return {(sc, ctrl): bounds for sc, ctrls in data.items() for ctrl, bounds in ctrls.items()}


def violations(scenario: str, controller: str, summary: dict, bounds: dict[str, dict]) -> list[str]:
    """One message per violated bound, naming scenario, controller, metric, bound and value."""
    out = []
    for metric, rule in bounds.items():
        value = summary.get(metric)
        where = f"{scenario}/{controller}: {metric}"
        if value is None:
            out.append(f"{where}: missing from the summary")
            continue
        if "equals" in rule and value != rule["equals"]:
            out.append(f"{where} = {value!r}, expected {rule['equals']!r} ({rule.get('why', '')})")
        if "max" in rule and not (isinstance(value, (int, float)) and not math.isnan(value) and value <= rule["max"]):
            out.append(f"{where} = {value:.4g} > max {rule['max']:.4g} ({rule.get('why', '')})")
        if "min" in rule and not (isinstance(value, (int, float)) and not math.isnan(value) and value >= rule["min"]):
            out.append(f"{where} = {value:.4g} < min {rule['min']:.4g} ({rule.get('why', '')})")
    return out
