"""Benchmark of the ``qp`` controller (prints numbers; skipped by default).

Run:  python -m pytest tests/test_qp_bench.py --benchmark-enable

For each solver path — the defaults (equality shortcut, proxsuite polished where it runs),
proxsuite called directly on every step (warm-started, structure reused; ``equality_shortcut =
polish = false``), and the same problem through qpsolvers back ends on every step — a
closed-loop run of paper-wipe over the task (0-3 s)
gives the per-step times: control step (tasks.update + compute, as the runner logs it), the QP
build and the solver call (update + solve, fallbacks included), median and p99 (first step,
cold, excluded), and the solver's share of the step. pytest-benchmark then times one control
step at the run's last state. What is timed must be the real controller: the run completes with
every solve successful, and the timed step's τ is that of a new controller at the same state.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.conftest import fresh_controller_command, scenario_variant
from wbc.sim.runner import Run

SOLVER_ONLY = {"equality_shortcut": False}
PATHS = {                       # name -> [controllers.qp] config
    "defaults": {},
    "proxsuite": {**SOLVER_ONLY, "polish": False},
    "proxqp": {**SOLVER_ONLY, "solver": "proxqp"},
    "daqp": {**SOLVER_ONLY, "solver": "daqp"},
    "quadprog": {**SOLVER_ONLY, "solver": "quadprog"},
}
DURATION = 3.0


def _stats(x: np.ndarray) -> tuple[float, float]:
    return float(np.median(x)), float(np.percentile(x, 99))


@pytest.mark.bench
@pytest.mark.parametrize("solver", list(PATHS))
def test_bench_qp_step(benchmark, capsys, solver):
    if benchmark.disabled:
        pytest.skip("benchmark: run with --benchmark-enable")

    def mutate(raw):
        raw["controllers"] = {"qp": PATHS[solver]}
    sc = dataclasses.replace(scenario_variant("paper-wipe", mutate), duration=DURATION)
    run = Run(sc, "qp")
    result = run.execute()
    log = result.log.iloc[1:]
    step = log["time_control_us"].to_numpy()
    solve = log["diag.qp_solve_us"].to_numpy()
    build = log["diag.qp_build_us"].to_numpy()
    iters = log["diag.qp_iter"].to_numpy()
    (s_med, s_p99), (v_med, v_p99), (b_med, b_p99) = _stats(step), _stats(solve), _stats(build)
    share = float(solve.sum() / step.sum())
    with capsys.disabled():
        print(f"\nqp[{solver}] paper-wipe 0-{DURATION:g} s ({result.status}, "
              f"{result.summary.get('qp_failure_count', 0)} failures, "
              f"{result.summary.get('qp_shortcut_count', 0)} shortcut steps): "
              f"control step median {s_med:.1f} us p99 {s_p99:.1f} us | "
              f"build median {b_med:.1f} p99 {b_p99:.1f} | solver median {v_med:.1f} p99 {v_p99:.1f} | "
              f"solver share {100 * share:.0f} % | iterations median {np.median(iters):.0f}")

    state = run.robot.update(*run.plant.state(), DURATION)
    tasks, ctrl = run.tasks, run.controller

    def control_step():
        tasks.update(DURATION, state)
        ctrl.compute(state, DURATION)
    benchmark.pedantic(control_step, rounds=2000, warmup_rounds=50, iterations=1)
    assert result.status == "ok" and result.summary.get("qp_failure_count", 0) == 0, result.reason
    tau = np.array(ctrl.compute(state, DURATION).tau)
    # the defaults give the exact optimum (shortcut or polish); a solver's own answer is exact only
    # to its tolerance (eps_abs), and warm starts move it within that
    rtol, atol = (1e-9, 1e-12) if solver == "defaults" else (1e-4, 1e-6)
    np.testing.assert_allclose(tau, fresh_controller_command(run, state, DURATION), rtol=rtol, atol=atol)
