"""OSC controller: contact consistency, hybrid motion/force and dynamic consistency at random states.

The controller's own model is the robot with the feet and the wall as constraints, solved by
Pinocchio's constrained forward dynamics (``pin.forwardDynamics``: M v̇ + h = τ + Jᵀλ with
J v̇ = −γ). Wall = the force axes (S_H rows) of the hand Jacobian.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from wbc.controllers.osc import OSCController
from tests.conftest import context_of, near_stance, random_states, scenario_tasks, scenario_variant, tasks_at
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
    rows = [tasks.stacked("contact").J]
    gamma = [tasks.stacked("contact").drift - tasks.stacked("contact").acc_ref]
    force_rows = np.flatnonzero(tasks.stacked("hand").S) if wall else np.array([], dtype=int)
    rows.append(tasks.stacked("hand").J[force_rows])
    gamma.append(tasks.stacked("hand").drift[force_rows])
    data = robot.model.createData()
    tau_full = np.concatenate([np.zeros(6), tau])
    a = pin.forwardDynamics(robot.model, data, state.q, state.v, tau_full, np.vstack(rows),
                            np.concatenate(gamma))
    lam = np.array(data.lambda_c)
    n_c = tasks.stacked("contact").J.shape[0]
    return np.array(a), lam[:n_c], force_rows, lam[n_c:]


def _hand_acc(tasks, a):
    return tasks.stacked("hand").J @ a + tasks.stacked("hand").drift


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
            residual = tasks.stacked("contact").J @ a + tasks.stacked("contact").drift - tasks.stacked("contact").acc_ref
            assert np.abs(residual).max() < 1e-8


def test_hybrid_motion_and_force_are_exact_with_the_wall(robot, setup):
    """Motion axes: S⊥ẍ = S⊥ẍ_ref; force axes: push on the wall = S (f_ref − Λ D ẋ) (O5)."""
    tasks, ctrl = setup
    rng = np.random.default_rng(12)
    for q, v in random_states(robot, 20, seed=12):
        state = tasks_at(robot, tasks, q, v, rng)
        cmd = ctrl.compute(state, 1.3)
        a, lam, force_rows, f_wall = constrained_dynamics(robot, state, tasks, cmd.tau)
        motion = tasks.stacked("hand").S_perp > 0
        err = _hand_acc(tasks, a)[motion] - tasks.stacked("hand").acc_ref[motion]
        assert np.abs(err).max() < 1e-8 * max(1.0, np.abs(tasks.stacked("hand").acc_ref).max())
        expected_push = -cmd.diagnostics["hand_force_model"][force_rows]
        np.testing.assert_allclose(-f_wall, expected_push, atol=1e-8)
        # the reference foot wrenches are those of the model
        np.testing.assert_allclose(cmd.diagnostics["foot_wrench_ref"], lam, atol=1e-7 * max(1, np.abs(lam).max()))


def _variant_tasks(robot, mutate):
    """(TaskSet, OSC) of paper-wipe changed by ``mutate(raw)``."""
    _, _, tasks = scenario_tasks(robot, scenario_variant("paper-wipe", mutate))
    ctrl = OSCController()
    ctrl.reset(context_of(robot, tasks), tasks, {})
    return tasks, ctrl


def test_push_equals_force_reference_without_damping(robot):
    """With D = 0 the wall push is exactly S f_ref = f_des + K_Hf (f_des − f_meas)."""
    tasks, ctrl = _variant_tasks(robot, lambda raw: raw["tasks"]["hands"]["right_hand"].update(force_damping=0.0))
    rng = np.random.default_rng(13)
    for q, v in random_states(robot, 10, seed=13):
        state = tasks_at(robot, tasks, q, v, rng)
        cmd = ctrl.compute(state, 1.3)
        _, _, force_rows, f_wall = constrained_dynamics(robot, state, tasks, cmd.tau)
        assert len(force_rows) == 1
        np.testing.assert_allclose(-f_wall, tasks.stacked("hand").force_ref[force_rows], atol=1e-8)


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
            got, ref = state.A_G @ a + state.dA_G @ state.v, tasks["momentum"].acc_ref
        else:
            got, ref = state.J_com @ a + state.com_drift, tasks["com"].acc_ref
        np.testing.assert_allclose(got, ref, atol=1e-8 * max(1.0, np.abs(ref).max()))


def test_trunk_task_joins_the_level_of_its_priority(robot):
    """A scenario's trunk task (priority 2, as the CoM) is stacked into level 2 with no change to
    the controller: CoM and base angular acceleration both met in the model with the wall."""
    tasks, ctrl = _variant_tasks(robot, lambda raw: raw["tasks"].update(trunk={"offset": [0.0, 0.03, 0.01]}))
    assert [t.name for t in ctrl.levels[1].tasks] == ["com", "trunk"]
    rng = np.random.default_rng(24)
    for q, v in random_states(robot, 10, seed=24):
        state = tasks_at(robot, tasks, q, v, rng)
        cmd = ctrl.compute(state, 1.3)
        assert cmd.diagnostics["rank_level2"] == 6
        a, _, _, _ = constrained_dynamics(robot, state, tasks, cmd.tau)
        trunk, com = tasks["trunk"], tasks["com"]
        assert np.abs(trunk.acc_ref).max() > 0.1
        omega_dot = state.R_base @ a[3:6]                     # base angular acceleration, world axes
        np.testing.assert_allclose(omega_dot, trunk.acc_ref, atol=1e-8 * max(1.0, np.abs(trunk.acc_ref).max()))
        np.testing.assert_allclose(state.J_com @ a + state.com_drift, com.acc_ref,
                                   atol=1e-8 * max(1.0, np.abs(com.acc_ref).max()))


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
        got, ref = state.A_G @ a + state.dA_G @ state.v, tasks["momentum"].acc_ref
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


def _motion_only(raw):
    hand = raw["tasks"]["hands"]["right_hand"]
    hand["force_axes"] = []
    del hand["force"]


def test_levels_are_torque_space_projections(robot):
    """Without force axes (free-space Khatib), the same algebra holds in the feet-only model."""
    tasks, _ = _variant_tasks(robot, _motion_only)
    assert not tasks.stacked("hand").S.any()
    ctrl = OSCController()
    ctrl.reset(context_of(robot, tasks), tasks, {"predict_hand_force": False})
    rng = np.random.default_rng(16)
    for q, v in random_states(robot, 10, seed=16):
        state = tasks_at(robot, tasks, q, v, rng)
        tau1, tau2, tau3, _ = ctrl.torque_levels(state)
        a, _, _, _ = constrained_dynamics(robot, state, tasks, tau1 + tau2 + tau3, wall=False)
        ref = tasks.stacked("hand").acc_ref
        np.testing.assert_allclose(_hand_acc(tasks, a), ref, atol=1e-8 * max(1, np.abs(ref).max()))


def _degenerate(stack, rows):
    """A stand-in for a level or contact stack whose tasks all repeat the rows ``rows``
    of ``stack``'s first task (a degenerate task: the same point twice)."""
    n = len(stack.tasks)
    out = SimpleNamespace(dim=stack.dim, rows=stack.rows, tasks=stack.tasks)
    for name in ("J", "drift", "acc_ref", "S", "S_perp", "force_on_robot_ref", "force_damping", "velocity"):
        a = getattr(stack, name, None)
        if a is not None:
            setattr(out, name, np.concatenate([a[rows]] * n))
    return out


def test_degenerate_hand_task_and_lost_contact_rank_are_survived(robot, setup):
    """Both hand tasks on one point (Λ_1⁻¹ of rank 3) and both contacts on one foot (J_c of
    rank 6): finite torques, the damped inverse and the ranks recorded, no exception."""
    tasks, ctrl = setup
    sc = load_scenario("paper-wipe")
    state = tasks_at(robot, tasks, robot.configuration(sc.initial.joints), np.zeros(robot.nv),
                np.random.default_rng(0))
    levels, contacts = ctrl.levels, ctrl.contacts
    try:
        ctrl.levels = (_degenerate(levels[0], slice(0, 3)), *levels[1:])
        cmd = ctrl.compute(state, 1.3)
        assert np.all(np.isfinite(cmd.tau)) and np.abs(cmd.tau).max() < 1e3
        assert cmd.diagnostics["rank_hand"] == 3 and cmd.diagnostics["n_damped"] >= 1

        ctrl.levels, ctrl.contacts = levels, _degenerate(contacts, slice(0, 6))
        cmd = ctrl.compute(state, 1.3)
    finally:
        ctrl.levels, ctrl.contacts = levels, contacts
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
    from wbc.sim.runner import run

    r = run(scenario_variant("com-sway", lambda raw: raw.setdefault("controllers", {}).update(osc={"momentum": True})), "osc")
    assert r.status == "ok", r.reason
    assert r.summary["com_err_max"] < 3e-3
    assert r.summary["dq_absmax_final"] < 0.05


# -- changing contacts (docs/osc.md) -----------------------------------------------------------
LIFT = [{"kind": "unload", "start": 1.0, "end": 1.2},
        {"kind": "swing", "start": 1.2, "end": 1.6, "target": [0.0, 0.0, 0.0], "apex": 0.02},
        {"kind": "load", "start": 1.6, "end": 1.8}]


def _lifting(robot, force_max=None):
    """(TaskSet, OSC) of paper-wipe with the right foot unloaded, swung and put down again;
    the controller reset at t = 0, in double support."""
    def mutate(raw):
        raw["contacts"] = {"right_foot": {"phases": [dict(p) for p in LIFT]}}
        if force_max is not None:
            raw["contacts"]["force_max"] = force_max
    _, _, tasks = scenario_tasks(robot, scenario_variant("paper-wipe", mutate))
    ctrl = OSCController()
    ctrl.reset(context_of(robot, tasks), tasks, {})
    return tasks, ctrl


def _active_dynamics(robot, state, tasks, tau):
    """(v̇, λ of the active soles, f_wall) of the model with the active soles and the wall's force
    axes as constraints (pin.forwardDynamics)."""
    ct, hands = tasks.stacked(tasks.active_contacts), tasks.stacked("hand")
    force_rows = np.flatnonzero(hands.S)
    data = robot.model.createData()
    a = pin.forwardDynamics(robot.model, data, state.q, state.v, np.concatenate([np.zeros(6), tau]),
                            np.vstack([ct.J, hands.J[force_rows]]),
                            np.concatenate([ct.drift - ct.acc_ref, hands.drift[force_rows]]))
    lam = np.array(data.lambda_c)
    return np.array(a), lam[:ct.dim], lam[ct.dim:]


def test_a_lifted_foot_is_a_motion_task_at_the_hands_level(robot):
    """In swing: the projection has the left sole only (rank 6, Φ* invertible: 20), the right
    foot's wrench is exactly 0, and in the model with the left sole and the wall the swing sole's
    6-D acceleration, the hands' motion rows and the stance sole are exact; back in double support
    the layout is that of two soles again (rank 12 / 14)."""
    tasks, ctrl = _lifting(robot)
    rng = np.random.default_rng(21)
    q0 = robot.configuration(tasks.scenario.initial.joints)
    for (q, v, _), t in zip(near_stance(robot, q0, 6, seed=21), (1.3, 1.4, 1.5, 1.3, 2.0, 0.5)):
        q = q.copy()
        q[7 + robot.limbs["right_leg"]] += rng.normal(scale=0.05, size=len(robot.limbs["right_leg"]))  # the swing leg moved
        state = tasks_at(robot, tasks, q, v, rng, t)
        cmd = ctrl.compute(state, t)
        swing = 1.2 <= t < 1.6
        assert (cmd.diagnostics["rank_contact"], cmd.diagnostics["rank_Phi"]) == ((6, 20) if swing else (12, 14))
        a, lam, f_wall = _active_dynamics(robot, state, tasks, cmd.tau)
        ct = tasks.stacked(tasks.active_contacts)
        assert np.abs(ct.J @ a + ct.drift - ct.acc_ref).max() < 1e-8
        hands = tasks.stacked("hand")
        motion = hands.S_perp > 0
        assert np.abs((hands.J @ a + hands.drift - hands.acc_ref)[motion]).max() < 1e-7 * max(1, np.abs(hands.acc_ref).max())
        wrench = cmd.diagnostics["foot_wrench_ref"]
        if swing:
            sw = tasks["right_foot_swing"]
            assert tasks.of_kind("swing") == (sw,)
            np.testing.assert_allclose(sw.J @ a + sw.drift, sw.acc_ref, atol=1e-7 * max(1, np.abs(sw.acc_ref).max()))
            np.testing.assert_array_equal(wrench[:6], 0.0)
            np.testing.assert_allclose(wrench[6:], lam, atol=1e-7 * max(1, np.abs(lam).max()))
            assert np.isfinite(cmd.diagnostics["F_swing"]).all()
        else:
            np.testing.assert_allclose(wrench, lam, atol=1e-7 * max(1, np.abs(lam).max()))
            assert np.isnan(cmd.diagnostics["F_swing"]).all()
        assert len(cmd.diagnostics["F_hand"]) == ctrl.diagnostics_layout["F_hand"]    # declared sizes kept


def _cop_cost(ctrl, state, lam):
    """Σ_i ‖C_i λ_i‖² of (O10) at λ: the soles' friction ratios and CoP offsets (fractions of the sole)."""
    return float(np.sum(ctrl._cop_rows(state, lam).dot(lam) ** 2))


def test_internal_forces_centre_the_soles_and_meet_the_unload_bound(robot):
    """With a swing in the scenario (``internal_forces = auto``: centred) the controller adds only
    internal-force torques to the least-norm ones: in the model (soles and wall constrained) the
    accelerations are those of ``least-norm``, the soles' tangential forces and CoP offsets are
    smaller (O10) and, in unload at load 0.25 with F_max = the weight, the right sole's normal
    force is at its bound 0.25 F_max (O9); at load 1 nothing else is asked."""
    weight = robot.mass * 9.81
    tasks, ctrl = _lifting(robot, force_max=weight)
    free = OSCController()
    free.reset(context_of(robot, tasks), tasks, {"internal_forces": "least-norm"})
    free.force_max = np.inf
    assert ctrl.centred and not free.centred
    rng = np.random.default_rng(22)
    q0 = robot.configuration(tasks.scenario.initial.joints)
    for q, v, _ in near_stance(robot, q0, 4, seed=22):
        for t in (1.15, 0.5):                                        # unload (load 0.25), stance
            state = tasks_at(robot, tasks, q, v, rng, t)
            foot = tasks.of_kind("contact")[0]
            cmd, cmd_free = ctrl.compute(state, t), free.compute(state, t)
            a, lam, _ = _active_dynamics(robot, state, tasks, cmd.tau)
            a_free, lam_free, _ = _active_dynamics(robot, state, tasks, cmd_free.tau)
            np.testing.assert_allclose(a, a_free, atol=1e-8 * max(1, np.abs(a_free).max()))
            np.testing.assert_allclose(cmd.diagnostics["foot_wrench_ref"], lam, atol=1e-7 * weight)
            n = state.foot_rot[0][:, 2]
            if t == 1.15:
                assert foot.phase == "unload" and abs(foot.load - 0.25) < 1e-9
                assert n @ lam_free[:3] > 0.25 * weight * 1.05        # the least-norm split is over it
                np.testing.assert_allclose(n @ lam[:3], 0.25 * weight, rtol=1e-7)
                assert abs(cmd.diagnostics["normal_force_excess"]) < 1e-6 * weight
            else:
                assert _cop_cost(ctrl, state, lam) < _cop_cost(ctrl, state, lam_free)
    # least-norm and no sole in load transfer: the torques of (O1)-(O8), bit for bit
    state = tasks_at(robot, tasks, q0, np.zeros(robot.nv), rng, 0.5)
    tau, _, _, _ = free._solve(state)
    np.testing.assert_array_equal(free.compute(state, 0.5).tau, tau)
    assert free.internal_forces(state, free.compute(state, 0.5).diagnostics["foot_wrench_ref"], None, None, 14)[0] is None
