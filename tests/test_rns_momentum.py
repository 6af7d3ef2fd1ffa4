"""Eq. (5) beyond the paper (inertia metric, soft angular rows) and the joint-torque rows of the
rns-ns foot QP, at random states (docs/rns.md)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from wbc.controllers.rns import RNSController
from wbc.controllers.rns_ns import QP_STATUS, RNSNullSpaceController
from tests.conftest import (
    context_of,
    near_stance,
    random_states,
    scenario_tasks,
    scenario_variant,
    tasks_at,
)
from wbc.errors import ConfigError


@pytest.fixture(scope="module")
def wipe(robot):
    return scenario_tasks(robot, "paper-wipe")


def _rns(robot, tasks, **config):
    c = RNSController()
    c.reset(context_of(robot, tasks), tasks, config)
    return c


def _momentum(ctrl, state):
    M_BBl, C_B, _, r_bc, rd_bc = ctrl.momentum_map(state)
    return M_BBl, C_B, ctrl.momentum_rate_ref(state, r_bc, rd_bc)


def test_inertia_metric_solution_is_exact_and_least_kinetic_energy(robot, wipe):
    """momentum_metric = inertia: M_BBl v̇ + C_B = Ḣ_ref to 1e-10, and v̇ equals the M-metric
    minimum-norm solution computed independently (M^½ coordinates, numpy pinv)."""
    _, _, tasks = wipe
    ctrl = _rns(robot, tasks, momentum_metric="inertia")
    rng = np.random.default_rng(31)
    for q, v in random_states(robot, 20, seed=31):
        state = tasks_at(robot, tasks, q, v, rng)
        M_BBl, C_B, Hdot = _momentum(ctrl, state)
        vdot, Hdot_cmd = ctrl.accelerations(state, M_BBl, Hdot, C_B)
        r = Hdot - C_B
        np.testing.assert_allclose(M_BBl @ vdot, r, rtol=0, atol=1e-10 * max(1.0, np.abs(r).max()))
        np.testing.assert_array_equal(Hdot_cmd, Hdot)
        w, V = np.linalg.eigh(state.M)
        M_mhalf = (V / np.sqrt(w)) @ V.T                                   # M^-½
        want = M_mhalf @ np.linalg.pinv(M_BBl @ M_mhalf) @ r
        np.testing.assert_allclose(vdot, want, rtol=0, atol=1e-9 * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize("metric", ["euclidean", "inertia"])
def test_soft_angular_rows_solve_their_kkt_system(robot, wipe, metric):
    """ρ > 0: the linear rows are exact (1e-10), the returned Ḣ* is what v̇ realises,
    M_BBl v̇ + C_B = Ḣ* (1e-10), and v̇ is the minimiser of ½‖v̇‖²_W + ‖l̇ − l̇_ref‖²/(2ρ) s.t. the
    linear rows (an independent KKT solve)."""
    _, _, tasks = wipe
    rho = 0.01
    ctrl = _rns(robot, tasks, momentum_metric=metric, angular_regularization=rho)
    rng = np.random.default_rng(32)
    for q, v in random_states(robot, 20, seed=32):
        state = tasks_at(robot, tasks, q, v, rng)
        M_BBl, C_B, Hdot = _momentum(ctrl, state)
        vdot, Hdot_cmd = ctrl.accelerations(state, M_BBl, Hdot, C_B)
        r = Hdot - C_B
        tol = 1e-10 * max(1.0, np.abs(r).max())
        np.testing.assert_allclose(M_BBl[:3] @ vdot, r[:3], rtol=0, atol=tol)
        np.testing.assert_allclose(M_BBl @ vdot + C_B, Hdot_cmd, rtol=0, atol=tol)
        W = state.M if metric == "inertia" else np.eye(robot.nv)
        La, Ll = M_BBl[3:], M_BBl[:3]
        K = np.block([[W + La.T @ La / rho, Ll.T], [Ll, np.zeros((3, 3))]])
        x = np.linalg.solve(K, np.concatenate([La.T @ r[3:] / rho, r[:3]]))
        np.testing.assert_allclose(vdot, x[:robot.nv], rtol=0, atol=1e-8 * max(1.0, np.abs(x).max()))


def test_stacked_solve_with_soft_angular_rows(robot, wipe):
    """rns-ns, ρ = 0.01: feet, hands and linear momentum rows of A v̇ = b exact (1e-10); the
    commanded Ḣ* (diagnostic Hdot_cmd) is M_BBl v̇_ref + C_B, and the wrenches sum to F_imp of Ḣ*."""
    _, _, tasks = wipe
    ns = RNSNullSpaceController()
    ns.reset(context_of(robot, tasks), tasks, {"angular_regularization": 0.01, "force_slack": False, "momentum_slack": False})
    rng = np.random.default_rng(33)     # the task slack of binding torque limits is tested below
    nF = 6 * ns.nf
    for q, v in random_states(robot, 20, seed=33):
        state = tasks_at(robot, tasks, q, v, rng)
        s = ns.rns.solve(state)
        vdot = ns.reference_acceleration(state, s)
        b = np.concatenate([tasks.stacked("contact").acc_ref - tasks.stacked("contact").drift, s.Hdot_ref - s.C_B, -tasks.stacked("hand").drift])
        res = ns.task_map(s.M_BBl) @ vdot - b
        keep = np.r_[0:nF + 3, nF + 6:len(b)]
        assert np.abs(res[keep]).max() < 1e-10 * max(1.0, np.abs(b).max())
        cmd = ns.compute(state, 1.3)
        np.testing.assert_allclose(cmd.diagnostics["Hdot_cmd"], s.M_BBl @ vdot + s.C_B, rtol=0, atol=1e-10)
        s2 = ns.rns.end_link_wrenches(state, s, cmd.diagnostics["Hdot_cmd"])
        np.testing.assert_allclose(cmd.diagnostics["F_imp"], s2.F_imp, rtol=0, atol=1e-12)


def test_bad_momentum_config_is_one_line(robot, wipe):
    _, _, tasks = wipe
    with pytest.raises(ConfigError, match="momentum_metric"):
        _rns(robot, tasks, momentum_metric="kinetic")
    with pytest.raises(ConfigError, match="angular_regularization"):
        RNSNullSpaceController().reset(context_of(robot, tasks), tasks, {"angular_regularization": -1.0})


# -- joint torque limits in the foot QP ------------------------------------------------------------
def _limited(robot, limit):
    sc = scenario_variant("torque-limits", lambda raw: raw.update(torque_limit=limit))
    return scenario_tasks(robot, sc)


def _wall_states(robot, q0, tasks, n, seed):
    """Stance states pushing the wall (t in the push phase, measured force = desired), arms perturbed."""
    for q, v, t in near_stance(robot, q0, n, seed, t_range=(1.0, 3.0)):
        state = robot.update(q, v, t)
        tasks.set_measured_forces(np.array([tasks.of_kind("hand")[0].desired(t)[3], np.zeros(3)]))
        tasks.update(t, state)
        yield state, t


def test_torque_rows_are_exact_and_respected(robot):
    """Limit 1.25 N·m (binds at the knees while pushing), internal forces only (no task slack):
    whenever the QP redistributes, the torque the controller commands equals eq. (12) evaluated
    directly with its foot wrenches (1e-9), |τ| ≤ τ_max, and the wrenches still sum to F_imp
    (1e-9); some states bind."""
    _, q0, tasks = _limited(robot, 1.25)
    ns = RNSNullSpaceController()
    ns.reset(context_of(robot, tasks), tasks, {"force_slack": False, "momentum_slack": False})
    np.testing.assert_array_equal(ns.tau_max, np.full(robot.nj, 1.25))
    seen = 0
    for state, t in _wall_states(robot, q0, tasks, 30, seed=34):
        s = ns.rns.solve(state)
        vdot = ns.reference_acceleration(state, s)
        if ns.config.angular_regularization:
            s = ns.rns.end_link_wrenches(state, s, s.M_BBl @ vdot + s.C_B)
        F, _, tau, (status, *_rest) = ns.distribute_feet(state, s, vdot)
        direct = ns.rns.torques(state, vdot, F, s.f_H, False)                   # eq. (12)
        np.testing.assert_allclose(tau, direct, rtol=0, atol=1e-9)
        cmd = ns.compute(state, t)
        np.testing.assert_allclose(cmd.tau, direct, rtol=0, atol=1e-9)
        if status == QP_STATUS["redistributed"]:
            tau_mn = ns.rns.torques(state, vdot, s.F_F, s.f_H, False)
            seen += np.abs(tau_mn).max() > 1.25
            assert np.abs(tau).max() <= 1.25 + 1e-7
            assert cmd.diagnostics["torque_excess"] <= 1e-7
        P = ns.rns.pose_matrices(state)
        Fr = F.reshape(ns.nf, 6)
        np.testing.assert_allclose(P @ np.concatenate([Fr[:, :3].ravel(), s.f_H]) + ns.rns.P_Fm @ Fr[:, 3:].ravel(),
                                   s.F_imp, rtol=0, atol=1e-9)
    assert seen >= 3, seen


def test_no_binding_limit_keeps_the_min_norm_wrenches(robot, wipe):
    """9 N·m (paper-wipe): no torque row binds, the foot wrenches are the minimum-norm ones of
    rns with the same Ḣ* (1e-9) and the QP is not called."""
    _, q0, tasks = wipe
    ns = RNSNullSpaceController()
    ns.reset(context_of(robot, tasks), tasks, {})
    for state, t in _wall_states(robot, q0, tasks, 20, seed=35):
        s = ns.rns.solve(state)
        vdot = ns.reference_acceleration(state, s)
        s = ns.rns.end_link_wrenches(state, s, s.M_BBl @ vdot + s.C_B)
        cmd = ns.compute(state, t)
        assert cmd.diagnostics["foot_qp_status"] == QP_STATUS["min-norm admissible"]
        np.testing.assert_allclose(cmd.diagnostics["foot_wrench_ref"], s.F_F, rtol=0, atol=1e-9)
        assert cmd.diagnostics["torque_excess"] < 0


def test_cone_rows_alone_without_torque_rows(robot):
    """torque_rows = false on a μ = 0.15 floor: the QP redistributes for the cone alone and the
    commanded torque is still eq. (12) of the commanded wrenches (1e-9)."""
    sc = scenario_variant("paper-wipe", lambda raw: raw["feet"].update(friction=0.15))
    _, q0, tasks = scenario_tasks(robot, sc)
    ns = RNSNullSpaceController()
    ns.reset(context_of(robot, tasks), tasks, {"torque_rows": False})
    statuses = set()
    for state, t in _wall_states(robot, q0, tasks, 20, seed=36):
        cmd = ns.compute(state, t)
        statuses.add(int(cmd.diagnostics["foot_qp_status"]))
        s = ns.rns.solve(state)
        vdot = ns.reference_acceleration(state, s)
        direct = ns.rns.torques(state, vdot, cmd.diagnostics["foot_wrench_ref"], cmd.diagnostics["hand_force_ref"], False)
        np.testing.assert_allclose(cmd.tau, direct, rtol=0, atol=1e-9)
    assert QP_STATUS["redistributed"] in statuses, statuses


def test_task_slack_is_exact_and_only_shrinks_the_push(robot):
    """Limit 1.1 N·m while pushing: where no internal force meets the limits, the hand force axis
    (σ) and the linear momentum rate (δ, about the CoM) are relaxed. Checked against the chain
    evaluated independently at Ḣ_ref + [δ; r_bc × δ]: the commanded τ is eq. (12) of the relaxed
    v̇_ref and the commanded wrenches (1e-9), the wrenches sum to its F_imp with the relaxed hand
    force (1e-9), |τ| ≤ τ_max (1e-7 relative), σ only shrinks the push, and the step is counted."""
    limit = 1.1
    _, q0, tasks = _limited(robot, limit)
    ns = RNSNullSpaceController()
    ns.reset(context_of(robot, tasks), tasks, {})
    k_s = len(ns.slack_rows)
    assert k_s == 1
    seen = 0
    for state, t in _wall_states(robot, q0, tasks, 30, seed=37):
        before = ns.counts["task_slack"]
        cmd = ns.compute(state, t)
        d = cmd.diagnostics
        if d["foot_qp_status"] != QP_STATUS["tasks relaxed"]:
            continue
        seen += 1
        assert ns.counts["task_slack"] == before + 1 and d["task_slack_count"] >= 1
        s = ns.rns.solve(state)
        vdot = ns.reference_acceleration(state, s)
        s = ns.rns.end_link_wrenches(state, s, s.M_BBl @ vdot + s.C_B)
        F, f_H, tau, (_, _, _, _, slack) = ns.distribute_feet(state, s, vdot)
        np.testing.assert_allclose(cmd.tau, tau, rtol=0, atol=1e-7)          # same QP, solved again
        sigma, delta = slack[0][:k_s], slack[0][k_s:]
        assert abs(sigma).max(initial=0) == pytest.approx(d["hand_force_slack"])
        f0 = s.f_H[ns.slack_rows]                                        # σ shrinks |f| towards 0
        assert np.all(-np.sign(f0) * sigma >= -1e-9) and np.all(np.abs(sigma) <= np.abs(f0) + 1e-9)
        Hr = s.Hdot_ref.copy()                                             # the relaxed chain
        Hr[:3] += delta
        Hr[3:] += np.cross(s.r_bc, delta)
        v0, _ = ns.rns.accelerations(state, s.M_BBl, Hr, s.C_B)
        s2 = replace(s, Hdot_ref=Hr, vdot_ref=v0)
        vdot2 = ns.reference_acceleration(state, s2)
        s2 = ns.rns.end_link_wrenches(state, s2, s.M_BBl @ vdot2 + s.C_B)
        np.testing.assert_allclose(d["F_imp"], s2.F_imp, rtol=0, atol=1e-9)
        f_H2 = s2.f_H.copy()
        f_H2[ns.slack_rows] += sigma
        np.testing.assert_allclose(f_H, f_H2, rtol=0, atol=1e-9)
        np.testing.assert_allclose(tau, ns.rns.torques(state, vdot2, F, f_H, False), rtol=0, atol=1e-9)   # eq. (12)
        P = ns.rns.pose_matrices(state)
        Fr = F.reshape(ns.nf, 6)
        np.testing.assert_allclose(P @ np.concatenate([Fr[:, :3].ravel(), f_H]) + ns.rns.P_Fm @ Fr[:, 3:].ravel(),
                                   s2.F_imp, rtol=0, atol=1e-9)
        assert np.abs(tau).max() <= limit * (1 + 1e-7)
    assert seen >= 3, seen


def test_no_binding_limit_means_no_task_slack(robot, wipe):
    """9 N·m (paper-wipe): no slack is used (0 N, not counted) and τ is eq. (12) of the minimum-norm
    wrenches of (10)-(11) with Ḣ* (1e-9)."""
    _, q0, tasks = wipe
    ns = RNSNullSpaceController()
    ns.reset(context_of(robot, tasks), tasks, {})
    for state, t in _wall_states(robot, q0, tasks, 20, seed=38):
        cmd = ns.compute(state, t)
        d = cmd.diagnostics
        assert d["hand_force_slack"] == 0.0 and d["momentum_slack"] == 0.0 and d["task_slack_count"] == 0.0
        s = ns.rns.solve(state)
        vdot = ns.reference_acceleration(state, s)
        s = ns.rns.end_link_wrenches(state, s, s.M_BBl @ vdot + s.C_B)
        np.testing.assert_allclose(cmd.tau, ns.rns.torques(state, vdot, s.F_F, s.f_H, False), rtol=0, atol=1e-9)
        np.testing.assert_allclose(d["hand_force_ref"], s.f_H, rtol=0, atol=1e-9)


@pytest.mark.slow
def test_torque_limits_completes_within_the_limits():
    """torque-limits (every motor ±1.3 N·m): rns-ns completes, the commanded torques (logged tau.*)
    stay within the limit at every step (1e-6 relative), the task slack is used and counted, and no
    step is left without an admissible distribution."""
    from wbc.sim.runner import run

    r = run("torque-limits", "rns-ns")
    assert r.status == "ok", r.summary.get("reason")
    tau = r.log[[c for c in r.log.columns if c.startswith("tau.")]].to_numpy()
    assert len(tau) >= 9999 and np.abs(tau).max() <= 1.3 * (1 + 1e-6)
    assert r.summary["task_slack_count"] > 0 and r.summary["foot_qp_infeasible_count"] == 0
    assert r.summary["foot_qp_failed_count"] == 0
