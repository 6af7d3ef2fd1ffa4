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


# -- a changing contact set ------------------------------------------------------------------
LIFT = [{"kind": "unload", "start": 0.05, "end": 0.15},
        {"kind": "swing", "start": 0.15, "end": 0.5, "target": [0.01, 0.0, 0.0], "apex": 0.01},
        {"kind": "load", "start": 0.5, "end": 0.6}]


def _lifting(robot):
    def mutate(raw):
        raw["duration"] = 1.0
        raw["feet"]["mode"] = "contact"
        raw["contacts"] = {"right_foot": {"phases": [dict(p) for p in LIFT]}}
    return _controller(robot, scenario_variant("stand", mutate))


def _step(robot, tasks, ctrl, q, v, t):
    state = robot.update(q, v, t)
    tasks.update(t, state)
    ctrl.set_targets()
    result = ctrl.step(state)
    assert result is not None
    qdd = np.empty(robot.nv)
    qdd[ctrl.iv] = result.qdd
    return state, qdd, ctrl.compute(state, t)


@placo_only
def test_a_swinging_foot_leaves_placo_and_follows_its_reference(robot):
    """In swing the right sole's placo contact is inactive (its wrench exactly 0), placo's torques
    solve our equations of motion with the left sole alone, and the right sole's 6-D acceleration
    is the swing task's acc_ref (a soft task beside the CoM and posture: to 3 % of its largest row; 1.2 % measured); at touch-down the contact and the hard
    foot task return, on the planned pose."""
    rng = np.random.default_rng(5)
    _, q0, tasks, ctrl = _lifting(robot)
    v = rng.normal(scale=0.02, size=robot.nv)
    for t in (0.2, 0.3, 0.45):
        state, qdd, cmd = _step(robot, tasks, ctrl, q0, v, t)
        lam = cmd.diagnostics["foot_wrench_ref"]
        np.testing.assert_array_equal(lam[:6], 0.0)
        left = tasks.of_kind("contact")[1]
        gen = left.J.T @ lam[6:]
        gen[6:] += cmd.tau
        np.testing.assert_allclose(state.M @ qdd + state.nle, gen, atol=1e-8)
        sw = tasks["right_foot_swing"]
        np.testing.assert_allclose(sw.J @ qdd + sw.drift, sw.acc_ref, atol=3e-2 * np.abs(sw.acc_ref).max())
        assert cmd.diagnostics["normal_force_excess"] < 0
    state, qdd, cmd = _step(robot, tasks, ctrl, q0, v, 0.55)            # load: the sole is a contact again
    right = tasks.of_kind("contact")[0]
    assert right.active and ctrl.contacts[0][1].active
    np.testing.assert_allclose(right.J @ qdd + right.drift, right.acc_ref, atol=1e-6)
    np.testing.assert_allclose(ctrl.contacts[0][0].position().target_world, right.pos0)


@placo_only
def test_load_ramp_moves_the_normal_force_to_the_other_sole(robot):
    """Over the unload ramp the right sole's normal force falls with its load (the force cost)
    below its bound load · F_max, the left sole taking the rest (the total unchanged)."""
    _, q0, tasks, ctrl = _lifting(robot)
    v = np.zeros(robot.nv)
    fz = {}
    for t in (0.02, 0.075, 0.1, 0.125, 0.145, 0.1499):                  # load 1, 0.75, 0.5, 0.25, 0.05, 0.001
        _, _, cmd = _step(robot, tasks, ctrl, q0, v, t)
        lam = cmd.diagnostics["foot_wrench_ref"]
        load = tasks.of_kind("contact")[0].load
        fz[load] = (lam[2], lam[2] + lam[8])
        assert lam[2] <= load * tasks.contact_force_max and cmd.diagnostics["normal_force_excess"] <= 0, (load, lam[2])
    loads = sorted(fz, reverse=True)
    right = [fz[k][0] for k in loads]
    assert all(a >= b - 1e-6 for a, b in zip(right, right[1:])) and right[1] < 0.5 * right[0], fz
    assert right[-1] < 0.01 * right[0]
    total = [fz[k][1] for k in loads]
    np.testing.assert_allclose(total, total[0], rtol=0.02)
