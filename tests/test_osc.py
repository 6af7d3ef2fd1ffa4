"""OSC controller: contact consistency, hybrid motion/force and dynamic consistency at random states.

The controller's own model is the robot with the feet and the wall as constraints, solved by
Pinocchio's constrained forward dynamics (``pin.forwardDynamics``: M v̇ + h = τ + Jᵀλ with
J v̇ = −γ). Wall = the force axes (S_H rows) of the hand Jacobian.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from controllers.osc import OSCController
from tests.conftest import context_of, random_states, scenario_tasks, tasks_at
from wbc.scenario import load_scenario


@pytest.fixture(scope="module")
def setup(robot):
    _, _, tasks = scenario_tasks(robot, "paper-wipe")
    ctrl = OSCController()
    ctrl.reset(context_of(robot, tasks), tasks, {})
    return tasks, ctrl



def constrained_dynamics(robot, state, tasks, tau, wall=True):
    """(v̇, λ_feet, f_wall) of the model with welded feet and, if ``wall``, the force axes blocked.

    The feet follow their task reference (J_c v̇ + J̇_c v = a_c); the wall rows have zero
    acceleration. λ and f_wall are forces on the robot.
    """
    rows = [tasks.foot_jacobian]
    gamma = [tasks.foot_drift - tasks.foot_acc_ref]
    force_rows = np.flatnonzero(tasks.S_H) if wall else np.array([], dtype=int)
    rows.append(tasks.hand_jacobian[force_rows])
    gamma.append(tasks.hand_drift[force_rows])
    data = robot.model.createData()
    tau_full = np.concatenate([np.zeros(6), tau])
    a = pin.forwardDynamics(robot.model, data, state.q, state.v, tau_full, np.vstack(rows),
                            np.concatenate(gamma))
    lam = np.array(data.lambda_c)
    n_c = tasks.foot_jacobian.shape[0]
    return np.array(a), lam[:n_c], force_rows, lam[n_c:]


def _hand_acc(tasks, a):
    return tasks.hand_jacobian @ a + tasks.hand_drift


def test_feet_stay_put_in_the_model(robot, setup):
    """J_c v̇ + J̇_c v = a_c for the accelerations the model predicts under the OSC torques."""
    tasks, ctrl = setup
    rng = np.random.default_rng(11)
    for q, v in random_states(robot, 20, seed=11):
        state = tasks_at(robot, tasks, q, v, rng)
        cmd = ctrl.compute(state, 1.3)
        assert cmd.diagnostics["rank_contact"] == 12 and cmd.diagnostics["rank_Phi"] == 14
        for wall in (True, False):
            a, _, _, _ = constrained_dynamics(robot, state, tasks, cmd.tau, wall)
            residual = tasks.foot_jacobian @ a + tasks.foot_drift - tasks.foot_acc_ref
            assert np.abs(residual).max() < 1e-8


def test_hybrid_motion_and_force_are_exact_with_the_wall(robot, setup):
    """Motion axes: S⊥ẍ = S⊥ẍ_ref; force axes: push on the wall = S (f_ref − Λ D ẋ) (O5)."""
    tasks, ctrl = setup
    rng = np.random.default_rng(12)
    for q, v in random_states(robot, 20, seed=12):
        state = tasks_at(robot, tasks, q, v, rng)
        cmd = ctrl.compute(state, 1.3)
        a, lam, force_rows, f_wall = constrained_dynamics(robot, state, tasks, cmd.tau)
        motion = tasks.S_H_perp > 0
        err = _hand_acc(tasks, a)[motion] - tasks.hand_acc_ref[motion]
        assert np.abs(err).max() < 1e-8 * max(1.0, np.abs(tasks.hand_acc_ref).max())
        expected_push = -cmd.diagnostics["hand_force_model"][force_rows]
        np.testing.assert_allclose(-f_wall, expected_push, atol=1e-8)
        # the reference foot wrenches are those of the model
        np.testing.assert_allclose(cmd.diagnostics["foot_wrench_ref"], lam, atol=1e-7 * max(1, np.abs(lam).max()))


def test_push_equals_force_reference_without_damping(robot, setup):
    """With D = 0 the wall push is exactly S f_ref = f_des + K_Hf (f_des − f_meas)."""
    tasks, ctrl = setup
    rng = np.random.default_rng(13)
    for q, v in random_states(robot, 10, seed=13):
        state = tasks_at(robot, tasks, q, v, rng)
        saved = tasks.hand_force_damping.copy()
        tasks.hand_force_damping[:] = 0.0
        try:
            cmd = ctrl.compute(state, 1.3)
        finally:
            tasks.hand_force_damping[:] = saved
        _, _, force_rows, f_wall = constrained_dynamics(robot, state, tasks, cmd.tau)
        np.testing.assert_allclose(-f_wall, tasks.hand_force_ref[force_rows], atol=1e-8)


@pytest.mark.parametrize("momentum", [False, True])
def test_level2_task_is_met_below_the_hands(robot, setup, momentum):
    """Level 2 in the model with the wall: J̇_com v + J_com v̇ = r̈_ref (default), or the 6-D
    momentum rate Ȧ_G v + A_G v̇ = ḣ_ref (``momentum = true``, exact angular rows ρ = 0); the
    hands leave 8 DoF."""
    tasks, _ = setup
    ctrl = OSCController()
    ctrl.reset(context_of(robot, tasks), tasks, {"momentum": momentum, "angular_regularization": 0.0})
    rng = np.random.default_rng(14)
    for q, v in random_states(robot, 20, seed=14):
        state = tasks_at(robot, tasks, q, v, rng)
        cmd = ctrl.compute(state, 1.3)
        assert cmd.diagnostics["rank_level2"] == (6 if momentum else 3)
        a, _, _, _ = constrained_dynamics(robot, state, tasks, cmd.tau)
        if momentum:
            got, ref = state.A_G @ a + state.dA_G @ state.v, tasks.com.hdot_ref
        else:
            got, ref = state.J_com @ a + state.com_drift, tasks.com.acc_ref
        np.testing.assert_allclose(got, ref, atol=1e-8 * max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize("posture", [False, True])
def test_regularised_angular_rows_keep_the_linear_rows_exact(robot, setup, posture):
    """momentum = true, ρ = 0.01 kg·m²: the linear momentum rate is exact (posture level on or
    off: its disturbance lies in the angular rows only); the angular rate is ḣ_ref − ρ F_2,ang
    (the soft row's KKT identity) without the posture level."""
    tasks, _ = setup
    rho = 0.01
    ctrl = OSCController()
    ctrl.reset(context_of(robot, tasks), tasks, {"momentum": True, "angular_regularization": rho, "posture": posture})
    rng = np.random.default_rng(15)
    for q, v in random_states(robot, 20, seed=15):
        state = tasks_at(robot, tasks, q, v, rng)
        cmd = ctrl.compute(state, 1.3)
        a, _, _, _ = constrained_dynamics(robot, state, tasks, cmd.tau)
        got, ref = state.A_G @ a + state.dA_G @ state.v, tasks.com.hdot_ref
        scale = max(1.0, np.abs(ref).max())
        np.testing.assert_allclose(got[:3], ref[:3], atol=1e-8 * scale)
        if not posture:
            np.testing.assert_allclose(got[3:], ref[3:] - rho * cmd.diagnostics["F_level2"][3:], atol=1e-8 * scale)


def test_lower_levels_do_not_disturb_higher_ones(robot, setup):
    """Dynamic consistency: τ_2 and τ_3 leave the hand accelerations and the wall force unchanged,
    and τ_3 leaves the CoM acceleration unchanged (1e-8)."""
    tasks, ctrl = setup
    rng = np.random.default_rng(15)
    for q, v in random_states(robot, 20, seed=15):
        state = tasks_at(robot, tasks, q, v, rng)
        tau1, tau2, tau3, _ = ctrl.torque_levels(state)
        assert np.abs(tau2).max() > 1e-6 and np.abs(tau3).max() > 1e-6    # both levels act
        a1, lam1, _, f1 = constrained_dynamics(robot, state, tasks, tau1)
        a12, _, _, f12 = constrained_dynamics(robot, state, tasks, tau1 + tau2)
        a123, _, _, f123 = constrained_dynamics(robot, state, tasks, tau1 + tau2 + tau3)
        for a, f in ((a12, f12), (a123, f123)):
            np.testing.assert_allclose(_hand_acc(tasks, a), _hand_acc(tasks, a1), atol=1e-8)
            np.testing.assert_allclose(f, f1, atol=1e-8)
        np.testing.assert_allclose(state.J_com @ a123, state.J_com @ a12, atol=1e-8)


def test_levels_are_torque_space_projections(robot, setup):
    """Without the wall force (free-space Khatib), the same algebra holds in the feet-only model."""
    tasks, _ = setup
    ctrl = OSCController()
    ctrl.reset(context_of(robot, tasks), tasks, {"predict_hand_force": False})
    rng = np.random.default_rng(16)
    S_saved = tasks.S_H.copy()
    tasks.S_H[:] = 0.0
    tasks.S_H_perp[:] = 1.0
    try:
        for q, v in random_states(robot, 10, seed=16):
            state = tasks_at(robot, tasks, q, v, rng)
            tau1, tau2, tau3, _ = ctrl.torque_levels(state)
            a, _, _, _ = constrained_dynamics(robot, state, tasks, tau1 + tau2 + tau3, wall=False)
            np.testing.assert_allclose(_hand_acc(tasks, a), tasks.hand_acc_ref, atol=1e-8 * max(1, np.abs(tasks.hand_acc_ref).max()))
    finally:
        tasks.S_H[:] = S_saved
        tasks.S_H_perp[:] = 1.0 - S_saved


def _with(tasks, **overrides):
    """Temporarily replace stacked task arrays (a degenerate task) and restore them."""
    class _Patch:
        def __enter__(self):
            self.saved = {k: getattr(tasks, k) for k in overrides}
            for k, val in overrides.items():
                setattr(tasks, k, val)

        def __exit__(self, *exc):
            for k, val in self.saved.items():
                setattr(tasks, k, val)
    return _Patch()


def test_degenerate_hand_task_and_lost_contact_rank_are_survived(robot, setup):
    """Both hand tasks on one point (Λ_1⁻¹ of rank 3) and both contacts on one foot (J_c of
    rank 6): finite torques, the damped inverse and the ranks recorded, no exception."""
    tasks, ctrl = setup
    sc = load_scenario("paper-wipe")
    state = tasks_at(robot, tasks, robot.configuration(sc.initial.joints), np.zeros(robot.nv),
                np.random.default_rng(0))
    J_H, d_H = tasks.hand_jacobian, tasks.hand_drift
    with _with(tasks, hand_jacobian=np.vstack([J_H[:3], J_H[:3]]), hand_drift=np.tile(d_H[:3], 2)):
        cmd = ctrl.compute(state, 1.3)
    assert np.all(np.isfinite(cmd.tau)) and np.abs(cmd.tau).max() < 1e3
    assert cmd.diagnostics["rank_hand"] == 3 and cmd.diagnostics["n_damped"] >= 1

    J_c, d_c, a_c = tasks.foot_jacobian, tasks.foot_drift, tasks.foot_acc_ref
    with _with(tasks, foot_jacobian=np.vstack([J_c[:6], J_c[:6]]), foot_drift=np.tile(d_c[:6], 2),
               foot_acc_ref=np.tile(a_c[:6], 2)):
        cmd = ctrl.compute(state, 1.3)
    assert np.all(np.isfinite(cmd.tau))
    assert cmd.diagnostics["rank_contact"] == 6 and cmd.diagnostics["n_damped"] >= 1
    assert cmd.diagnostics["rank_Phi"] == robot.nv - 6     # rank Φ* = nv − rank J_c


def test_config_is_strict(robot, setup):
    from wbc.errors import ConfigError
    tasks, _ = setup
    with pytest.raises(ConfigError, match="controllers.osc.*rcnd"):
        OSCController().reset(context_of(robot, tasks), tasks, {"rcnd": 1e-6})


@pytest.mark.slow
def test_momentum_level_survives_com_sway():
    """momentum = true with the soft angular rows (default ρ): com-sway completes with the CoM
    tracked as well as by the CoM level (measured 1.17 mm; exact angular rows diverge at 1.1 s)."""
    from tests.conftest import scenario_variant
    from wbc.runner import run

    r = run(scenario_variant("com-sway", lambda raw: raw.setdefault("controllers", {}).update(osc={"momentum": True})), "osc")
    assert r.status == "ok", r.reason
    assert r.summary["com_err_max"] < 3e-3
    assert r.summary["dq_absmax_final"] < 0.05
