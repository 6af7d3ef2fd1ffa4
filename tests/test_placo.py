"""The placo peer: driven by the shared tasks, its torques are our robot's dynamics (placo optional)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import context_of, scenario_tasks, scenario_variant, tasks_at
from wbc import controller as registry
from wbc.errors import ConfigError


def _placo_loads() -> bool:
    return registry.plugin_status().get("placo") == "ok"


def test_without_placo_the_plugin_is_one_named_line_and_the_rest_load():
    """(runs where placo is absent) ``wbc list`` shows placo with its reason; every other loads."""
    status = registry.plugin_status()
    if status["placo"] == "ok":
        pytest.skip("placo is installed here")
    assert "\n" not in status["placo"] and "placo is not installed" in status["placo"]
    assert all(s == "ok" for name, s in status.items() if name != "placo")


placo_only = pytest.mark.skipif(not _placo_loads(), reason="placo is not installed (extra `peers`)")


def _controller(robot, scenario, config=None):
    sc, q0, tasks = scenario_tasks(robot, scenario)
    ctrl = registry.create("placo")
    ctrl.reset(context_of(robot, tasks), tasks, config or {})
    return sc, q0, tasks, ctrl


def _moving_state(robot, q0, rng):
    q = q0.copy()
    q[7:] += rng.normal(scale=0.02, size=robot.nj)
    return q, rng.normal(scale=0.05, size=robot.nv)


@placo_only
@pytest.mark.parametrize("scenario", ["paper-wipe", "paper-wipe-contact"])
def test_torques_solve_our_equations_of_motion(robot, scenario):
    """With placo's q̈ and foot wrenches, M q̈ + nle = [0; τ] + J_Fᵀ λ + J_Hᵀ f_wall in *our* model
    (conventions and joint order right), the feet's hard task holds, the base rows carry no torque."""
    rng = np.random.default_rng(3)
    _, q0, tasks, ctrl = _controller(robot, scenario)
    for _ in range(5):
        q, v = _moving_state(robot, q0, rng)
        state = tasks_at(robot, tasks, q, v, rng)
        ctrl.set_targets()
        result = ctrl.step(state)
        assert result is not None
        qdd = np.empty(robot.nv)
        qdd[ctrl.iv] = result.qdd
        cmd = ctrl.compute(state, 1.3)
        lam = cmd.diagnostics["foot_wrench_ref"]
        gen = tasks.stacked("contact").J.T @ lam + tasks.stacked("hand").J.T @ (-np.concatenate([h.force_measured for h in tasks.of_kind("hand")]))
        gen[6:] += cmd.tau
        np.testing.assert_allclose(state.M @ qdd + state.nle, gen, atol=1e-8)
        foot_acc = tasks.stacked("contact").J @ qdd + tasks.stacked("contact").drift
        np.testing.assert_allclose(foot_acc, tasks.stacked("contact").acc_ref, atol=1e-6)


@placo_only
def test_hand_tasks_are_the_shared_references(robot):
    """Motion axes follow the task's acc_ref, the force axis the admittance (f_ref − f_meas)/m_a − D v."""
    rng = np.random.default_rng(4)
    m_a = 2.0
    _, q0, tasks, ctrl = _controller(robot, "paper-wipe", {"admittance_mass": m_a, "w_posture": 1e-6,
                                                          "torque_cost": 1e-9})
    q, v = _moving_state(robot, q0, rng)
    state = tasks_at(robot, tasks, q, v, rng)
    ctrl.set_targets()
    result = ctrl.step(state)
    qdd = np.empty(robot.nv)
    qdd[ctrl.iv] = result.qdd
    hand = tasks.of_kind("hand")[0]
    a = hand.J @ qdd + hand.drift
    S = hand.S
    admittance = (hand.force_ref - hand.force_measured) / m_a - hand.force_damping * hand.velocity
    np.testing.assert_allclose(S * a, S * admittance, atol=2e-3 * np.abs(admittance).max() + 1e-6)
    np.testing.assert_allclose((1 - S) * a, (1 - S) * hand.acc_ref, atol=2e-3 * np.abs(hand.acc_ref).max() + 1e-6)
    com = tasks["com"]
    np.testing.assert_allclose(com.J @ qdd + com.drift, com.acc_ref, atol=1e-3 * np.abs(com.acc_ref).max() + 1e-6)


@placo_only
def test_model_mismatch_reaches_placo(robot):
    """The controller's inertia scale is in placo's URDF (reset checks M, g against the RobotState)."""
    from wbc.model import Robot
    from wbc.scenario import load_scenario

    sc = load_scenario("model-mismatch")
    heavy = Robot(sc.robot, sc.disturbances.inertia_scale)
    _, _, _, ctrl = _controller(heavy, "model-mismatch")
    assert ctrl.wrapper.total_mass() == pytest.approx(heavy.mass, abs=1e-12)
    assert heavy.mass > 1.09 * robot.mass


@placo_only
def test_config_errors_name_the_key(robot):
    with pytest.raises(ConfigError, match="admitance_mass"):
        _controller(robot, "paper-wipe", {"admitance_mass": 1.0})


@placo_only
@pytest.mark.slow
def test_contact_feet_stand_on_the_floor():
    """Planar contacts (sole rectangle, μ) keep a standing robot up on the floor for 1 s."""
    from wbc.sim.runner import run

    r = run(scenario_variant("stand", lambda raw: (raw["feet"].update(mode="contact"),
                                                   raw.update(duration=1.0))), "placo")
    assert r.status == "ok", r.reason
    assert r.summary["cop_margin_min"] > 0 and r.summary["placo_failure_count"] == 0
