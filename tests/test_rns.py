"""RNS controller: the algebra of eqs. (2)-(13) at random states, and the sign proof in MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from controllers.rns import RNSController
from tests.conftest import context_of, random_states, scenario_tasks, scenario_variant, tasks_at
from wbc.runner import Run, run


@pytest.fixture(scope="module")
def setup(robot):
    sc, _, tasks = scenario_tasks(robot, "paper-wipe")
    ctrl = RNSController()
    ctrl.reset(context_of(robot, tasks), tasks, {})
    return sc, tasks, ctrl



def _end_link_wrenches(cmd):
    """(f_FH, m_F) of eq. (10) from the controller's diagnostics: forces at [feet, hands], foot moments."""
    feet = cmd.diagnostics["foot_wrench_ref"].reshape(-1, 6)
    return np.concatenate([feet[:, :3].ravel(), cmd.diagnostics["hand_force_ref"]]), feet[:, 3:].ravel()


def test_internal_forces_do_not_disturb_the_base(robot, setup):
    _, tasks, ctrl = setup
    rng = np.random.default_rng(5)
    for q, v in random_states(robot, 20, seed=5):
        state = tasks_at(robot, tasks, q, v, rng)
        P = ctrl.pose_matrices(state)
        _, N, W = ctrl.decomposition(P)
        base_map = np.hstack([P, ctrl.P_Fm])                         # [P_FHf P_Fm]
        assert np.abs(base_map @ W).max() < 1e-10
        E = ctrl.null_space_basis(P)
        assert np.allclose(E.T @ E, np.eye(6), atol=1e-12)              # orthonormal basis
        assert np.abs(P @ E).max() < 1e-12
        np.testing.assert_allclose(N, E @ E.T, atol=1e-12)               # N stands in for E


def test_projector_form_equals_the_literal_E_form(robot, setup):
    """Eqs. (10)-(11) with the SVD basis E give the same wrenches as the N = E Eᵀ form used."""
    _, tasks, ctrl = setup
    rng = np.random.default_rng(4)
    for q, v in random_states(robot, 20, seed=4):
        state = tasks_at(robot, tasks, q, v, rng)
        cmd = ctrl.compute(state, 1.3)
        P = ctrl.pose_matrices(state)
        P_pinv = np.linalg.pinv(P)
        E = ctrl.null_space_basis(P)
        W = np.block([[E, -P_pinv @ ctrl.P_Fm], [np.zeros((6, 6)), np.eye(6)]])
        f_base = np.concatenate([P_pinv @ cmd.diagnostics["F_imp"], np.zeros(6)])
        target = cmd.diagnostics["hand_force_ref"]
        x = np.linalg.pinv(W[6:12]) @ (target - f_base[6:12])
        literal = f_base + W @ x
        ours = np.concatenate(_end_link_wrenches(cmd))
        np.testing.assert_allclose(ours, literal, atol=1e-9)
        np.testing.assert_allclose(cmd.diagnostics["f_I"], E @ x[:6], atol=1e-9)


def test_wrenches_sum_to_F_imp_and_hand_rows_are_exact(robot, setup):
    _, tasks, ctrl = setup
    rng = np.random.default_rng(6)
    for q, v in random_states(robot, 20, seed=6):
        state = tasks_at(robot, tasks, q, v, rng)
        cmd = ctrl.compute(state, 1.3)
        F_imp = cmd.diagnostics["F_imp"]
        P = ctrl.pose_matrices(state)
        f_FH, m_F = _end_link_wrenches(cmd)
        np.testing.assert_allclose(P @ f_FH + ctrl.P_Fm @ m_F, F_imp, atol=1e-9)
        # hand rows: exactly the requested −(S_H f_ref + S_H⊥ M_H v̇_ref − S_H M_H D v_H)
        M_H = ctrl.hand_inertia(state)
        S, Sp = tasks.S_H, tasks.S_H_perp
        want = -(S * tasks.hand_force_ref + Sp * (M_H @ tasks.hand_acc_ref)
                 - S * (M_H @ (tasks.hand_force_damping * tasks.hand_velocity)))
        np.testing.assert_allclose(cmd.diagnostics["hand_force_ref"], want, atol=1e-9)


def test_momentum_about_base_equals_mujoco(robot, setup, mj_model, bridge):
    _, tasks, ctrl = setup
    base = mj_model.body(robot.description.base_body).id
    for q, v in random_states(robot, 20, seed=7):
        state = robot.update(q, v)
        M_BBl, C_B, H, r_bc, _ = ctrl.momentum_map(state)
        d = mujoco.MjData(mj_model)
        d.qpos[:], d.qvel[:] = bridge.q_to_mj(q), bridge.v_to_mj(q, v)
        mujoco.mj_forward(mj_model, d)
        mujoco.mj_subtreeVel(mj_model, d)
        p = mj_model.body_subtreemass[base] * d.subtree_linvel[base]
        l_b = d.subtree_angmom[base] + np.cross(d.subtree_com[base] - d.xpos[base], p)
        np.testing.assert_allclose(M_BBl @ v, np.concatenate([p, l_b]), atol=1e-12)
        np.testing.assert_allclose(H, M_BBl @ v, atol=1e-12)


def test_momentum_rate_drift_is_exact(robot, setup):
    """C_B = d/dt(M_BBl) v: compare with a central difference of M_BBl v along the motion."""
    import pinocchio as pin
    _, _, ctrl = setup
    eps = 1e-6
    for q, v in random_states(robot, 10, seed=8):
        C_B = ctrl.momentum_map(robot.update(q, v))[1]
        Hp = ctrl.momentum_map(robot.update(pin.integrate(robot.model, q, eps * v), v))[2]
        Hm = ctrl.momentum_map(robot.update(pin.integrate(robot.model, q, -eps * v), v))[2]
        np.testing.assert_allclose(C_B, (Hp - Hm) / (2 * eps), atol=1e-6)


def test_accelerations_realise_the_momentum_rate(robot, setup):
    _, tasks, ctrl = setup
    rng = np.random.default_rng(9)
    for q, v in random_states(robot, 10, seed=9):
        state = tasks_at(robot, tasks, q, v, rng)
        M_BBl, C_B, _, r_bc, rd_bc = ctrl.momentum_map(state)
        Hdot = ctrl.momentum_rate_ref(state, r_bc, rd_bc)
        vdot, Hdot_cmd = ctrl.accelerations(state, M_BBl, Hdot, C_B)
        np.testing.assert_allclose(M_BBl @ vdot + C_B, Hdot, atol=1e-9)
        np.testing.assert_array_equal(Hdot_cmd, Hdot)
        np.testing.assert_allclose(vdot, np.linalg.pinv(M_BBl) @ (Hdot - C_B), atol=1e-9)


def test_sign_commanded_hand_acceleration_is_realised_in_mujoco():
    """Left hand held, right hand free with a pure feed-forward z motion: over 50 ms the hand
    moves the commanded way, displacement within 10 % (docs/paper-reading.md, eq. 11)."""
    def mutate(raw):
        raw["duration"] = 0.05
        raw["wall"] = {"kind": "none"}
        raw.pop("switch", None)
        raw["tasks"]["hands"]["right_hand"] = {
            "kp": 0.0, "kd": 0.0, "position": {"z": [{"kind": "quintic", "until": 0.05, "to": 0.001}]}}
    sc = scenario_variant("paper-wipe", mutate)
    r = run(sc, "rns")
    assert r.status == "ok"
    dz = r.log["right_hand.pos_z"].iloc[-1] - r.log["right_hand.pos_z"].iloc[0]
    dz_cmd = r.log["right_hand.pos_des_z"].iloc[-1] - r.log["right_hand.pos_des_z"].iloc[0]
    assert dz_cmd == pytest.approx(0.001)
    assert dz > 0
    assert dz == pytest.approx(dz_cmd, rel=0.10)
    lateral = np.hypot(r.log["right_hand.pos_x"].iloc[-1] - r.log["right_hand.pos_x"].iloc[0],
                       r.log["right_hand.pos_y"].iloc[-1] - r.log["right_hand.pos_y"].iloc[0])
    assert lateral < 0.2 * dz


def test_switch_changes_the_law_at_the_scenario_time():
    def mutate(raw):
        raw["duration"] = 0.2
        raw["switch"]["time"] = 0.1
        for key in ("position", "force"):
            raw["tasks"]["hands"]["right_hand"].pop(key)
    r = Run(scenario_variant("paper-wipe", mutate), "rns").execute()
    sw = r.log["diag.switched"].to_numpy()
    t = r.log["t"].to_numpy()
    assert (sw[t < 0.1 - 1e-9] == 0).all() and (sw[t >= 0.1 - 1e-9] == 1).all()
