"""RNS controller: the algebra of eqs. (2)-(13) at random states, and the sign proof in MuJoCo."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from wbc.controllers.rns import RNSController
from tests.conftest import context_of, execute_timing_compute, fresh_controller_command, random_states, scenario_tasks, scenario_variant, tasks_at
from tests.conftest import median_us as _median_us
from wbc.sim.runner import Run, run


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


def _null_space_basis(P_FHf):
    """E of eq. (10): an orthonormal basis of N(P_FHf) (12 × 6, by SVD; docs/paper-reading.md)."""
    return np.linalg.svd(P_FHf)[2][P_FHf.shape[0]:].T


def test_internal_forces_do_not_disturb_the_base(robot, setup):
    _, tasks, ctrl = setup
    rng = np.random.default_rng(5)
    for q, v in random_states(robot, 20, seed=5):
        state = tasks_at(robot, tasks, q, v, rng)
        P = ctrl.pose_matrices(state)
        _, N, W = ctrl.decomposition(P)
        base_map = np.hstack([P, ctrl.P_Fm])                         # [P_FHf P_Fm]
        assert np.abs(base_map @ W).max() < 1e-10
        E = _null_space_basis(P)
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
        E = _null_space_basis(P)
        W = np.block([[E, -P_pinv @ ctrl.P_Fm], [np.zeros((6, 6)), np.eye(6)]])
        f_base = np.concatenate([P_pinv @ cmd.diagnostics["F_imp"], np.zeros(6)])
        target = cmd.diagnostics["hand_force_ref"]
        x = np.linalg.pinv(W[6:12]) @ (target - f_base[6:12])
        literal = f_base + W @ x
        ours = np.concatenate(_end_link_wrenches(cmd))
        np.testing.assert_allclose(ours, literal, atol=1e-9)
        np.testing.assert_allclose(cmd.diagnostics["f_I"], E @ x[:6], atol=1e-9)


def test_wrenches_sum_to_F_imp(robot, setup):
    _, tasks, ctrl = setup
    rng = np.random.default_rng(6)
    for q, v in random_states(robot, 20, seed=6):
        state = tasks_at(robot, tasks, q, v, rng)
        cmd = ctrl.compute(state, 1.3)
        F_imp = cmd.diagnostics["F_imp"]
        P = ctrl.pose_matrices(state)
        f_FH, m_F = _end_link_wrenches(cmd)
        np.testing.assert_allclose(P @ f_FH + ctrl.P_Fm @ m_F, F_imp, atol=1e-9)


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


def test_structured_kernels_equal_the_literal_products_bit_for_bit(robot, setup):
    """P_FHf written through index maps, W's moment block and the per-foot wrench order are the
    literal products of eq. (10), bit for bit (not merely close): the speed work changes no number."""
    import pinocchio as pin
    _, tasks, ctrl = setup
    rng = np.random.default_rng(12)
    for q, v in random_states(robot, 10, seed=12):
        state = tasks_at(robot, tasks, q, v, rng)
        P = ctrl.pose_matrices(state)
        r = np.vstack([state.foot_pos, state.hand_pos]) - state.p_base
        literal = np.vstack([np.hstack([np.eye(3)] * len(r)), np.hstack([pin.skew(x) for x in r])])
        assert np.array_equal(P, literal)
        P_pinv, N, W = ctrl.decomposition(P)
        n = ctrl.n_fh
        assert np.array_equal(W[:n, n:], -P_pinv @ ctrl.P_Fm)
        assert np.array_equal(W[:n, :n], N) and np.array_equal(W[n:, n:], ctrl.U) and not W[n:, :n].any()
        s = ctrl.solve(state)
        w, nf = s.wrenches, ctrl.nf
        assert np.array_equal(s.F_F, np.hstack([w[:3 * nf].reshape(nf, 3), w[n:].reshape(nf, 3)]).ravel())
        # a second evaluation at this state reuses the state-only matrices: same bits as from scratch
        Hdot = s.Hdot + rng.normal(size=6)
        again = ctrl.end_link_wrenches(state, s, Hdot)
        scratch = ctrl.end_link_wrenches(state, dataclasses.replace(s, geometry=None), Hdot)
        assert again.geometry is s.geometry and scratch.geometry is not s.geometry
        for key in ("F_imp", "wrenches", "F_F", "f_H", "internal", "N", "P_FHf"):
            assert np.array_equal(getattr(again, key), getattr(scratch, key)), key


@pytest.mark.bench
def test_bench_rns_compute(benchmark, capsys):
    """``rns`` compute on paper-wipe (HOAP-2): timed inside the closed-loop run over 0-2.5 s (CPU
    caches shared with the plant, tasks and recorder, as in ``wbc run``), then at the run's last
    state (hand on the wall, pushing) in a loop, each call on a freshly updated RobotState (its
    per-step factorisations cold), as a ratio to ``mj_step`` timed in the same process, with the
    time of each group of equations; run with ``--benchmark-enable``. What is timed must be the real
    computation: the run completes and the timed compute gives the τ of a new controller at the
    same state."""
    if benchmark.disabled:
        pytest.skip("benchmark: run with --benchmark-enable")
    T, n = 2.5, 3000
    run = Run(dataclasses.replace(scenario_variant("paper-wipe", lambda raw: None), duration=T), "rns")
    robot, tasks, ctrl = run.robot, run.tasks, run.controller
    result, loop_us = execute_timing_compute(run)
    control_us = result.log["time_control_us"].to_numpy()[1:]
    q, v = run.plant.state()
    state = robot.update(q, v, T)
    tasks.update(T, state)

    def fresh():
        robot.update(q, v, T)
    m, d = run.plant.model, run.plant.data
    for _ in range(200):
        mujoco.mj_step(m, d)
        fresh()
        ctrl.compute(state, T)
    mj, mj99 = _median_us(lambda: mujoco.mj_step(m, d), n)
    med, p99 = _median_us(lambda: ctrl.compute(state, T), n, fresh)
    s = ctrl.solve(state)
    P = ctrl.pose_matrices(state)
    _, _, W = ctrl.decomposition(P)
    M_H = ctrl.hand_inertia(state)
    parts = {
        "(2)-(3) momentum map": lambda: ctrl.momentum_map(state),
        "(8)-(9) momentum rate": lambda: ctrl.momentum_rate_ref(state, s.r_bc, s.rd_bc, s.offset),
        "(5) accelerations": lambda: ctrl.accelerations(state, s.M_BBl, s.Hdot_ref, s.C_B),
        "(10) P_FHf": lambda: ctrl.pose_matrices(state),
        "(10) P+, N, W": lambda: ctrl.decomposition(P),
        "(11) M_H": lambda: ctrl.hand_inertia(state),
        "(11) hand targets": lambda: ctrl.hand_force_targets(state, M_H),
        "(11) internal forces": lambda: ctrl.internal_forces(W, s.wrenches, s.f_H),   # (timing only)
        "(12) torques": lambda: ctrl.torques(state, s.vdot_ref, s.F_F, s.f_H, False),
    }
    split = {k: _median_us(f, n // 3, fresh)[0] for k, f in parts.items()}
    with capsys.disabled():
        print(f"\nrns compute, paper-wipe (nv = {robot.nv}), mj_step median {mj:.1f} us (p99 {mj99:.1f}):"
              f"\n  in the run 0-{T:g} s: median {np.median(loop_us):.1f} us (p99 {np.percentile(loop_us, 99):.1f})"
              f" = {np.median(loop_us) / mj:.2f} x mj_step; control step (tasks + compute) median"
              f" {np.median(control_us):.1f} us = {np.median(control_us) / mj:.2f} x mj_step"
              f"\n  in a loop at {T:g} s: median {med:.1f} us (p99 {p99:.1f}) = {med / mj:.2f} x mj_step\n  kernels [us]: "
              + ", ".join(f"{k} {t:.1f}" for k, t in split.items())
              + f"; rest (calls, dicts, diagnostics) {med - sum(split.values()):.1f}")
    benchmark.pedantic(lambda: ctrl.compute(state, T), setup=fresh, rounds=n, warmup_rounds=50, iterations=1)
    assert result.status == "ok", result.reason
    fresh()
    np.testing.assert_allclose(np.array(ctrl.compute(state, T).tau), fresh_controller_command(run, state, T),
                               rtol=1e-10, atol=1e-12)
