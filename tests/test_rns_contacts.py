"""rns and rns-ns on a changing contact set (docs/rns.md §6): the single-support form of eqs.
(5)-(12) at random states of HOAP-2 and G1, against Pinocchio's dynamics, the load-transfer
phases, and the double-support result unchanged after the layout was rebuilt."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.controllers.rns import RNSController
from wbc.controllers.rns_ns import RNSNullSpaceController
from wbc.model.robot import Robot
from tests.conftest import context_of, near_stance, random_states, scenario_tasks, scenario_variant, tasks_at

SCENARIOS = {"hoap2": "paper-wipe", "g1": "paper-wipe-g1"}
LIFT = 0                      # the first foot of the description (the right one) is lifted
T_STANCE, T_UNLOAD, T_SWING = 0.2, 0.75, 1.5      # [s] in the schedule of _lift
FORCE_MAX_WEIGHTS = 0.6       # contact_force_max / weight: the load bound binds from load ≈ 0.8 on


def _lift(name: str, foot: str, force_max: float):
    """``name`` with ``foot`` unloaded over [0.5, 1), in swing over [1, 2) (apex 20 mm) and loaded
    over [2, 2.5)."""
    def mutate(raw):
        raw["contacts"] = {"force_max": force_max, foot: {"phases": [
            {"kind": "unload", "start": 0.5, "end": 1.0},
            {"kind": "swing", "start": 1.0, "end": 2.0, "apex": 0.02},
            {"kind": "load", "start": 2.0, "end": 2.5}]}}
    return scenario_variant(name, mutate)


@pytest.fixture(scope="module", params=sorted(SCENARIOS))
def wipe(request, robot):
    """(robot, TaskSet) of the wipe scenario of HOAP-2 (the session robot) or G1 with the first
    foot lifted (:func:`_lift`)."""
    from wbc.scenario import load_scenario

    sc = load_scenario(SCENARIOS[request.param])
    rob = robot if request.param == "hoap2" else Robot(sc.robot)
    weight = rob.mass * 9.81
    sc = _lift(SCENARIOS[request.param], rob.foot_names[LIFT], FORCE_MAX_WEIGHTS * weight)
    return rob, scenario_tasks(rob, sc)[2]


def _rns(robot, tasks, **config):
    c = RNSController()
    c.reset(context_of(robot, tasks), tasks, config)
    return c


def _end_link_targets(tasks, state):
    """The rows (11) sets, computed here from the tasks: hands S f_robot − S⊥ M_E a + S M_E D v,
    swing feet −M_E a, with M_E = (J_E M_l⁻¹ J_Eᵀ)⁻¹ over [hands; swing feet]."""
    hands, swings = tasks.of_kind("hand"), tasks.of_kind("swing")
    J = np.vstack([t.J for t in hands + swings])[:, 6:]
    M_E = np.linalg.inv(J @ np.linalg.solve(state.M[6:, 6:], J.T))
    S = np.concatenate([t.S for t in hands] + [np.zeros(6)] * len(swings))
    a = np.concatenate([t.acc_ref for t in hands + swings])
    f = np.concatenate([t.force_on_robot_ref for t in hands] + [np.zeros(6)] * len(swings))
    Dv = np.concatenate([t.force_damping * t.velocity for t in hands] + [np.zeros(6)] * len(swings))
    return S * f - (1 - S) * (M_E @ a) + S * (M_E @ Dv)


def test_single_support_equations_at_random_states(wipe):
    """One foot in contact, the other in swing: eq. (5) gives the commanded momentum rate
    (1e-10); (10)-(11) have no internal force left — the hand and swing-foot rows are their
    targets exactly and the stance wrench is the unique
    [f; m] = F_imp − Σ_e [f_e; (r_e − r_B) × f_e + m_e] moved to the sole — and (12) has the
    stance foot's and the swing foot's terms (1e-9)."""
    robot, tasks = wipe
    ctrl = _rns(robot, tasks)
    rng = np.random.default_rng(41)
    stance = 1 - LIFT
    for q, v in random_states(robot, 10, seed=41):
        state = tasks_at(robot, tasks, q, v, rng, t=T_SWING)
        assert [c.index for c in tasks.active_contacts] == [stance] and len(tasks.of_kind("swing")) == 1
        s = ctrl.solve(state)
        assert (ctrl.na, ctrl.ns) == (1, 1)
        r = s.Hdot_ref - s.C_B
        np.testing.assert_allclose(s.M_BBl @ s.vdot_ref, r, rtol=0, atol=1e-10 * max(1.0, np.abs(r).max()))
        target = _end_link_targets(tasks, state)
        scale = max(1.0, np.abs(s.F_imp).max(), np.abs(target).max())
        np.testing.assert_allclose(s.f_E, target, rtol=0, atol=1e-9 * scale)
        f_h = s.f_H.reshape(-1, 3)
        f_s, m_s = s.f_E[-6:-3], s.f_E[-3:]
        r_h = state.hand_pos - state.p_base
        r_s = state.foot_pos[LIFT] - state.p_base
        r_f = state.foot_pos[stance] - state.p_base
        f_F = s.F_imp[:3] - f_h.sum(axis=0) - f_s
        m_F = s.F_imp[3:] - np.cross(r_f, f_F) - np.cross(r_h, f_h).sum(axis=0) - np.cross(r_s, f_s) - m_s
        np.testing.assert_allclose(s.F_F, np.concatenate([f_F, m_F]), rtol=0, atol=1e-9 * scale)
        cmd = ctrl.compute(state, T_SWING)
        tau = (state.M[6:] @ s.vdot_ref + state.nle[6:] - state.foot_jac[stance][:, 6:].T @ s.F_F
               - np.vstack([h.J for h in tasks.of_kind("hand")])[:, 6:].T @ s.f_H
               - state.foot_jac[LIFT][:, 6:].T @ s.f_E[-6:])
        np.testing.assert_allclose(cmd.tau, tau, rtol=0, atol=1e-9 * max(1.0, np.abs(tau).max()))
        feet = cmd.diagnostics["foot_wrench_ref"].reshape(-1, 6)
        assert np.all(feet[LIFT] == 0.0)
        np.testing.assert_array_equal(feet[stance], s.F_F)


def test_double_support_result_unchanged_after_a_rebuild(wipe):
    """Single support and back: the rebuilt double-support layout gives the command of a fresh
    controller bit for bit (nothing of the one-contact layout survives the rebuild)."""
    robot, tasks = wipe
    rng = np.random.default_rng(43)
    q, v = next(random_states(robot, 1, seed=43))
    state = tasks_at(robot, tasks, q, v, rng, t=T_STANCE)
    ctrl = _rns(robot, tasks)
    want = _rns(robot, tasks).compute(state, T_STANCE)
    version = tasks.structure_version
    state = tasks_at(robot, tasks, q, v, np.random.default_rng(43), t=T_SWING)
    one = ctrl.compute(state, T_SWING)
    state = tasks_at(robot, tasks, q, v, np.random.default_rng(43), t=T_STANCE)
    assert tasks.structure_version > version
    back = ctrl.compute(state, T_STANCE)
    assert np.abs(one.tau - want.tau).max() > 1e-3          # the one-contact layout is another command
    np.testing.assert_array_equal(back.tau, want.tau)
    for key, value in want.diagnostics.items():
        np.testing.assert_array_equal(back.diagnostics[key], value)


def test_internal_wrench_basis_on_the_active_contacts(wipe):
    """rns-ns: Z spans wrenches of the active contacts that sum to zero at the base
    ([P_Ff P_Fm] Z = 0, 1e-12), each contact paired with the first active one; with one contact
    it is empty and the command keeps rns's unique wrench, the lifted foot's at 0."""
    robot, tasks = wipe
    ns = RNSNullSpaceController()
    ns.reset(context_of(robot, tasks), tasks, {})
    rng = np.random.default_rng(44)
    q, v = next(random_states(robot, 1, seed=44))
    for t, feet in ((T_SWING, (1 - LIFT,)), (T_STANCE, (0, 1))):
        state = tasks_at(robot, tasks, q, v, rng, t=t)
        assert tuple(c.index for c in tasks.active_contacts) == feet
        cmd = ns.compute(state, t)
        Z = ns.internal_foot_basis(state)
        assert Z.shape == (6 * len(feet), 6 * (len(feet) - 1))
        base = np.zeros((6, Z.shape[1]))
        for k, i in enumerate(feet):
            f, m = Z[6 * k:6 * k + 3], Z[6 * k + 3:6 * k + 6]
            base[:3] += f
            base[3:] += m + np.cross(state.foot_pos[i] - state.p_base, f.T).T
            if k:                                             # paired with the first active contact
                np.testing.assert_array_equal(Z[6 * k:6 * k + 6, 6 * (k - 1):6 * k], np.eye(6))
        assert np.abs(base).max(initial=0.0) < 1e-12
        feet_cmd = cmd.diagnostics["foot_wrench_ref"].reshape(-1, 6)
        if len(feet) == 1:
            s = ns.rns.solve(state)                            # rns's wrench for rns-ns's Ḣ*
            s = ns.rns.end_link_wrenches(state, s, cmd.diagnostics["Hdot_cmd"])
            assert cmd.diagnostics["foot_qp_status"] == 0.0
            assert np.all(feet_cmd[1 - feet[0]] == 0.0)
            np.testing.assert_allclose(feet_cmd[feet[0]], s.F_F, rtol=0, atol=1e-9 * np.abs(s.F_F).max())


def test_rns_load_weighting_takes_the_wrench_off_an_unloading_foot(wipe):
    """Unload phase, rns: the wrenches still sum to F_imp and meet the hand rows (1e-9); the
    unloading foot's share follows its load — its wrench is the fully loaded one at load 1, falls
    with the load, and is 0 at load 0 (the weighted min-norm, docs/rns.md §6)."""
    robot, tasks = wipe
    ctrl = _rns(robot, tasks)
    q0 = robot.configuration(tasks.scenario.initial.joints)
    for q, v, _ in near_stance(robot, q0, 3, seed=45):
        norms = []
        for t in (0.4, 0.6, 0.8, 0.95, 0.99):                   # load 1, 0.8, 0.4, 0.1, 0.02
            state = tasks_at(robot, tasks, q, v, np.random.default_rng(45), t=t)
            s = ctrl.solve(state)
            load = tasks.active_contacts[LIFT].load
            P = ctrl.pose_matrices(state)
            np.testing.assert_allclose(P @ s.wrenches[:ctrl.n_fh] + ctrl.P_Fm @ s.wrenches[ctrl.n_fh:], s.F_imp,
                                       rtol=0, atol=1e-9 * np.abs(s.F_imp).max())
            np.testing.assert_allclose(s.f_E, _end_link_targets(tasks, state), rtol=0, atol=1e-9 * np.abs(s.F_imp).max())
            norms.append((load, np.linalg.norm(s.F_F[6 * LIFT:6 * LIFT + 6])))
        loads, size = np.array(norms).T
        np.testing.assert_allclose(loads, [1.0, 0.8, 0.4, 0.1, 0.02], atol=1e-12)
        assert np.all(np.diff(size) < 0)                          # falls with the load
        assert size[-1] < 0.05 * size[0]                         # ≈ ∝ load near 0
    state = tasks_at(robot, tasks, q, v, np.random.default_rng(45), t=0.999999)
    assert np.linalg.norm(ctrl.solve(state).F_F[6 * LIFT:6 * LIFT + 6]) < 1e-4 * size[0]


def test_rns_ns_bounds_the_normal_force_by_the_load(wipe):
    """Unload phase, rns-ns: once the min-norm split puts more than load · F_max on the unloading
    sole, the foot QP redistributes the internal wrench: admissible (status 1) with the normal
    force at most the bound, or, where the other sole's CoP and friction cannot take the rest (the
    CoM still between the feet), the least-violating split (status 2), the bound violated by no
    more than its largest row violation; the wrenches sum with the hands to F_imp (1e-9) either way. While every
    contact is fully loaded no row is added."""
    robot, tasks = wipe
    ns = RNSNullSpaceController()
    ns.reset(context_of(robot, tasks), tasks, {})
    q0 = robot.configuration(tasks.scenario.initial.joints)
    F_max = tasks.contact_force_max
    binding = 0
    for q, v, _ in near_stance(robot, q0, 3, seed=46):
        for t in (0.4, 0.6, 0.7):                                # load 1, 0.8, 0.6
            state = tasks_at(robot, tasks, q, v, np.random.default_rng(46), t=t)
            cmd = ns.compute(state, t)
            load = tasks.active_contacts[LIFT].load
            F = cmd.diagnostics["foot_wrench_ref"].reshape(-1, 6)
            fz = (state.foot_rot[LIFT].T @ F[LIFT, :3])[2]       # sole normal force on the robot
            mn = ns.rns.end_link_wrenches(state, ns.rns.solve(state), cmd.diagnostics["Hdot_cmd"])
            fz_mn = (state.foot_rot[LIFT].T @ mn.F_F[6 * LIFT:6 * LIFT + 3])[2]
            if load == 1.0:                                       # no load row while fully loaded
                assert ns.sole_cone_rows is ns._cone_rows
                continue
            if fz_mn > load * F_max:                              # the bound binds at the min-norm split
                binding += 1
                status = cmd.diagnostics["foot_qp_status"]
                assert status in (1.0, 2.0)
                if status == 1.0:
                    assert fz <= load * F_max + 1e-6
                else:                                             # the load row is one of the least-violated rows
                    viol = cmd.diagnostics["foot_violation"]
                    assert 0 < viol <= cmd.diagnostics["foot_violation_minnorm"] + 1e-9
                    assert fz - load * F_max <= viol + 1e-6
            P = ns.rns.pose_matrices(state)
            f_FH = np.concatenate([F[:, :3].ravel(), cmd.diagnostics["hand_force_ref"]])
            np.testing.assert_allclose(P @ f_FH + ns.rns.P_Fm @ F[:, 3:].ravel(), cmd.diagnostics["F_imp"],
                                       rtol=0, atol=1e-9 * np.abs(cmd.diagnostics["F_imp"]).max())
    assert binding >= 3                                           # the test exercises the bound


def test_swing_foot_accelerates_as_commanded(wipe):
    """The swing law of (11), −M_E v̇_S,ref on all six axes, moves the swing foot the commanded
    way: with the stance sole held (the constrained dynamics of Pinocchio's M, h, J, J̇v), a unit
    change of the swing task's v̇_ref along one axis changes the sole's realised acceleration along
    it by 0.9-1.6 (measured 1.00-1.05 HOAP-2, 1.02-1.51 G1) and along the other axes of its block
    by < 0.25 (M_E is the fixed-base inertia of (11): the base's motion couples the axes; linear
    commands also tilt the sole, docs/rns.md §6)."""
    robot, tasks = wipe
    ctrl = _rns(robot, tasks)
    q0 = robot.configuration(tasks.scenario.initial.joints)
    stance = 1 - LIFT
    q, v, _ = next(near_stance(robot, q0, 1, seed=47))
    state = tasks_at(robot, tasks, q, v, np.random.default_rng(47), t=T_SWING)
    swing = tasks.of_kind("swing")[0]
    J_C, dJv_C = state.foot_jac[stance], state.foot_drift[stance]
    K = np.block([[state.M, -J_C.T], [J_C, np.zeros((6, 6))]])

    ctrl.compute(state, T_SWING)                                  # the layout of single support

    def realised(acc):
        swing._w.acc_ref[:] = acc                                 # the task's v̇_ref, and its stacked copy
        ctrl.links.refresh(False)
        tau = ctrl.compute(state, T_SWING).tau
        rhs = np.concatenate([np.concatenate([np.zeros(6), tau]) - state.nle, -dJv_C])
        vdot = np.linalg.solve(K, rhs)[:robot.nv]
        return swing.J @ vdot + swing.drift

    base = swing.acc_ref.copy()
    a0 = realised(base)
    for axis in range(6):
        da = np.zeros(6)
        da[axis] = 1.0
        d = realised(base + da) - a0
        block = slice(0, 3) if axis < 3 else slice(3, 6)       # linear → linear, angular → angular
        off = np.delete(d[block], axis % 3)
        assert 0.9 < d[axis] < 1.6, (axis, d)
        assert np.abs(off).max() < 0.25, (axis, d)


# -- what single support needs of (10)-(11) (docs/rns.md §6) ----------------------------------------
def test_inertia_damping_bounds_the_hand_inertia_at_a_straight_arm(robot):
    """μ > 0: M_H = (J_H M_l⁻¹ J_Hᵀ + μ I)⁻¹ (an independent numpy solve, 1e-9) and ‖M_H‖ ≤ 1/μ at
    a straight left arm (elbow 0), where the paper's M_H is more than 10/μ (nearly singular)."""
    _, _, tasks = scenario_tasks(robot, "stand")
    mu = 0.05
    paper, damped = _rns(robot, tasks), _rns(robot, tasks, inertia_damping=mu)
    q = robot.configuration(tasks.scenario.initial.joints)
    q[7 + list(robot.model.names[2:]).index("l_elbow")] = 0.0
    state = robot.update(q, np.zeros(robot.nv))
    tasks.update(0.0, state)
    J = tasks.stacked("hand").J[:, 6:]
    want = np.linalg.inv(J @ np.linalg.solve(state.M[6:, 6:], J.T) + mu * np.eye(len(J)))
    M_H = damped.hand_inertia(state)
    np.testing.assert_allclose(M_H, want, rtol=0, atol=1e-9 * np.abs(want).max())
    assert np.linalg.norm(M_H, 2) <= 1.0 / mu
    assert np.linalg.norm(paper.hand_inertia(state), 2) > 10.0 / mu


def test_moment_length_moves_the_split_from_moments_to_normal_forces(robot):
    """U = ℓ I in (10): the wrenches still sum to F_imp and meet the hand rows (1e-9) for every ℓ;
    as ℓ shrinks (1, 0.1, 0.03 m) the min-norm split carries the base moment less by sole moments
    and more by a difference of the soles' normal forces (HOAP-2 standing 10 mm off its CoM target)."""
    _, _, tasks = scenario_tasks(robot, "stand")
    ctrls = [_rns(robot, tasks, moment_length=ell) for ell in (1.0, 0.1, 0.03)]
    q0 = robot.configuration(tasks.scenario.initial.joints)
    for q, v, _ in near_stance(robot, q0, 3, seed=48):
        q = q.copy()
        q[1] += 0.01                                           # the robot 10 mm left of its CoM target
        state = tasks_at(robot, tasks, q, v, np.random.default_rng(48), t=0.5)
        moments, split = [], []
        for c in ctrls:
            s = c.solve(state)
            P = c.pose_matrices(state)
            tol = 1e-9 * np.abs(s.F_imp).max()
            np.testing.assert_allclose(P @ s.wrenches[:c.n_fh] + c.P_Fm @ s.wrenches[c.n_fh:], s.F_imp, rtol=0, atol=tol)
            np.testing.assert_allclose(s.f_E, c.hand_force_targets(state, c.hand_inertia(state)), rtol=0, atol=tol)
            F = s.F_F.reshape(-1, 6)
            moments.append(np.linalg.norm(F[:, 3:]))
            split.append(abs(F[0, 2] - F[1, 2]))
        assert np.all(np.diff(moments) < 0) and np.all(np.diff(split) > 0), (moments, split)
