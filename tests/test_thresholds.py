"""The CI metric gate: every (scenario, controller) of the benchmark against tests/thresholds.toml.

The selected pairs run once per session through the benchmark's process pool (both cores), into a
temporary results folder; each pair is then one test, failing with a message naming scenario,
controller, metric, bound and value. Rows of a controller whose plugin does not load here (an
optional peer such as ``placo`` without its extra) are skipped with the plugin's reason; ``-k``
selects pairs (only the selected ones run, e.g. ``-k "paper-wipe/placo"`` in the peers venv).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from controllers.osc import OSCController
from tests import thresholds
from tests.conftest import shipped_loaded
from wbc import benchmark
from wbc import controller as registry
from wbc.runner import run

PAIRS = thresholds.load()
IDS = [f"{s}/{c}" for s, c in sorted(PAIRS)]


STATUS = registry.plugin_status()


@pytest.fixture(scope="session")
def suite_summaries(tmp_path_factory, request):
    results = tmp_path_factory.mktemp("benchmark")
    selected = {item.callspec.params["pair"] for item in request.session.items
                if item.originalname == "test_thresholds" and hasattr(item, "callspec")}
    pairs = [benchmark.Pair(s, c) for s, c in sorted(selected) if STATUS.get(c) == "ok"]
    df = benchmark.run_suite(pairs, results, jobs=2)
    out = {}
    for p, status in zip(pairs, df["status"]):
        path = results / p.scenario / p.controller / "summary.json"
        out[(p.scenario, p.controller)] = json.loads(path.read_text()) if path.exists() else {"status": status}
    return out


@pytest.mark.slow
@pytest.mark.parametrize("pair", sorted(PAIRS), ids=IDS)
def test_thresholds(pair, request):
    scenario, controller = pair
    if STATUS.get(controller) != "ok":
        pytest.skip(STATUS.get(controller, f"controller {controller!r} is not registered"))
    suite_summaries = request.getfixturevalue("suite_summaries")
    problems = thresholds.violations(scenario, controller, suite_summaries[pair], PAIRS[pair])
    assert not problems, "\n".join(problems)


def test_every_benchmark_pair_has_bounds():
    """A new scenario or shipped controller cannot enter the benchmark without rows in the gate
    (a plugin installed beside the shipped controllers needs none: its rows are opt-in)."""
    shipped = shipped_loaded()
    missing = [f"{p.scenario}/{p.controller}" for p in benchmark.suite(controllers=shipped)
               if (p.scenario, p.controller) not in PAIRS]
    assert not missing, f"tests/thresholds.toml has no rows for: {', '.join(missing)}"
    for (s, c), bounds in PAIRS.items():
        assert "status" in bounds, f"{s}/{c}: every row set gates the status"
        for metric, rule in bounds.items():
            assert rule.get("why"), f"{s}/{c}: {metric} needs a one-line `why`"


def test_gate_can_fail():
    """A summary that misses a bound is reported with scenario, controller, metric, bound, value."""
    bounds = PAIRS[("paper-wipe", "rns")]
    bad = {m: 1e9 for m in bounds} | {"status": "diverged"}
    problems = thresholds.violations("paper-wipe", "rns", bad, bounds)
    assert len(problems) == len(bounds)
    assert any("paper-wipe/rns: com_err_max = 1e+09 > max" in p for p in problems)


class NegatedGainsOSC(OSCController):
    """A deliberately broken controller: the OSC with its task feedback gains negated."""

    name = "osc-negated"

    def compute(self, state, t):
        for task in (*self.tasks.of_kind("hand"), self.tasks["com"]):
            np.negative(task.acc_ref, out=task.acc_ref)     # −(ẍ_d + K_d ė + K_p e)
        return super().compute(state, t)


@pytest.mark.slow
def test_a_broken_controller_fails_the_gate():
    """Prove the gate can fail on a real run: gains negated → the osc rows of paper-wipe are violated."""
    registry.register(NegatedGainsOSC.name, NegatedGainsOSC)
    try:
        result = run("paper-wipe", NegatedGainsOSC.name)
    finally:
        registry.unregister(NegatedGainsOSC.name)
    problems = thresholds.violations("paper-wipe", NegatedGainsOSC.name, result.summary, PAIRS[("paper-wipe", "osc")])
    assert problems
    assert any(p.startswith("paper-wipe/osc-negated: ") and (" > max " in p or "expected 'ok'" in p)
               for p in problems), problems
    assert np.isfinite(result.t_end)
