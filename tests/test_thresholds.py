"""The CI metric gate: every (scenario, controller) of the benchmark against tests/thresholds.toml.

The selected pairs run once per session through the benchmark's process pool (both cores), into a
temporary results folder; each pair is then one test, failing with a message naming scenario,
controller, metric, bound and value. Rows of a controller whose plugin does not load here (an
optional peer such as ``placo`` without its extra) are skipped with the plugin's reason; ``-k``
selects pairs (only the selected ones run, e.g. ``-k "paper-wipe/placo"`` in the peers venv).

A bound must survive another machine: every bound keeps MARGIN (5 %) beyond the most extreme
value measured across floating-point configurations (OpenBLAS kernels, threads, another
machine's benchmark; ``tests/kernel_spread.json``, written by ``python -m tests.kernel_spread``),
and a pair whose status differs between them accepts the set of statuses measured (``in``), with
bounds that hold for each (``test_every_bound_has_margin_over_every_kernel``). Only rows of
shipped controllers are required (``tests/conftest.py::shipped_controllers``); a plugin's rows
are opt-in.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests import kernel_spread, thresholds
from tests.conftest import shipped_loaded
from wbc.controllers.osc import OSCController
from wbc.sweep import benchmark
from wbc import controller as registry
from wbc.sim.runner import run

PAIRS = thresholds.load()
SPREAD = json.loads(kernel_spread.PATH.read_text())
MARGIN = 0.05     # every bound at least 5 % beyond the most extreme value measured on any configuration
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


def margin_problems(bounds: dict[str, dict], measured: dict[str, list], margin: float = MARGIN) -> list[str]:
    """What of ``bounds`` lacks ``margin`` over ``measured`` (metric -> [min, max], or the values
    seen): a max below the largest value plus margin x its size, a min above the smallest value
    less margin x its size, an equals/in that does not accept every value seen. A bound with
    ``over = base`` (a ratio to a motor limit: |tau|/tau_max <= 1 + 1e-6) takes its margin on the
    excess over ``base``."""
    out = []
    for metric, rule in bounds.items():
        seen = measured.get(metric)
        if seen is None:
            out.append(f"{metric}: not measured")
            continue
        numbers = not isinstance(seen[0], str)
        if "equals" in rule or "in" in rule:
            accepted = [rule["equals"]] if "equals" in rule else rule["in"]
            ok = (seen[0] == seen[-1] and seen[0] in accepted) if numbers else set(seen) <= {str(v) for v in accepted}
            if not ok:
                out.append(f"{metric}: measured {seen}, accepts {accepted}")
            continue
        if not numbers:
            out.append(f"{metric}: measured {seen}, not numbers")
            continue
        base = rule.get("over", 0.0)
        lo, hi = seen[0] - base, seen[1] - base
        if "max" in rule and not rule["max"] - base >= hi + margin * abs(hi):
            out.append(f"{metric}: max {rule['max']:.6g}, measured up to {seen[1]:.6g}")
        if "min" in rule and not rule["min"] - base <= lo - margin * abs(lo):
            out.append(f"{metric}: min {rule['min']:.6g}, measured down to {seen[0]:.6g}")
    return out


def test_every_bound_has_margin_over_every_kernel():
    """Each row of a controller that loads here keeps MARGIN over the values measured across the
    floating-point configurations of tests/kernel_spread.json (another machine's BLAS kernels,
    threads, versions): a bound that a last-bit difference can cross is a bug of the gate."""
    recorded = SPREAD["benchmark"]
    problems = []
    for (scenario, controller), bounds in sorted(PAIRS.items()):
        if STATUS.get(controller) != "ok":
            continue
        pair = f"{scenario}/{controller}"
        if pair not in recorded:
            problems.append(f"{pair}: not in tests/kernel_spread.json (python -m tests.kernel_spread)")
            continue
        problems += [f"{pair}: {p}" for p in margin_problems(bounds, recorded[pair])]
    assert not problems, "\n".join(problems)


def test_margin_check_can_fail():
    bounds = {"status": {"equals": "ok"}, "com_err_max": {"max": 1e-3}, "cop_margin_min": {"min": 0.01}}
    assert not margin_problems(bounds, {"status": ["ok"], "com_err_max": [5e-4, 9e-4], "cop_margin_min": [0.02, 0.03]})
    assert len(margin_problems(bounds, {"status": ["fell", "ok"], "com_err_max": [5e-4, 9.6e-4],
                                        "cop_margin_min": [0.0104, 0.03]})) == 3
    limit = {"tau_over_limit_max": {"max": 1.000001, "over": 1.0}, "qp_failure_count": {"equals": 0}}
    assert not margin_problems(limit, {"tau_over_limit_max": [1.0, 1 + 4.7e-10], "qp_failure_count": [0, 0]})
    assert len(margin_problems(limit, {"tau_over_limit_max": [1.0, 1 + 9.6e-7], "qp_failure_count": [0, 1]})) == 2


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
