"""qp on steps its solver does not finish: no fallback commands more than the torque bounds,
and the polish never turns a passing solve into a failed one."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import null_space

from tests.conftest import context_of, scenario_tasks
from tests.summary_reference import pair_scenario
from tests.test_qp import _problem, operating_states
from wbc.controllers.qp import ProxsuiteDirect, QPController
from wbc.controllers.qp import solvers


@pytest.mark.parametrize("config", [{"max_iter": 2}, {"max_iter": 2, "equality_shortcut": False, "polish": False}])
def test_fallback_torques_keep_the_bounds(config):
    """torque-limits with the solver cut to 2 iterations: most steps fall back to the equality
    solution, which ignores (Q3); its torques used to reach 4.6 times the 1.3 N·m bound (the
    plant clamped them, the status said saturated). They are clipped to the bounds now and the
    fallbacks counted."""
    from wbc.sim.runner import run

    s = run(pair_scenario("torque-limits", "qp", 0.2, config), "qp").summary
    assert s["qp_failure_count"] > 20 and s["qp_equality_count"] == s["qp_failure_count"]
    assert s["tau_over_limit_max"] <= 1.0 + 1e-12 and s["tau_peak"] == pytest.approx(1.3, rel=1e-12)


def test_a_polish_that_misses_an_equality_keeps_the_solver_answer(robot, monkeypatch):
    """The active-set re-solve returns a point off the equalities (a KKT solve perturbed along
    the held rows' null space: every inequality still met): it used to replace proxsuite's x and
    fail the step (fallback); now the polish is refused and proxsuite's answer kept."""
    sc, q0, tasks = scenario_tasks(robot, "torque-limits")
    ctrl = QPController()
    ctrl.reset(context_of(robot, tasks), tasks, {})
    rng = np.random.default_rng(21)
    q, v = next(operating_states(robot, q0, 1, 21))
    _, p = _problem(robot, tasks, ctrl, q, v, rng)
    exact = ProxsuiteDirect(1e-6, 200, polish_tol=1e-5).solve(p, "full")
    assert exact.ok and p.violation(exact.x) < 1e-9

    kkt, m_eq = solvers.KKTSolver.solve, p.A.shape[0]

    def off_the_equalities(self, H, g, E, e):
        sol, ok = kkt(self, H, g, E, e)
        n = H.shape[0]
        d = null_space(E[m_eq:]) @ rng.normal(size=null_space(E[m_eq:]).shape[1])
        sol = sol.copy()
        sol[:n] += 1e-3 * d / np.abs(E[:m_eq] @ d).max()           # 1e-3 off A x = b, held rows kept
        return sol, ok
    monkeypatch.setattr(solvers.KKTSolver, "solve", off_the_equalities)
    polishing = ProxsuiteDirect(1e-6, 200, polish_tol=1e-5)
    r = polishing.solve(p, "full")
    assert r.ok and polishing.unpolished == 1 and polishing.polished == 0
    assert p.violation(r.x) <= 1e-5 and ctrl._accept(p, r)


@pytest.fixture(scope="module")
def humanoid_wipe(tmp_path_factory):
    """paper-wipe-g1's task (scaled to a ~35 kg humanoid) on the capsule humanoid, 0.3 s."""
    from pathlib import Path

    from tests import capsule_humanoid
    from wbc.scenario import resolve_scenario_path

    folder = tmp_path_factory.mktemp("humanoid")
    capsule_humanoid.write(folder)
    text = resolve_scenario_path("paper-wipe-g1").read_text().replace('robot = "g1"', 'robot = "humanoid.toml"')
    (folder / "wipe.toml").write_text(text.replace('name = "paper-wipe-g1"', 'name = "paper-wipe-humanoid"'))
    return Path(folder / "wipe.toml")


def _humanoid_run(path, config: dict, duration: float = 0.3, torque_limit: float | None = None):
    from wbc.scenario import load_scenario, parse_scenario
    from wbc.sim.runner import run

    sc = load_scenario(path)
    raw = {**sc.raw, "duration": duration, "controllers": {"qp": {**sc.controller_config("qp"), **config}}}
    if torque_limit is not None:
        raw["torque_limit"] = torque_limit                # every ctrlrange ± this (× the gear)
    for hand in raw["tasks"]["hands"].values():          # the script compressed into the run
        for table in (hand.get("position", {}), hand.get("force", {})):
            for segs in table.values():
                for seg in segs:
                    seg["until"] *= 0.75 * duration / 4.0
    raw["switch"] = {"time": 0.75 * duration}
    return run(parse_scenario(raw, sc.source), "qp")


def test_the_capsule_humanoid_is_an_exact_robot(humanoid_wipe):
    """21 hinges, motors of gear 40-120 at ctrlrange ±1 (torque bounds = the gears), the bridge
    exact (it refuses otherwise), and qp's default path runs its wipe with no fallback."""
    from wbc.model import Robot
    from wbc.model.actuators import torque_limits

    robot = Robot(humanoid_wipe.parent / "humanoid.toml")
    assert robot.nj == 21 and 30 < robot.mass < 50
    limits = torque_limits(robot)
    assert sorted(set(limits)) == [40.0, 80.0, 120.0]
    res = _humanoid_run(humanoid_wipe, {})
    s = res.summary
    assert res.status == "ok" and s["qp_failure_count"] == 0 and s["tau_over_limit_max"] < 1.0


def test_fallback_torques_keep_the_gear_bounds_of_the_humanoid(humanoid_wipe):
    """ctrlrange ±0.3 (bounds 12-36 N·m: the shoulder's binds) and the solver cut to 2
    iterations: most steps fall back to the equality solution, whose torques used to exceed the
    bounds; no command exceeds its motor's gear × ctrlrange now."""
    s = _humanoid_run(humanoid_wipe, {"max_iter": 2}, 0.3, torque_limit=0.3).summary
    assert s["qp_failure_count"] > 100 and s["tau_over_limit_max"] <= 1.0 + 1e-12
