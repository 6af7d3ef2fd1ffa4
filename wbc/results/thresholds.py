"""Metric bounds per (scenario, controller) from a TOML file (the project's CI gate,
``tests/thresholds.toml``) and the check of a run summary against them.

Each entry is ``metric = { max = b }``, ``{ min = b }``, ``{ equals = v }`` or ``{ in = [v, …] }``
(one of several values: a status that differs between machines' floating-point kernels) with a
``why``.
A bound on a hand metric (``right_hand.x``) is checked against the summary key of that name,
else against the wall-hand form ``hand.x`` of benchmark rows.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from wbc.errors import WbcError
from wbc.results.provenance import project_root


def default_path() -> Path:
    """``tests/thresholds.toml`` of the project checkout."""
    return project_root() / "tests" / "thresholds.toml"


def load(path: Path | str | None = None) -> dict[tuple[str, str], dict[str, dict]]:
    """(scenario, controller) -> {metric: rule}."""
    path = default_path() if path is None else Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise WbcError(f"{path}: cannot read the thresholds file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise WbcError(f"{path}: not valid TOML ({exc})") from None
    return {(sc, ctrl): bounds for sc, ctrls in data.items() for ctrl, bounds in ctrls.items()}


def _value(summary: dict, metric: str):
    if metric in summary:
        return summary[metric]
    if "." in metric:
        return summary.get("hand." + metric.split(".", 1)[1])
    return None


def violations(scenario: str, controller: str, summary: dict, bounds: dict[str, dict]) -> list[str]:
    """One message per violated bound, naming scenario, controller, metric, bound and value."""
    out = []
    for metric, rule in bounds.items():
        value = _value(summary, metric)
        where = f"{scenario}/{controller}: {metric}"
        if value is None:
            out.append(f"{where}: missing from the summary")
            continue
        number = isinstance(value, (int, float)) and not isinstance(value, bool) and not math.isnan(value)
        if "equals" in rule and value != rule["equals"]:
            out.append(f"{where} = {value!r}, expected {rule['equals']!r} ({rule.get('why', '')})")
        if "in" in rule and value not in rule["in"]:
            out.append(f"{where} = {value!r}, expected one of {', '.join(map(repr, rule['in']))} "
                       f"({rule.get('why', '')})")
        if "max" in rule and not (number and value <= rule["max"]):
            out.append(f"{where} = {_g(value)} > max {rule['max']:.4g} ({rule.get('why', '')})")
        if "min" in rule and not (number and value >= rule["min"]):
            out.append(f"{where} = {_g(value)} < min {rule['min']:.4g} ({rule.get('why', '')})")
    return out


def _g(value) -> str:
    return f"{value:.4g}" if isinstance(value, (int, float)) else repr(value)
