"""The floating base, made the same in both engines whatever Pinocchio's MJCF parser does with it.

MuJoCo's free-joint coordinates are the world pose of the body that holds the joint (the
joint frame *is* the body frame; the MJCF ``pos``/``quat`` of that body only sets ``qpos0``).
Pinocchio's free-flyer coordinates are the pose of the joint frame relative to its placement
``P`` in the world, and the base body is a frame ``F`` on that joint: the body's world pose is
``P · M(q) · F``. ``q_pin[0:7] = qpos[0:7]`` (quaternion reordered) is exact for every q iff
``P · M · F = M`` for every pose M, i.e. iff ``P = F = I``. Parsers differ (measured): pin 4.1
gives ``P = I``; pin 3.8.0 puts the MJCF body offset into ``P`` (HOAP-2: 0.2249 m in z).

:func:`anchor_free_joint` derives ``P`` and ``F`` from the built model and re-anchors it (the
joint's content is re-expressed in the body frame ``F``, then ``P := I``), which leaves the
kinematic tree unchanged; :func:`neutral_pose_mismatch` then compares MuJoCo's compiled body
and site poses at ``qpos0`` with Pinocchio's frames at the mapped q, and
:func:`check_neutral_pose` refuses a pair of models that disagree (docs/base-frame.md).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from wbc.errors import ModelMismatchError

NEUTRAL_TOL = 1e-9      # [m] (and [rad] on orientations): agreement required at qpos0


def body_frame_id(model: pin.Model, body: str) -> int:
    """Id of the BODY frame ``body`` (sites may share the name: the frame type disambiguates)."""
    return model.getFrameId(body, pin.FrameType.BODY)


def anchor_free_joint(model: pin.Model, base_body: str) -> pin.SE3:
    """Make the free joint's frame the base body's frame with identity placement (in place).

    Returns the base body's pose at ``pin.neutral`` before the change, ``P·F`` — the offset
    this Pinocchio version's parser had put on the free joint (identity when there was none).
    """
    fid = body_frame_id(model, base_body)
    P = model.jointPlacements[1].copy()
    F = model.frames[fid].placement.copy()
    offset = P * F
    if not F.isIdentity(1e-15):
        reexpress_free_joint(model, F.inverse())
    model.jointPlacements[1] = pin.SE3.Identity()
    return offset


def reexpress_free_joint(model: pin.Model, X: pin.SE3) -> None:
    """Write joint 1's content in the frame X (in place): its spatial inertia, the placements of
    its child joints and of its frames are premultiplied by X (``X = F⁻¹`` re-anchors on F)."""
    model.inertias[1] = model.inertias[1].se3Action(X)
    for j in range(2, model.njoints):
        if model.parents[j] == 1:
            model.jointPlacements[j] = X * model.jointPlacements[j]
    for i, frame in enumerate(model.frames):
        if frame.parentJoint == 1:
            frame.placement = X * frame.placement
            model.frames[i] = frame


def neutral_pose_mismatch(mj_model: mujoco.MjModel, pin_model: pin.Model, q: np.ndarray) -> tuple[float, str]:
    """Largest disagreement [m or rad] between MuJoCo's bodies/sites at ``qpos0`` and Pinocchio's
    frames of the same names at ``q`` (the mapped qpos0), and the name where it occurs."""
    d = mujoco.MjData(mj_model)
    mujoco.mj_kinematics(mj_model, d)
    data = pin_model.createData()
    pin.framesForwardKinematics(pin_model, data, q)
    worst, where = 0.0, ""
    for fid, frame in enumerate(pin_model.frames):
        if frame.type == pin.FrameType.BODY:
            i = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, frame.name)
            pos, rot = (d.xpos[i], d.xmat[i]) if i > 0 else (None, None)
        elif frame.type == pin.FrameType.OP_FRAME:
            i = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, frame.name)
            pos, rot = (d.site_xpos[i], d.site_xmat[i]) if i >= 0 else (None, None)
        else:
            continue
        if pos is None:
            continue
        oMf = data.oMf[fid]
        err_p = float(np.linalg.norm(oMf.translation - pos))
        err_r = float(np.linalg.norm(pin.log3(oMf.rotation.T @ rot.reshape(3, 3))))
        if max(err_p, err_r) > worst:
            worst, where = max(err_p, err_r), frame.name
    return worst, where


def check_neutral_pose(mj_model: mujoco.MjModel, pin_model: pin.Model, q: np.ndarray, source: str) -> None:
    """Raise :class:`~wbc.errors.ModelMismatchError` (one line) if the models disagree at qpos0."""
    worst, where = neutral_pose_mismatch(mj_model, pin_model, q)
    if not worst <= NEUTRAL_TOL:
        raise ModelMismatchError(
            f"{source}: MuJoCo {mujoco.__version__} and Pinocchio {pin.__version__} disagree on the "
            f"neutral pose by {worst:.4g} m (at {where!r}; tolerance {NEUTRAL_TOL:g}); this Pinocchio "
            f"is outside the tested range")
