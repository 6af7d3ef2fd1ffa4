"""MuJoCo <-> Pinocchio exactness at 20 random states, for every shipped robot.

Tolerances are absolute on quantities of order one for HOAP-2 (6.3 kg) and scale with the largest
entry of the compared quantity for the heavier robots (``_tol``)."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from tests.conftest import exactness_model, random_states
from wbc.model import Bridge, Robot
from wbc.model.actuators import torque_limits
from wbc.model.description import shipped_robots


@pytest.fixture(scope="module", params=shipped_robots())
def robot(request) -> Robot:
    return Robot(request.param)


@pytest.fixture(scope="module")
def mj_model(robot) -> mujoco.MjModel:
    return exactness_model(robot)


@pytest.fixture(scope="module")
def bridge(robot, mj_model) -> Bridge:
    return Bridge(mj_model, robot.model, robot.description.free_joint)


def close(actual, desired, atol):
    """assert_allclose with ``atol`` relative to max(1, max |desired|)."""
    desired = np.asarray(desired)
    np.testing.assert_allclose(actual, desired, atol=atol * max(1.0, float(np.max(np.abs(desired)))), rtol=0)


def _mj_data(mj_model, bridge, q, v):
    d = mujoco.MjData(mj_model)
    d.qpos[:] = bridge.q_to_mj(q)
    d.qvel[:] = bridge.v_to_mj(q, v)
    mujoco.mj_forward(mj_model, d)
    return d


def _T(bridge, q):
    """v_mj = T v_pin."""
    R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
    T = np.zeros((bridge.nv_mj, bridge.nv_mj))
    T[0:3, 0:3] = R
    T[3:6, 3:6] = np.eye(3)
    T[bridge.mj_jv, bridge.pin_jv] = 1.0
    return T


def test_round_trips(robot, mj_model, bridge, states):
    rng = np.random.default_rng(1)
    for q, v in states:
        qpos = bridge.q_to_mj(q)
        np.testing.assert_allclose(bridge.q_to_pin(qpos), q, atol=1e-15)
        np.testing.assert_allclose(bridge.v_to_pin(qpos, bridge.v_to_mj(q, v)), v, atol=1e-14)
        a = rng.normal(size=robot.nv)
        np.testing.assert_allclose(bridge.a_to_pin(qpos, bridge.v_to_mj(q, v), bridge.a_to_mj(q, v, a)), a,
                                   atol=1e-13)
        f = rng.normal(size=robot.nv)
        np.testing.assert_allclose(bridge.force_to_pin(qpos, bridge.force_to_mj(q, f)), f, atol=1e-14)


def test_joint_order_by_name(robot, mj_model, bridge):
    for k, name in enumerate(robot.joint_names):
        jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert mj_model.jnt_dofadr[jid] == bridge.mj_jv[k]
        assert robot.model.idx_vs[robot.model.getJointId(name)] == bridge.pin_jv[k]
        assert mj_model.actuator_trnid[bridge.ctrl_idx[k], 0] == jid


def test_mass_matrix_equal(robot, mj_model, bridge, states):
    for q, v in states:
        d = _mj_data(mj_model, bridge, q, v)
        M_mj = np.zeros((robot.nv, robot.nv))
        mujoco.mj_fullM(mj_model, d, M_mj)
        T = _T(bridge, q)
        s = robot.update(q, v)
        close(s.M, T.T @ M_mj @ T, 1e-12)


def test_forward_dynamics_equal_mujoco_qacc(robot, mj_model, bridge, states):
    """Pinocchio ABA under torques + base wrench, mapped to MuJoCo coordinates, equals qacc."""
    rng = np.random.default_rng(2)
    limits = torque_limits(robot)
    for q, v in states:
        d = mujoco.MjData(mj_model)
        d.qpos[:] = bridge.q_to_mj(q)
        d.qvel[:] = bridge.v_to_mj(q, v)
        tau = rng.uniform(-1, 1, size=robot.nj) * np.minimum(5.0, limits)   # inside ctrlrange
        bridge.tau_to_ctrl(tau, d.ctrl)
        d.qfrc_applied[bridge.mj_free_vadr:bridge.mj_free_vadr + 6] = rng.normal(size=6)
        mujoco.mj_forward(mj_model, d)
        f_pin = bridge.force_to_pin(d.qpos, d.qfrc_applied)
        f_pin[6:] += tau
        a_pin = pin.aba(robot.model, robot.data, q, v, f_pin)
        close(bridge.a_to_mj(q, v, a_pin), d.qacc, 1e-8)


def test_bias_and_gravity(robot, mj_model, bridge, states):
    """nle maps like a generalized force; state.g (from J_com) equals Pinocchio's RNEA gravity."""
    for q, v in states:
        d = _mj_data(mj_model, bridge, q, v)
        s = robot.update(q, v)
        # MuJoCo: M_mj qacc + qfrc_bias = qfrc. With T: Tᵀ(M_mj (T a + Ṫ v) + bias) = M a + nle.
        a = np.zeros(robot.nv)
        qacc = bridge.a_to_mj(q, v, a)
        M_mj = np.zeros((robot.nv, robot.nv))
        mujoco.mj_fullM(mj_model, d, M_mj)
        lhs = bridge.force_to_pin(d.qpos, M_mj @ qacc + d.qfrc_bias)
        close(s.nle, lhs, 1e-12)
        close(s.g, pin.computeGeneralizedGravity(robot.model, robot.data, q), 1e-12)


def test_frames_and_jacobians_equal_mujoco(robot, mj_model, bridge, states):
    desc = robot.description
    for q, v in states:
        d = _mj_data(mj_model, bridge, q, v)
        s = robot.update(q, v)
        T = _T(bridge, q)
        for i, h in enumerate(desc.hands):
            sid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, h.site)
            jacp = np.zeros((3, robot.nv))
            mujoco.mj_jacSite(mj_model, d, jacp, None, sid)
            np.testing.assert_allclose(s.hand_pos[i], d.site_xpos[sid], atol=1e-14)
            np.testing.assert_allclose(s.hand_jac[i], jacp @ T, atol=1e-13)
        for i, f in enumerate(desc.feet):
            sid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, f.site)
            jacp, jacr = np.zeros((3, robot.nv)), np.zeros((3, robot.nv))
            mujoco.mj_jacSite(mj_model, d, jacp, jacr, sid)
            np.testing.assert_allclose(s.foot_pos[i], d.site_xpos[sid], atol=1e-14)
            np.testing.assert_allclose(s.foot_rot[i], d.site_xmat[sid].reshape(3, 3), atol=1e-14)
            np.testing.assert_allclose(s.foot_jac[i], np.vstack([jacp, jacr]) @ T, atol=1e-13)


def test_com_and_momentum_equal_mujoco(robot, mj_model, bridge, states):
    base = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, robot.description.base_body)
    for q, v in states:
        d = _mj_data(mj_model, bridge, q, v)
        mujoco.mj_subtreeVel(mj_model, d)
        s = robot.update(q, v)
        mass = mj_model.body_subtreemass[base]
        assert mass == pytest.approx(s.mass, abs=1e-12)
        np.testing.assert_allclose(s.com, d.subtree_com[base], atol=1e-14)
        np.testing.assert_allclose(s.h_G[:3], mass * d.subtree_linvel[base], atol=1e-10)
        np.testing.assert_allclose(s.h_G[3:], d.subtree_angmom[base], atol=1e-10)
        np.testing.assert_allclose(s.A_G @ v, s.h_G, atol=1e-10)
        np.testing.assert_allclose(s.J_com @ v, s.com_vel, atol=1e-13)


def test_drifts_equal_finite_difference(robot):
    """J̇v for hands, feet, CoM and Ȧ_G v equal a central difference of J·v along v (pin.integrate)."""
    eps = 1e-6
    for q, v in random_states(robot, 20, seed=3):
        s = robot.update(q, v).copy()             # update overwrites the robot's one state
        sp = robot.update(pin.integrate(robot.model, q, eps * v), v).copy()
        sm = robot.update(pin.integrate(robot.model, q, -eps * v), v)
        fd = lambda get: (get(sp) @ v - get(sm) @ v) / (2 * eps)  # noqa: E731
        for i in range(len(robot.hand_names)):
            np.testing.assert_allclose(s.hand_drift[i], fd(lambda st: st.hand_jac[i]), atol=1e-6)
        for i in range(len(robot.foot_names)):
            np.testing.assert_allclose(s.foot_drift[i], fd(lambda st: st.foot_jac[i]), atol=1e-6)
        np.testing.assert_allclose(s.com_drift, fd(lambda st: st.J_com), atol=1e-6)
        np.testing.assert_allclose(s.dA_G @ v, fd(lambda st: st.A_G), atol=1e-6)


def _perturbed_base(model: pin.Model, G: pin.SE3, P: pin.SE3) -> pin.Model:
    """The same robot with the free joint's content expressed in a frame G and placed at P."""
    from wbc.model.base_frame import reexpress_free_joint

    m = model.copy()
    reexpress_free_joint(m, G)
    m.jointPlacements[1] = P
    return m


def test_anchor_free_joint_undoes_any_parser_placement(robot, mj_model, bridge, states):
    """Wherever a parser puts the base offset (joint placement P, body frame F), anchoring gives
    back the robot whose free-joint coordinates are the base body's world pose, as in MuJoCo."""
    from wbc.model.base_frame import anchor_free_joint, body_frame_id, neutral_pose_mismatch

    assert robot.model.jointPlacements[1].isIdentity(0.0)
    base = body_frame_id(robot.model, robot.description.base_body)
    assert robot.model.frames[base].placement.isIdentity(0.0)
    # pin 4.x parses P = I; pin 3.8 puts the MJCF body offset (0 0 0.2249) into P
    z0 = mj_model.body(robot.description.base_body).pos
    assert np.allclose(robot.base_offset.translation, 0.0) or np.allclose(robot.base_offset.translation, z0)
    rng = np.random.default_rng(5)
    G, P = pin.SE3.Random(), pin.SE3.Random()
    G.translation, P.translation = rng.normal(scale=0.2, size=3), rng.normal(scale=0.2, size=3)
    m = _perturbed_base(robot.model, G, P)
    q0 = bridge.q_to_pin(mj_model.qpos0)
    assert neutral_pose_mismatch(mj_model, m, q0)[0] > 0.01
    # the re-expressed model is the same robot: placed at G⁻¹, at a base pose of identity every
    # frame, the CoM and the hinge rows of g are the original's (random hinge angles)
    same = _perturbed_base(robot.model, G, G.inverse())
    d0, d1 = robot.model.createData(), same.createData()
    for q, _ in states[:3]:
        q = q.copy()
        q[:7] = pin.neutral(robot.model)[:7]
        pin.framesForwardKinematics(robot.model, d0, q)
        pin.framesForwardKinematics(same, d1, q)
        for f in range(robot.model.nframes):
            np.testing.assert_allclose(d1.oMf[f].homogeneous, d0.oMf[f].homogeneous, atol=1e-12)
        np.testing.assert_allclose(pin.centerOfMass(same, d1, q), pin.centerOfMass(robot.model, d0, q), atol=1e-12)
        np.testing.assert_allclose(pin.computeGeneralizedGravity(same, d1, q)[6:],
                                   pin.computeGeneralizedGravity(robot.model, d0, q)[6:], atol=1e-12)
    offset = anchor_free_joint(m, robot.description.base_body)
    np.testing.assert_allclose((offset * G.inverse()).homogeneous, P.homogeneous, atol=1e-12)
    assert neutral_pose_mismatch(mj_model, m, q0)[0] < 1e-12
    data = m.createData()
    for q, v in states[:5]:
        s = robot.update(q, v)
        pin.crba(m, data, q)
        np.testing.assert_allclose(np.triu(data.M), np.triu(s.M), atol=1e-12)
        np.testing.assert_allclose(pin.computeGeneralizedGravity(m, data, q), s.g, atol=1e-12)


def test_bridge_refuses_models_that_disagree_at_qpos0(robot, mj_model):
    """One line naming both versions and the mismatch in metres (the pin 3.8 parser's 0.2249 m)."""
    from wbc.errors import ModelMismatchError
    from wbc.model import Bridge

    m = robot.model.copy()
    m.jointPlacements[1] = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.2249]))
    with pytest.raises(ModelMismatchError) as exc:
        Bridge(mj_model, m, robot.description.free_joint, "hoap2.toml")
    msg = str(exc.value)
    assert "\n" not in msg and mujoco.__version__ in msg and pin.__version__ in msg and "0.2249 m" in msg
