"""Every task kind against its definition, on HOAP-2 and G1: the error at a perturbed state
(known offsets of the base), J against a central difference of the task position along v,
the drift against a central difference of J v (J̇ v), the references from the gains; the
TaskSet's order, look-ups and stacked views; the scenario's weights and priorities."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tests.conftest import random_states, scenario_tasks, scenario_variant
from wbc.model import Robot

EPS = 1e-6
ROBOTS = {"hoap2": "paper-wipe", "g1": "paper-wipe-g1"}
PHI = np.array([0.03, -0.02, 0.05])          # base rotation offset, world axes [rad]
DELTA = np.array([0.01, -0.02, 0.015])       # base translation offset [m]


def _with_gains(raw):
    tasks = raw["tasks"]
    tasks["feet"] = {"kp": 50.0, "kd": 5.0}
    tasks["trunk"] = {"kp": 30.0, "kd": 7.0, "offset": [0.0, 0.02, -0.01]}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def case(request):
    """(robot, scenario, q0, TaskSet) with every task kind and non-zero contact gains."""
    robot = Robot(request.param)
    sc, q0, tasks = scenario_tasks(robot, scenario_variant(ROBOTS[request.param], _with_gains))
    return robot, sc, q0, tasks


def _snapshot(tasks, robot, q, v, t=0.0):
    """{task name: (J, drift, acc_ref, error)} (copies) at (q, v)."""
    state = robot.update(q, v, t)
    tasks.update(t, state)
    return {task.name: (task.J.copy(), task.drift.copy(), task.acc_ref.copy(), task.error.copy())
            for task in tasks}


def _positions(robot, q) -> dict:
    """Task positions from Pinocchio's forward kinematics: vectors, or rotation matrices."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    out = {"com": pin.centerOfMass(robot.model, data, q), "posture": q[7:].copy(),
           "trunk": pin.Quaternion(q[3:7]).matrix()}
    for name, fid in zip(robot.hand_names, robot.hand_fids):
        out[name] = data.oMf[fid].translation.copy()
    for name, fid in zip(robot.foot_names, robot.foot_fids):
        out[name] = (data.oMf[fid].translation.copy(), data.oMf[fid].rotation.copy())
    return out


def _rate(plus, minus):
    """Central difference of a position: vectors, rotations (log3(R₊ R₋ᵀ), world axes) and
    (position, rotation) pairs [linear; angular]."""
    if isinstance(plus, tuple):
        return np.concatenate([_rate(plus[0], minus[0]), _rate(plus[1], minus[1])])
    if plus.ndim == 2:
        return pin.log3(plus @ minus.T) / (2 * EPS)
    return (plus - minus) / (2 * EPS)


def test_every_kind_is_present(case):
    _, _, _, tasks = case
    assert {t.kind for t in tasks} == {"contact", "hand", "com", "momentum", "trunk", "posture"}


def test_jacobians_are_the_rate_of_the_task_position(case):
    """J v = d/dt (task position) along v (pin.integrate), for every kind with a position."""
    robot, _, q0, tasks = case
    for q, v in random_states(robot, 6, seed=31):
        q = pin.interpolate(robot.model, q0, q, 0.3)
        snap = _snapshot(tasks, robot, q, v)
        plus = _positions(robot, pin.integrate(robot.model, q, EPS * v))
        minus = _positions(robot, pin.integrate(robot.model, q, -EPS * v))
        for task in tasks:
            if task.kind == "momentum":
                continue                         # A_G v = h_G against MuJoCo: test_bridge
            J = snap[task.name][0]
            np.testing.assert_allclose(J @ v, _rate(plus[task.name], minus[task.name]), atol=1e-6,
                                       err_msg=task.name)


def test_drifts_are_the_rate_of_J_v(case):
    """drift = J̇ v = d/dt (J v) along v at v̇ = 0, for every kind (trunk and posture: exactly 0)."""
    robot, _, q0, tasks = case
    for q, v in random_states(robot, 6, seed=32):
        q = pin.interpolate(robot.model, q0, q, 0.3)
        snap = _snapshot(tasks, robot, q, v)
        plus = _snapshot(tasks, robot, pin.integrate(robot.model, q, EPS * v), v)
        minus = _snapshot(tasks, robot, pin.integrate(robot.model, q, -EPS * v), v)
        for task in tasks:
            fd = (plus[task.name][0] @ v - minus[task.name][0] @ v) / (2 * EPS)
            scale = max(1.0, np.abs(fd).max())
            np.testing.assert_allclose(snap[task.name][1], fd, atol=1e-6 * scale, err_msg=task.name)
        for name in ("trunk", "posture"):
            assert not snap[name][1].any()


def _offset_base(robot, q0, rot=np.zeros(3), shift=np.zeros(3)):
    """q0 with the whole robot rotated by exp3(rot) about the base origin and shifted by ``shift``."""
    q = q0.copy()
    R = pin.exp3(rot) @ pin.Quaternion(q0[3:7]).matrix()
    q[3:7] = pin.Quaternion(R).coeffs()
    q[:3] += shift
    return q


def test_errors_at_a_shifted_and_rotated_robot(case):
    """The robot rigidly rotated by φ about its base origin and shifted by δ, at rest: CoM, hand and
    foot position errors are −(displacement of the point), foot and trunk orientation errors −φ
    (trunk: relative to its offset target), posture and momentum errors 0."""
    robot, sc, q0, tasks = case
    base0 = q0[:3].copy()
    ref = _snapshot(tasks, robot, q0, np.zeros(robot.nv))
    q = _offset_base(robot, q0, PHI, DELTA)
    snap = _snapshot(tasks, robot, q, np.zeros(robot.nv))
    R = pin.exp3(PHI)
    moved = lambda p: base0 + DELTA + R @ (p - base0) - p     # noqa: E731 - displacement of a point
    p0 = _positions(robot, q0)
    err = {name: s[3] for name, s in snap.items()}
    np.testing.assert_allclose(err["com"], -moved(p0["com"]), atol=1e-12)
    for name in robot.hand_names:
        np.testing.assert_allclose(err[name], ref[name][3] - moved(p0[name]), atol=1e-12)
    for name in robot.foot_names:
        np.testing.assert_allclose(err[name], np.concatenate([-moved(p0[name][0]), -PHI]), atol=1e-12)
    offset = np.array(sc.raw["tasks"]["trunk"]["offset"])
    np.testing.assert_allclose(err["trunk"], pin.log3(pin.exp3(offset) @ pin.exp3(-PHI)), atol=1e-12)
    np.testing.assert_allclose(ref["trunk"][3], offset, atol=1e-12)
    assert not err["posture"].any()
    np.testing.assert_allclose(err["momentum"], np.concatenate([robot.mass * err["com"], np.zeros(3)]), atol=1e-12)


def _driven_errors(robot, tasks, name, q, v, t0, rows, steps=400, dt=1e-5):
    """Drive the robot (Pinocchio kinematics, no other task) with the least-norm v̇ for which
    task ``name`` gets its reference, J v̇ + drift = acc_ref; the task's error rows at each step."""
    errors = []
    for k in range(steps):
        t = t0 + k * dt
        state = robot.update(q, v, t)
        tasks.update(t, state)
        task = tasks[name]
        errors.append(task.error[rows].copy())
        vdot = np.linalg.pinv(task.J) @ (task.acc_ref - task.drift)
        v = v + dt * vdot
        q = pin.integrate(robot.model, q, dt * v)
    return np.array(errors)


def test_references_give_the_gains_error_dynamics(case):
    """A task whose acceleration J v̇ + drift equals its acc_ref has an error e (desired −
    actual position) that obeys ë + K_d ė + K_p e = 0 with the scenario's gains: CoM, every hand
    (on its trajectory), every sole's position. Central differences of the driven error series,
    residual below 1e-3 of K_p |e|."""
    robot, sc, q0, tasks = case
    q, v = next(random_states(robot, 1, seed=33))
    q = pin.interpolate(robot.model, _offset_base(robot, q0, PHI, DELTA), q, 0.05)
    v = 0.2 * v
    g = {s.name: s for s in sc.task_specs}
    dt = 1e-5
    checked = [("com", slice(0, 3))] + [(h, slice(0, 3)) for h in robot.hand_names]
    checked += [(f, slice(0, 3)) for f in robot.foot_names]
    for name, rows in checked:
        kp, kd = g[name].kp, g[name].kd
        assert kp > 0 and kd > 0, name
        e = _driven_errors(robot, tasks, name, q, v, 0.7, rows, dt=dt)
        edd = (e[2:] - 2 * e[1:-1] + e[:-2]) / dt**2
        ed = (e[2:] - e[:-2]) / (2 * dt)
        residual = np.abs(edd + kd * ed + kp * e[1:-1]).max()
        assert residual <= 1e-3 * kp * np.abs(e).max(), (name, residual, kp * np.abs(e).max())


def test_force_sign_is_negated_once_in_the_task(case):
    """force_on_robot_ref = −force_ref = −(f_des + K_Hf (f_des − f_meas)) on force axes, 0 elsewhere."""
    robot, sc, q0, tasks = case
    state = robot.update(q0, np.zeros(robot.nv), 1.0)
    f_meas = np.array([[0.4 * robot.mass, 0.1, 0.0], [0.0, 0.0, 0.0]])
    tasks.set_measured_forces(f_meas)
    tasks.update(1.0, state)
    hand = tasks[sc.wall.hand]
    f_des = hand.desired(1.0)[3]
    want = hand.S * (f_des + hand.spec.kf * (f_des - f_meas[0]))
    assert hand.S.sum() == 1 and np.abs(want).max() > 0
    np.testing.assert_allclose(hand.force_ref, want, atol=1e-12)
    np.testing.assert_array_equal(hand.force_on_robot_ref, -hand.force_ref)
    stack = tasks.stacked("hand")
    np.testing.assert_array_equal(stack.force_on_robot_ref, -stack.force_ref)


def test_taskset_order_lookup_and_stacked_views(case):
    """Fixed order (contacts, hands, com, momentum, trunk, posture), look-up by name and kind;
    the stacked arrays equal the tasks' rows, are read-only views where the rows are consecutive
    (hands, contacts), and follow every update."""
    robot, _, q0, tasks = case
    kinds = [t.kind for t in tasks]
    assert kinds == ["contact"] * len(robot.foot_names) + ["hand"] * len(robot.hand_names) + \
        ["com", "momentum", "trunk", "posture"]
    assert [t.name for t in tasks.of_kind("hand")] == list(robot.hand_names)
    assert tasks[robot.hand_names[-1]].kind == "hand" and robot.hand_names[-1] in tasks
    with pytest.raises(KeyError):
        tasks["no-such-task"]
    for q, v in random_states(robot, 3, seed=34):
        q = pin.interpolate(robot.model, q0, q, 0.3)
        tasks.update(0.5, robot.update(q, v, 0.5))
        for kind in ("hand", "contact"):
            stack, members = tasks.stacked(kind), tasks.of_kind(kind)
            for name in ("J", "drift", "acc_ref", "S", "weight"):
                got = getattr(stack, name)
                np.testing.assert_array_equal(got, np.concatenate([getattr(t, name) for t in members]))
                assert not got.flags.writeable
            assert np.shares_memory(stack.J, robot.update(q, v, 0.5).hand_jac if kind == "hand"
                                    else robot.update(q, v, 0.5).foot_jac)
        assert tasks.stacked("com").force_ref is None          # no task of the stack has force rows
        with pytest.raises(AttributeError):
            tasks.stacked("com").acc_reference
        mixed = tasks.stacked((tasks["com"], tasks["trunk"]))     # not consecutive: copied rows
        np.testing.assert_array_equal(mixed.J, np.vstack([tasks["com"].J, tasks["trunk"].J]))
        np.testing.assert_array_equal(mixed.acc_ref, np.concatenate([tasks["com"].acc_ref, tasks["trunk"].acc_ref]))


def test_default_weights_and_priorities():
    """The defaults reproduce the QP's former weights; priorities hands 1, CoM/momentum/trunk 2,
    posture 3, contacts 0; a scenario sets them per task (a number or one per row)."""
    robot = Robot("hoap2")
    _, _, tasks = scenario_tasks(robot, scenario_variant("paper-wipe", lambda raw: raw["tasks"].update(trunk={})))
    hand = tasks["right_hand"]
    np.testing.assert_array_equal(hand.weight, [1e4] * 3)
    np.testing.assert_array_equal(hand.force_weight, [1e6] * 3)
    np.testing.assert_array_equal(tasks["com"].weight, [1e4] * 3)
    np.testing.assert_array_equal(tasks["momentum"].weight, [0, 0, 0, 1e2, 1e2, 1e2])
    np.testing.assert_array_equal(tasks["posture"].weight, [1e-2] * robot.nj)
    assert {t.name: t.priority for t in tasks} == {"right_foot": 0, "left_foot": 0, "right_hand": 1, "left_hand": 1,
                                                  "com": 2, "momentum": 2, "trunk": 2, "posture": 3}

    def mutate(raw):
        raw["tasks"]["com"].update(weight=[1.0, 2.0, 3.0], priority=4)
        raw["tasks"]["hands"]["left_hand"].update(weight=5.0, force_weight=[1.0, 0.0, 2.0])
    _, _, tasks = scenario_tasks(robot, scenario_variant("paper-wipe", mutate))
    np.testing.assert_array_equal(tasks["com"].weight, [1.0, 2.0, 3.0])
    assert tasks["com"].priority == 4 and list(tasks.levels()) == [1, 2, 3, 4]
    np.testing.assert_array_equal(tasks["left_hand"].weight, [5.0] * 3)
    np.testing.assert_array_equal(tasks["left_hand"].force_weight, [1.0, 0.0, 2.0])


@pytest.mark.parametrize("scenario", ["paper-wipe", "com-sway"])
def test_desired_values_in_place_equal_a_fresh_evaluation(scenario):
    """The desired positions, rates and forces the tasks write in place each update (skipped
    once every trajectory holds its final value) equal ``desired(t)`` evaluated afresh, bit for
    bit, with time moving on, past the end of the script, and back."""
    robot = Robot("hoap2")
    _, q0, tasks = scenario_tasks(robot, scenario)
    state = robot.update(q0, np.zeros(robot.nv), 0.0)
    hands, com = tasks.of_kind("hand"), tasks["com"]
    arrays = [(h.pos_des, h.vel_des, h.acc_des, h.force_des) for h in hands] + [(com.com_des, com.com_vel_des)]
    end = max(tr.end_time for h in hands for tr in h.spec.position + h.spec.force)
    end = max([end] + [tr.end_time for tr in com.spec.trajectory])
    assert end > 0.5
    for t in [*np.linspace(0.0, end, 23), end + 0.1, end + 2.0, 0.3 * end, end + 1.0, end + 1.5]:
        tasks.update(t, state)
        for h in hands:
            pos, vel, acc, f_des = h.desired(t)
            for got, want in ((h.pos_des, pos), (h.vel_des, vel), (h.acc_des, acc), (h.force_des, h.S * f_des)):
                np.testing.assert_array_equal(got, want)
        pos, vel, acc = com.desired(t)
        for got, want in ((com.com_des, pos), (com.com_vel_des, vel), (com.com_acc_des, acc)):
            np.testing.assert_array_equal(got, want)
    now = [(h.pos_des, h.vel_des, h.acc_des, h.force_des) for h in hands] + [(com.com_des, com.com_vel_des)]
    assert all(a is b for old, new in zip(arrays, now) for a, b in zip(old, new))      # the same objects


# -- contacts that change: the schedule, the swing task, the membership -------------------------
def _swing_schedule(robot, state0, foot=0, lift=0.02, forward=0.0):
    """Foot ``foot`` unloads over [0.1, 0.2), swings over [0.2, 0.6) (``forward`` [m] in x, apex
    ``lift``) and loads over [0.6, 0.7)."""
    from wbc.tasks import ContactSchedule, FootPhases, PhaseSpec, SwingTarget

    phases = (PhaseSpec("unload", 0.1, 0.2), PhaseSpec("swing", 0.2, 0.6, SwingTarget((forward, 0, 0), apex=lift)),
              PhaseSpec("load", 0.6, 0.7))
    return ContactSchedule(robot.foot_names, (FootPhases(robot.foot_names[foot], phases),),
                           state0.foot_pos, state0.foot_rot)


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def swing_case(request):
    """(robot, q0, TaskSet) whose first foot swings over [0.2, 0.6)."""
    from wbc.tasks import TaskSet

    robot = Robot(request.param)
    sc = scenario_variant(ROBOTS[request.param], _with_gains)
    q0 = robot.configuration(sc.initial.joints)
    state0 = robot.update(q0, np.zeros(robot.nv))
    return robot, q0, TaskSet(sc, robot, state0, schedule=_swing_schedule(robot, state0))


def test_swing_jacobian_and_drift_are_the_rates_of_the_sole_pose(swing_case):
    """The swing task's J v = d/dt [p; R] (log3 of the rotation's central difference) and its
    drift = d/dt (J v) at v̇ = 0, at random states in the middle of the swing."""
    robot, q0, tasks = swing_case
    name = f"{robot.foot_names[0]}_swing"
    for q, v in random_states(robot, 4, seed=33):
        q = pin.interpolate(robot.model, q0, q, 0.3)
        snap = _snapshot(tasks, robot, q, v, t=0.4)
        assert name in snap
        plus = _positions(robot, pin.integrate(robot.model, q, EPS * v))
        minus = _positions(robot, pin.integrate(robot.model, q, -EPS * v))
        np.testing.assert_allclose(snap[name][0] @ v, _rate(plus[robot.foot_names[0]], minus[robot.foot_names[0]]),
                                   atol=1e-6)
        sp = _snapshot(tasks, robot, pin.integrate(robot.model, q, EPS * v), v, t=0.4)
        sm = _snapshot(tasks, robot, pin.integrate(robot.model, q, -EPS * v), v, t=0.4)
        fd = (sp[name][0] @ v - sm[name][0] @ v) / (2 * EPS)
        np.testing.assert_allclose(snap[name][1], fd, atol=1e-6 * max(1.0, np.abs(fd).max()))


def test_phases_load_membership_and_structure_version(swing_case):
    """phase, active and load of each contact through unload → swing → load; the swing task is a
    member (and active_contacts lacks the foot) exactly during the swing; the version changes at
    lift-off and at touch-down only."""
    robot, q0, tasks = swing_case
    state = robot.update(q0, np.zeros(robot.nv))
    right, left = tasks.of_kind("contact")
    seen = []
    for t, phase, load in [(0.0, "stance", 1.0), (0.15, "unload", 0.5), (0.2, "swing", 0.0), (0.4, "swing", 0.0),
                           (0.625, "load", 0.25), (0.7, "stance", 1.0), (0.9, "stance", 1.0)]:
        tasks.update(t, state)
        assert (right.phase, left.phase) == (phase, "stance")
        assert right.load == pytest.approx(load, abs=1e-12) and left.load == 1.0
        assert right.active == (phase != "swing")
        assert tasks.active_contacts == ((left,) if phase == "swing" else (right, left))
        assert [s.name for s in tasks.of_kind("swing")] == ([f"{right.name}_swing"] if phase == "swing" else [])
        seen.append(tasks.structure_version)
    assert seen[1] == seen[0] and seen[2] == seen[0] + 1 and seen[3] == seen[2] and seen[4] == seen[2] + 1
    assert seen[6] == seen[4]
    assert tasks[f"{right.name}_swing"].kind == "swing"            # by name, even out of swing
    tasks.update(0.0, state)                                        # back to the start: a new version again
    assert tasks.structure_version == seen[6]                       # stance at 0 and at 0.9: same membership


def test_swing_reference_follows_the_trajectory_and_the_gains(swing_case):
    """In swing, acc_ref = A_des + K_d (V_des − V) + K_p e with the trajectory's pose at the apex
    (+lift over the lift-off pose at mid-swing), and the sole pose of the plan."""
    robot, q0, tasks = swing_case
    state = robot.update(q0, np.zeros(robot.nv))
    tasks.update(0.4, state)
    sw = tasks[f"{robot.foot_names[0]}_swing"]
    np.testing.assert_allclose(sw.pos_des, state.foot_pos[0] + [0, 0, 0.02], atol=1e-12)
    np.testing.assert_allclose(sw.error[:3], [0, 0, 0.02], atol=1e-12)
    s = sw.spec
    np.testing.assert_allclose(sw.acc_ref, sw.acc_des + s.kd * sw.vel_des + s.kp * sw.error, atol=1e-9)


def test_stacks_are_keyed_by_membership_and_retired_when_stale(swing_case):
    robot, q0, tasks = swing_case
    state = robot.update(q0, np.zeros(robot.nv))
    tasks.update(0.0, state)
    feet = tasks.stacked("contact")
    both = tasks.stacked(tasks.active_contacts)
    first_level = tasks.stacked(tasks.levels()[1])
    assert feet.dim == both.dim == 12
    tasks.update(0.3, state)                       # the first foot in swing
    assert tasks.stacked("contact") is feet        # every contact is still a member: carried over
    assert tasks.stacked(tasks.active_contacts).dim == 6
    assert tasks.stacked("swing").dim == 6
    assert tasks.stacked(tasks.levels()[1]) is not first_level      # the swing task joined level 1
    np.testing.assert_array_equal(feet.J, state.foot_jac.reshape(-1, robot.nv))
    swing = tasks.stacked("swing")
    np.testing.assert_array_equal(swing.J, state.foot_jac[0])
    tasks.update(0.9, state)                       # touch-down: the swing task left the set
    with pytest.raises(RuntimeError, match="structure_version"):
        swing.J
    assert tasks.stacked("swing").dim == 0


def test_sole_trajectory_rates_and_ends():
    """SwingTrajectory: velocity and acceleration are the central differences of pose and
    velocity; it starts and ends at rest at the two poses, reaches the apex above the higher end
    and holds it."""
    from wbc.tasks import SwingTrajectory

    R0, R1 = pin.exp3(np.array([0.0, 0.0, 0.1])), pin.exp3(np.array([0.05, -0.02, 0.3]))
    tr = SwingTrajectory(1.0, 2.0, [0.0, 0.1, 0.05], R0, [0.04, 0.1, 0.08], R1, apex=0.02, hold=0.2)
    h = 1e-6
    for t in np.linspace(1.01, 1.99, 23):
        (pp, Rp), (pm, Rm) = tr.pose(t + h), tr.pose(t - h)
        fd = np.concatenate([(pp - pm) / (2 * h), pin.log3(Rp @ Rm.T) / (2 * h)])
        np.testing.assert_allclose(tr.velocity(t), fd, atol=1e-6)
        np.testing.assert_allclose(tr.acceleration(t), (tr.velocity(t + h) - tr.velocity(t - h)) / (2 * h), atol=1e-4)
    for t, (p, R) in ((1.0, ([0.0, 0.1, 0.05], R0)), (2.0, ([0.04, 0.1, 0.08], R1))):
        np.testing.assert_allclose(tr.pose(t)[0], p, atol=1e-15)
        np.testing.assert_allclose(tr.pose(t)[1], R, atol=1e-12)
        assert not tr.velocity(t).any() and not tr.acceleration(t).any()
    assert tr.pose(1.45)[0][2] == pytest.approx(0.10) and tr.pose(1.55)[0][2] == pytest.approx(0.10)
    assert max(tr.pose(t)[0][2] for t in np.linspace(1, 2, 101)) == pytest.approx(0.10)


def test_a_ready_sole_trajectory_drives_the_swing_task(swing_case):
    """A phase may carry any SoleTrajectory (a walking generator's): the swing task follows it,
    and the foot's planned pose after touch-down is that trajectory's end pose."""
    from wbc.tasks import ContactSchedule, FootPhases, PhaseSpec, TaskSet

    robot, q0, tasks = swing_case
    state0 = robot.update(q0, np.zeros(robot.nv))

    class Circle:                       # the sole circles 10 mm in x-z, constant orientation
        start, end = 0.2, 0.6

        def pose(self, t):
            a = 2 * np.pi * (t - self.start) / (self.end - self.start)
            return state0.foot_pos[0] + 0.01 * np.array([np.sin(a), 0.0, 1.0 - np.cos(a)]), state0.foot_rot[0]

        def velocity(self, t):
            w = 2 * np.pi / (self.end - self.start)
            a = w * (t - self.start)
            return np.concatenate([0.01 * w * np.array([np.cos(a), 0.0, np.sin(a)]), np.zeros(3)])

        def acceleration(self, t):
            w = 2 * np.pi / (self.end - self.start)
            a = w * (t - self.start)
            return np.concatenate([0.01 * w * w * np.array([-np.sin(a), 0.0, np.cos(a)]), np.zeros(3)])

    phases = (PhaseSpec("unload", 0.1, 0.2), PhaseSpec("swing", 0.2, 0.6, trajectory=Circle()), PhaseSpec("load", 0.6, 0.7))
    schedule = ContactSchedule(robot.foot_names, (FootPhases(robot.foot_names[0], phases),),
                               state0.foot_pos, state0.foot_rot)
    ts = TaskSet(tasks.scenario, robot, state0, schedule=schedule)
    ts.update(0.3, state0)
    sw = ts[f"{robot.foot_names[0]}_swing"]
    np.testing.assert_allclose(sw.pos_des, Circle().pose(0.3)[0], atol=1e-15)
    np.testing.assert_allclose(sw.acc_des, Circle().acceleration(0.3), atol=1e-15)
    ts.update(0.65, state0)
    np.testing.assert_allclose(ts[robot.foot_names[0]].pos0, Circle().pose(0.6)[0], atol=1e-15)
