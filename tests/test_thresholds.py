"""Closed-loop runs checked against tests/thresholds.toml (the CI metric gate)."""

from __future__ import annotations

import pytest

from tests import thresholds
from wbc.runner import run

PAIRS = thresholds.load()


@pytest.mark.slow
@pytest.mark.parametrize("scenario, controller", sorted(PAIRS), ids=[f"{s}/{c}" for s, c in sorted(PAIRS)])
def test_thresholds(scenario, controller):
    result = run(scenario, controller)
    problems = thresholds.violations(scenario, controller, result.summary, PAIRS[(scenario, controller)])
    assert not problems, "\n".join(problems)


def test_gate_can_fail():
    """A summary that misses a bound is reported with scenario, controller, metric, bound, value."""
    bounds = PAIRS[("paper-wipe", "rns")]
    bad = {m: 1e9 for m in bounds} | {"status": "diverged"}
    problems = thresholds.violations("paper-wipe", "rns", bad, bounds)
    assert len(problems) == len(bounds)
    assert any("paper-wipe/rns: com_err_max = 1e+09 > max 0.005" in p for p in problems)
