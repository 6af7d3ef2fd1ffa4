"""rns-ns: the null-space terms and the foot force distribution at random states, the contact
wrench cone against its definition, MuJoCo's response to the null-space torque, and the closed
loop against the faithful rns on paper-wipe."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import quadprog
from scipy.optimize import linprog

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
from wbc.tasks.contact_wrench import foot_support
from wbc.sim.plant import Plant, sole_wrenches
from wbc.sim.runner import run
from wbc.scenario import load_scenario

GAINS = {"null_kd": 10.0, "null_kp": 25.0}


def _foot_wrenches(plant):
    """Wrench on each sole from the world (nf, 6) at the plant's current MuJoCo data: the feet's
    constraint forces solved through their Jacobians (:func:`wbc.sim.plant.sole_wrenches`)."""
    nf = len(plant.foot_sites)
    qfrc, jac = np.zeros((nf, 6)), np.zeros((nf, 6, 6))
    plant.foot_constraint_terms(qfrc, jac)
    return sole_wrenches(qfrc, jac)


def _controller(tasks, robot, **config):
    """rns-ns with exact angular-momentum rows (ρ = 0) unless ``config`` says otherwise: the
    null-space identities below are those of the exact stacked solve; ρ > 0 has its own tests."""
    config.setdefault("angular_regularization", 0.0)
    c = RNSNullSpaceController()
    c.reset(context_of(robot, tasks), tasks, config)
    return c


@pytest.fixture(scope="module")
def wipe(robot):
    return scenario_tasks(robot, "paper-wipe")


@pytest.fixture(scope="module")
def slippery(robot):
    """paper-wipe with the controllers' friction coefficient μ = 0.15 (the lowmu scenario's)."""
    return scenario_tasks(robot, scenario_variant("paper-wipe", lambda raw: raw["feet"].update(friction=0.15)))



def _wrench_sum(ctrl, state, cmd):
    """P_FHf f_FH + P_Fm m_F of the commanded end-link wrenches (eq. 10): what the base receives."""
    feet = cmd.diagnostics["foot_wrench_ref"].reshape(-1, 6)
    f_FH = np.concatenate([feet[:, :3].ravel(), cmd.diagnostics["hand_force_ref"]])
    return ctrl.rns.pose_matrices(state) @ f_FH + ctrl.rns.P_Fm @ feet[:, 3:].ravel()


def _selectors(nf, nh):
    """Sf: per-foot [f; m] (6 nf) -> f_FH (3 (nf + nh), hands 0); Sm: per-foot [f; m] -> m_F (3 nf)."""
    Sf = np.zeros((3 * (nf + nh), 6 * nf))
    Sm = np.zeros((3 * nf, 6 * nf))
    for i in range(nf):
        Sf[3 * i:3 * i + 3, 6 * i:6 * i + 3] = np.eye(3)
        Sm[3 * i:3 * i + 3, 6 * i + 3:6 * i + 6] = np.eye(3)
    return Sf, Sm


def _generators(mu, half_size, margin, faces=4):
    """Columns = the wrenches [f; m] (sole axes) of the corner-contact pyramid edges: the definition
    of the contact wrench cone, independent of the qhull face representation."""
    X, Y = half_size[0] - margin, half_size[1] - margin
    phi = 2 * np.pi * np.arange(faces) / faces
    cols = []
    for p in ((X, Y, 0.0), (X, -Y, 0.0), (-X, Y, 0.0), (-X, -Y, 0.0)):
        for a in phi:
            f = np.array([mu * np.cos(a), mu * np.sin(a), 1.0])
            cols.append(np.concatenate([f, np.cross(p, f)]))
    return np.array(cols).T


def _lp_admissible(ns, state, s) -> bool:
    """Is there a foot wrench set, with the hands' rows fixed, that sums to F_imp and that corner
    forces inside their pyramids can exert (f'_z ≥ f_min)? An LP on the cone generators."""
    foot = ns.tasks.of_kind("contact")[0]
    G = _generators(foot.mu, foot.half_size, ns.config.cop_margin)
    nf, k = ns.nf, G.shape[1]
    B = np.zeros((6 * nf, k * nf))                                         # λ -> per-foot world wrenches
    for i in range(nf):
        R = state.foot_rot[i]
        B[6 * i:6 * i + 6, k * i:k * (i + 1)] = np.vstack([R @ G[:3], R @ G[3:]])
    Sf, Sm = _selectors(nf, ns.nh)
    P = ns.rns.pose_matrices(state)
    A_eq = np.hstack([P[:, :3 * nf], ns.rns.P_Fm]) @ np.vstack([Sf[:3 * nf], Sm]) @ B
    b_eq = s.F_imp - P[:, 3 * nf:] @ s.f_H
    A_ub = -np.kron(np.eye(nf), np.ones(k))                               # f'_z = Σλ ≥ f_min per foot
    b_ub = -ns.config.min_normal_force * np.ones(nf)
    lp = linprog(np.zeros(A_eq.shape[1]), A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=(0, None),
                 method="highs")
    assert lp.status in (0, 2), lp.message
    return lp.status == 0


# -- 1. the null-space terms ----------------------------------------------------------------------
@pytest.mark.parametrize("consistent", [False, True])
def test_null_space_term_keeps_momentum_rate_and_hand_rows(robot, wipe, consistent):
    """Δv̇_n (gains on minus gains off) changes M_BBl v̇ by < 1e-10 and J_H v̇ by < 1e-9 (and J_F v̇),
    is realised by joint torques alone (M[:6] Δv̇ = 0), enters τ only as M_l,rows Δv̇ (eq. 12), and
    leaves every commanded end-link wrench unchanged."""
    _, _, tasks = wipe
    on = _controller(tasks, robot, consistent=consistent, foot_qp=False, **GAINS)
    off = _controller(tasks, robot, consistent=consistent, foot_qp=False, null_kd=0.0, null_kp=0.0)
    rng = np.random.default_rng(11)
    for q, v in random_states(robot, 20, seed=11):
        state = tasks_at(robot, tasks, q, v, rng)
        s = on.rns.solve(state)
        dv = on.reference_acceleration(state, s) - off.reference_acceleration(state, s)
        assert np.linalg.norm(dv) > 1.0                                   # the term does something
        assert np.abs(s.M_BBl @ dv).max() < 1e-10
        assert np.abs(tasks.stacked("hand").J @ dv).max() < 1e-9
        assert np.abs(tasks.stacked("contact").J @ dv).max() < 1e-9
        assert np.abs(state.M[:6] @ dv).max() < 1e-10
        c_on, c_off = on.compute(state, 1.3), off.compute(state, 1.3)
        scale = np.abs(c_off.tau).max()                                      # τ is large at random states
        np.testing.assert_allclose(c_on.tau - c_off.tau, state.M[6:] @ dv, atol=1e-12 * scale + 1e-9)
        for key in ("foot_wrench_ref", "hand_force_ref", "F_imp"):
            np.testing.assert_array_equal(c_on.diagnostics[key], c_off.diagnostics[key])


def test_null_space_term_is_the_dynamically_consistent_projection(robot, wipe):
    """Δv̇_n = N̄ a₀ with N̄ = I − M⁻¹Aᵀ(AM⁻¹Aᵀ)⁻¹A (built here with dense inverses); M N̄ is symmetric,
    and the damping's power vᵀ M Δv̇ = −k_d ‖N̄ v‖²_M ≤ 0."""
    _, _, tasks = wipe
    ctrl = _controller(tasks, robot, consistent=False, null_kd=10.0, null_kp=0.0)
    rng = np.random.default_rng(12)
    for q, v in random_states(robot, 10, seed=12):
        state = tasks_at(robot, tasks, q, v, rng)
        s = ctrl.rns.solve(state)
        dv = ctrl.reference_acceleration(state, s) - s.vdot_ref
        A = np.vstack([tasks.stacked("contact").J, s.M_BBl, tasks.stacked("hand").J])
        Minv = np.linalg.inv(state.M)
        Nbar = np.eye(robot.nv) - Minv @ A.T @ np.linalg.inv(A @ Minv @ A.T) @ A
        np.testing.assert_allclose(dv, Nbar @ (-10.0 * v), atol=1e-8 * (1 + np.abs(dv).max()))
        MN = state.M @ Nbar
        np.testing.assert_allclose(MN, MN.T, atol=1e-8)
        power = v @ state.M @ dv
        assert power <= 0
        assert power == pytest.approx(-10.0 * (Nbar @ v) @ state.M @ (Nbar @ v), rel=1e-8)


def test_consistent_completion_holds_feet_and_leaves_hands_to_the_internal_forces(robot, wipe):
    """Δv̇_c is in N(M_BBl) and makes J_F v̇ + J̇_F v = ẍ_F,ref and J_H v̇ + J̇_H v = 0 (gains off)."""
    _, _, tasks = wipe
    ctrl = _controller(tasks, robot, null_kd=0.0, null_kp=0.0)
    rng = np.random.default_rng(13)
    for q, v in random_states(robot, 20, seed=13):
        state = tasks_at(robot, tasks, q, v, rng)
        s = ctrl.rns.solve(state)
        vdot = ctrl.reference_acceleration(state, s)
        scale = 1.0 + np.abs(vdot).max()
        assert np.abs(s.M_BBl @ (vdot - s.vdot_ref)).max() < 1e-10 * scale
        feet = tasks.stacked("contact").J @ vdot + tasks.stacked("contact").drift - tasks.stacked("contact").acc_ref
        assert np.abs(feet).max() < 1e-10 * scale
        assert np.abs(tasks.stacked("hand").J @ vdot + tasks.stacked("hand").drift).max() < 1e-10 * scale
    assert ctrl.counts["ns_pinv"] == 0


def test_null_space_torque_in_mujoco_changes_neither_contact_forces_nor_momentum(robot, wipe):
    """In the welded paper-wipe plant, adding the torque of Δv̇_n changes MuJoCo's qacc by exactly
    Δv̇_n (mapped to MuJoCo coordinates) and the weld wrenches (hence the momentum rate) not at all."""
    sc, q0, tasks = wipe
    plant = Plant(sc, robot, q0)
    m, d = plant.model, plant.data
    on = _controller(tasks, robot, **GAINS)
    off = _controller(tasks, robot, null_kd=0.0, null_kp=0.0)
    for q, v, t in near_stance(robot, q0, 5, seed=14):
        v = 0.3 * v
        d.qpos[:], d.qvel[:] = plant.bridge.q_to_mj(q), plant.bridge.v_to_mj(q, v)
        mujoco.mj_forward(m, d)
        state = robot.update(q, v, t)
        tasks.set_measured_forces(plant.hand_forces())
        tasks.update(t, state)
        s = on.rns.solve(state)
        dv = on.reference_acceleration(state, s) - off.reference_acceleration(state, s)
        out = []
        for ctrl in (on, off):
            plant.bridge.tau_to_ctrl(ctrl.compute(state, t).tau, d.ctrl)
            assert np.all(np.abs(d.ctrl) < m.actuator_ctrlrange[:, 1])       # no clamping
            mujoco.mj_forward(m, d)
            out.append((d.qacc.copy(), _foot_wrenches(plant)))
        dqacc = out[0][0] - out[1][0]
        np.testing.assert_allclose(dqacc, plant.bridge.v_to_mj(q, dv), atol=1e-6 * np.abs(dv).max())
        # weld wrenches [N, N·m]; with the wall spring (a function of position) they are all the
        # external forces, so the momentum rate (eq. 4) is unchanged as well
        np.testing.assert_allclose(out[0][1], out[1][1], atol=1e-6)


# -- 2. the foot force distribution (the cone rows themselves: tests/test_contact_wrench.py) ---------
def test_min_norm_feet_are_kept_when_admissible(robot, wipe):
    """Paper-wipe (μ = 0.8, wall force as desired): the rns wrenches are admissible, kept unchanged,
    and they are the unconstrained minimiser of the QP objective (its gradient at u = 0 vanishes)."""
    _, q0, tasks = wipe
    ns = _controller(tasks, robot)
    ref = RNSController()
    ref.reset(context_of(robot, tasks), tasks, {"use_switch": False})
    for q, v, t in near_stance(robot, q0, 20, seed=16):
        state = robot.update(q, v, t)
        tasks.set_measured_forces(np.array([tasks.of_kind("hand")[0].desired(t)[3], np.zeros(3)]))
        tasks.update(t, state)
        cmd, cmd_rns = ns.compute(state, t), ref.compute(state, t)
        assert cmd.diagnostics["foot_qp_status"] == QP_STATUS["min-norm admissible"]
        np.testing.assert_array_equal(cmd.diagnostics["foot_wrench_ref"], cmd_rns.diagnostics["foot_wrench_ref"])
        np.testing.assert_array_equal(cmd.diagnostics["hand_force_ref"], cmd_rns.diagnostics["hand_force_ref"])
        _, g, _, _, _ = ns.foot_qp(state, ns.rns.solve(state))
        assert np.abs(g).max() < 1e-9


def test_redistributed_wrenches_sum_to_F_imp_and_satisfy_the_cone(robot, slippery):
    """μ = 0.15: the controller's verdict (kept / redistributed / none admissible) agrees with an LP
    on the cone generators at every state; the commanded wrenches always sum with the hands to
    F_imp (1e-9) with the hand rows of rns; redistributed ones satisfy the cone/CoP rows (and the
    metrics' ratio ≤ μ, CoP margin ≥ δ, f'_z ≥ f_min) and equal an independent QP (quadprog, in
    the 12 foot-wrench variables); when none is admissible, the largest violation is the least
    possible (LP: min t s.t. C_u u − t ≤ b)."""
    _, q0, tasks = slippery
    ns = _controller(tasks, robot)
    ref = RNSController()
    ref.reset(context_of(robot, tasks), tasks, {"use_switch": False})
    seen = {v: 0 for v in QP_STATUS.values()}
    rng = np.random.default_rng(17)
    for q, v, t in near_stance(robot, q0, 60, seed=17):
        state = robot.update(q, v, t)
        tasks.set_measured_forces(np.array([[rng.uniform(0, 3), 0, 0], [0, 0, 0]]))
        tasks.update(t, state)
        cmd = ns.compute(state, t)
        status = int(cmd.diagnostics["foot_qp_status"])
        seen[status] += 1
        s = ns.rns.solve(state)
        np.testing.assert_allclose(_wrench_sum(ns, state, cmd), cmd.diagnostics["F_imp"], atol=1e-9)
        np.testing.assert_array_equal(cmd.diagnostics["hand_force_ref"], ref.compute(state, t).diagnostics["hand_force_ref"])
        assert (status in (QP_STATUS["min-norm admissible"], QP_STATUS["redistributed"])) == _lp_admissible(ns, state, s)
        _, _, Cu, b, _ = ns.foot_qp(state, s)
        if status == QP_STATUS["no admissible distribution"]:
            n = ns.n_u
            lp = linprog(np.append(np.zeros(n), 1.0), A_ub=np.column_stack([Cu, -np.ones(len(b))]), b_ub=b,
                         bounds=[(None, None)] * n + [(0, None)], method="highs")
            assert cmd.diagnostics["foot_violation"] == pytest.approx(lp.x[-1], rel=1e-3, abs=1e-6)
            continue
        if status != QP_STATUS["redistributed"]:
            continue
        F = cmd.diagnostics["foot_wrench_ref"]
        assert cmd.diagnostics["foot_violation_minnorm"] > 1e-7 >= cmd.diagnostics["foot_violation"]
        for i, foot in enumerate(tasks.of_kind("contact")):
            margin, ratio = foot_support(F[6 * i:6 * i + 6], state.foot_rot[i], foot.half_size)
            assert ratio <= foot.mu + 1e-9 and margin >= ns.config.cop_margin - 1e-9
            assert state.foot_rot[i][:, 2] @ F[6 * i:6 * i + 3] >= ns.config.min_normal_force - 1e-7
        # the same problem in the 12 foot-wrench variables, solved by quadprog
        N, nf = s.N, ns.nf
        Sf, Sm = _selectors(nf, ns.nh)
        h = np.concatenate([np.zeros(3 * nf), s.f_H])
        Q = Sf.T @ N @ Sf + Sm.T @ Sm + 1e-10 * np.eye(6 * nf)
        P = ns.rns.pose_matrices(state)
        E = np.hstack([P[:, :3 * nf], ns.rns.P_Fm]) @ np.vstack([Sf[:3 * nf], Sm])   # [P_Ff P_Fm] on F
        rhs = s.F_imp - P[:, 3 * nf:] @ s.f_H
        C, d = ns.foot_constraints(state)
        nc = C.shape[1]
        Cb = np.zeros((nc * nf, 6 * nf))
        for i in range(nf):
            Cb[nc * i:nc * (i + 1), 6 * i:6 * i + 6] = C[i]
        x = quadprog.solve_qp(Q, -(Sf.T @ N @ h), np.vstack([E, -Cb]).T, np.concatenate([rhs, -d]), meq=6)[0]
        np.testing.assert_allclose(F, x, atol=1e-5)
    assert seen[QP_STATUS["redistributed"]] >= 5 and seen[QP_STATUS["no admissible distribution"]] >= 5, seen
    assert seen[QP_STATUS["solver failed"]] == 0
    assert ns.counts["foot_qp_solved"] == seen[QP_STATUS["redistributed"]]
    assert ns.counts["foot_qp_infeasible"] == seen[QP_STATUS["no admissible distribution"]]


def test_no_admissible_distribution_is_reported_counted_and_least_violating(robot):
    """μ = 0.02 cannot carry the wall force: every distribution leaves the cone (checked by an LP on
    the corner generators); the controller flags and counts the step, and still commands wrenches
    that sum to F_imp with the hand rows of rns, violating the rows less than the min-norm ones."""
    sc, q0, tasks = scenario_tasks(robot, scenario_variant("paper-wipe", lambda raw: raw["feet"].update(friction=0.02)))
    ns = _controller(tasks, robot)
    t = 2.0
    state = robot.update(q0, np.zeros(robot.nv), t)
    tasks.set_measured_forces(np.array([[3.0, 0, 0], [0, 0, 0]]))
    tasks.update(t, state)
    s = ns.rns.solve(state)
    assert not _lp_admissible(ns, state, s)                               # independent check
    cmd = ns.compute(state, t)
    assert cmd.diagnostics["foot_qp_status"] == QP_STATUS["no admissible distribution"]
    assert cmd.diagnostics["foot_qp_infeasible_count"] == 1.0
    assert 0 < cmd.diagnostics["foot_violation"] < cmd.diagnostics["foot_violation_minnorm"]
    np.testing.assert_allclose(_wrench_sum(ns, state, cmd), cmd.diagnostics["F_imp"], atol=1e-9)
    ns.compute(state, t)
    assert ns.counts["foot_qp_infeasible"] == 2


@pytest.mark.parametrize("config, key", [
    ({"null_kd": -1.0}, "null_kd"), ({"friction_faces": 2}, "friction_faces"),
    ({"cop_margin": 0.04}, "cop_margin"), ({"use_switch": False}, "use_switch"),
    ({"qp_eps": 0.0}, "qp_eps"), ({"consistent": 1}, "consistent"),
])
def test_bad_config_is_one_line(robot, wipe, config, key):
    _, _, tasks = wipe
    with pytest.raises(ConfigError) as err:
        _controller(tasks, robot, **config)
    assert err.value.key == f"controllers.rns-ns.{key}" and "\n" not in str(err.value)
    assert str(err.value).startswith(f"scenarios/paper-wipe.toml: controllers.rns-ns.{key}: ")   # project-relative


def test_frictionless_floor_is_a_one_line_error(robot):
    _, _, tasks = scenario_tasks(robot, scenario_variant("paper-wipe", lambda raw: raw["feet"].update(friction=0.0)))
    with pytest.raises(ConfigError, match=r"^paper-wipe-variant: feet.friction: expected a friction coefficient > 0"):
        _controller(tasks, robot)


def test_plant_takes_the_scenario_friction_cone():
    sc = load_scenario("paper-wipe-lowmu")
    from wbc.model import Robot
    robot = Robot(sc.robot)
    plant = Plant(sc, robot, robot.configuration(sc.initial.joints))
    assert plant.model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and plant.model.opt.impratio == 100.0
    assert plant.model.geom("floor").friction[0] == pytest.approx(0.15)


# -- 3. closed loop --------------------------------------------------------------------------------
@pytest.mark.slow
def test_paper_wipe_without_switch_is_no_worse_than_rns_with_it():
    """paper-wipe: rns-ns never switches, its joints are still (≤ 1e-6 rad/s) at 10 s, and its
    right-hand position and force errors after the task (t > 4 s) are no larger than those of the
    faithful rns with the switch (13)."""
    a, b = run("paper-wipe", "rns"), run("paper-wipe", "rns-ns")
    assert a.status == b.status == "ok"
    assert (b.log["diag.switched"] == 0).all() and a.log["diag.switched"].iloc[-1] == 1
    assert b.summary["dq_absmax_final"] <= 1e-6
    for metric in ("pos_err_rms_post", "pos_err_max_post", "force_err_rms_post", "force_err_max_post"):
        key = f"right_hand.{metric}"
        assert b.summary[key] <= a.summary[key], (key, b.summary[key], a.summary[key])
