"""MJCF → URDF export: the URDF read by Pinocchio and by placo is our robot (≤ 1e-9 at random states)."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from tests.conftest import random_states
from wbc.errors import RobotDescriptionError
from wbc.model.urdf_export import coordinate_maps, export_urdf, mjcf_to_urdf

TOL = 1e-9


@pytest.fixture(scope="module")
def urdf(robot, tmp_path_factory):
    return export_urdf(robot.description.mjcf, robot.description.base_body,
                       tmp_path_factory.mktemp("urdf") / "hoap2.urdf", "hoap2")


def _site_names(robot):
    return [f.name for f in robot.model.frames if f.type == pin.FrameType.OP_FRAME]


def _compare(robot, mass, frame_pose, dynamics, iq, iv):
    """mass, every site frame, M and g of a second model against ours at 20 random states."""
    assert abs(mass - robot.mass) <= TOL
    for q, v in random_states(robot, 20, seed=11):
        s = robot.update(q, v)
        pin.framesForwardKinematics(robot.model, robot.data, q)
        M, g = dynamics(q[iq], v[iv])
        np.testing.assert_allclose(M, s.M[np.ix_(iv, iv)], atol=TOL, rtol=0)
        np.testing.assert_allclose(g, s.g[iv], atol=TOL, rtol=0)
        for name in _site_names(robot):
            ours = robot.data.oMf[robot.model.getFrameId(name, pin.FrameType.OP_FRAME)].homogeneous
            np.testing.assert_allclose(frame_pose(name), ours, atol=TOL, rtol=0)


def test_pinocchio_urdf_model_equals_ours(robot, urdf):
    u = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    d = u.createData()
    iq, iv = coordinate_maps(robot.model, u)

    def dyn(q, v):
        pin.framesForwardKinematics(u, d, q)
        M = pin.crba(u, d, q)
        return np.triu(M) + np.triu(M, 1).T, pin.computeGeneralizedGravity(u, d, q)

    # frames are read after dyn() ran at the same q (framesForwardKinematics inside dyn)
    _compare(robot, pin.computeTotalMass(u), lambda name: d.oMf[u.getFrameId(name, pin.FrameType.BODY)].homogeneous,
             dyn, iq, iv)


def test_placo_model_equals_ours(robot, urdf):
    placo = pytest.importorskip("placo")
    pr = placo.RobotWrapper(str(urdf), 0)
    iq, iv = coordinate_maps(robot.model, pr.model)

    def dyn(q, v):
        pr.state.q, pr.state.qd = q, v
        pr.update_kinematics()
        return pr.mass_matrix(), pr.generalized_gravity()

    _compare(robot, pr.total_mass(), pr.get_T_world_frame, dyn, iq, iv)


def test_export_refuses_a_site_named_like_a_body(robot, tmp_path):
    spec = mujoco.MjSpec.from_file(str(robot.description.mjcf))
    spec.body("r_foot").add_site(name="r_shank")
    with pytest.raises(RobotDescriptionError, match="r_shank"):
        mjcf_to_urdf(spec.compile(), robot.description.base_body)


def test_export_keeps_an_off_origin_joint_anchor(robot):
    """A hinge whose anchor is not the body origin: the link frame moves to the anchor, the robot stays."""
    spec = mujoco.MjSpec.from_file(str(robot.description.mjcf))
    spec.joint("r_elbow").pos = [0.01, -0.02, 0.03]
    m = spec.compile()
    u = pin.buildModelFromXML(mjcf_to_urdf(m, robot.description.base_body), pin.JointModelFreeFlyer())
    d = u.createData()
    mj = mujoco.MjData(m)
    rng = np.random.default_rng(4)
    for _ in range(5):
        mj.qpos[7:] = rng.uniform(-1, 1, size=m.nq - 7)
        mujoco.mj_kinematics(m, mj)
        q = pin.neutral(u)
        q[:3] = mj.qpos[:3]
        for j in range(2, u.njoints):
            q[u.idx_qs[j]] = mj.qpos[m.joint(u.names[j]).qposadr[0]]
        pin.framesForwardKinematics(u, d, q)
        sid = m.site("r_hand").id
        np.testing.assert_allclose(d.oMf[u.getFrameId("r_hand", pin.FrameType.BODY)].translation,
                                   mj.site_xpos[sid], atol=TOL)
