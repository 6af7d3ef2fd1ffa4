"""The controller's model of the robot: Pinocchio built from the shared MJCF.

``Robot.update(q, v, t)`` is the one place Pinocchio dynamics run during a control step; it
returns a :class:`~wbc.model.state.RobotState` that every task and controller reads.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from wbc.errors import RobotDescriptionError
from wbc.model.base_frame import anchor_free_joint
from wbc.model.bridge import Bridge
from wbc.model.description import RobotDescription, load_description
from wbc.model.mjcf_check import compile_mjcf
from wbc.model.state import RobotState
from wbc.state_update import state_update_path

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

class Robot:
    """Pinocchio model + robot description; Pinocchio joint order is the joint order of wbc.

    ``inertia_scale`` maps joint names (``root`` for the trunk) or ``"*"`` to a factor applied
    to the mass and rotational inertia of the bodies that joint moves: the controller's model
    can then differ from the plant (model-mismatch scenarios).
    """

    def __init__(self, description: RobotDescription | str | Path,
                 inertia_scale: Mapping[str, float] | None = None):
        if not isinstance(description, RobotDescription):
            description = load_description(description)
        self.description = description
        self.mj_model = compile_mjcf(description.mjcf)    # the MJCF as MuJoCo compiles it (checked)
        try:
            model = pin.buildModelFromMJCF(str(description.mjcf))
        except (ValueError, RuntimeError) as exc:
            raise RobotDescriptionError(str(description.mjcf), "mjcf", "an MJCF model Pinocchio reads",
                                        " ".join(str(exc).split())) from None
        _refuse_composite_joints(model, description.source)
        _refuse_joint_passives(description, self.mj_model)
        if model.joints[1].shortname() != "JointModelFreeFlyer":
            raise RobotDescriptionError(description.source, "free_joint", "a free joint at the base",
                                        model.joints[1].shortname())
        # Where the parser put the MJCF base offset depends on the Pinocchio version: re-anchor
        # the free joint on the base body (base_frame.py), then the bridge checks qpos0 agrees.
        self.base_offset = anchor_free_joint(model, description.base_body)
        self.bridge = Bridge(self.mj_model, model, description.free_joint, description.source)
        model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81, 0.0, 0.0, 0.0]))
        self.inertia_scale = dict(inertia_scale or {})
        if inertia_scale:
            self._scale_inertias(model, inertia_scale)
        self.model = model
        self.data = model.createData()          # the per-step pass (RobotState views it)
        self._scratch = model.createData()      # anything else (configurations), never the state's
        self.nq, self.nv = model.nq, model.nv
        self.joint_names: tuple[str, ...] = tuple(model.names[j] for j in range(2, model.njoints))
        self.nj = len(self.joint_names)
        self.hand_names = tuple(h.name for h in description.hands)
        self.foot_names = tuple(f.name for f in description.feet)
        self.hand_fids = tuple(self._frame(h.site, f"hands.{h.name}.site") for h in description.hands)
        self.foot_fids = tuple(self._frame(f.site, f"feet.{f.name}.site") for f in description.feet)
        self.limbs = {limb: np.array([self.joint_index(j, f"limbs.{limb}") for j in joints])
                      for limb, joints in description.limbs.items()}
        self.mass = float(pin.computeTotalMass(model))
        self.gravity = model.gravity.linear.copy()
        lo = model.lowerPositionLimit[7:].copy()
        hi = model.upperPositionLimit[7:].copy()
        self.joint_limits = (lo, hi)
        self.state_update = state_update_path()
        self._update = self._update_lean if self.state_update == "lean" else self._update_reference

    # -- names ------------------------------------------------------------------------------
    def _frame(self, name: str, key: str) -> int:
        """Id of the frame of MJCF site ``name`` (an OP_FRAME: a body of the same name is another frame)."""
        if self.model.existFrame(name, pin.FrameType.OP_FRAME):
            return self.model.getFrameId(name, pin.FrameType.OP_FRAME)
        other = [str(f.type).rsplit(".", 1)[-1].lower() for f in self.model.frames if f.name == name]
        what = f"a site of the MJCF ({name!r} is a {other[0]} frame, not a site)" if other else "a site of the MJCF"
        raise RobotDescriptionError(self.description.source, key, what, name)

    def joint_index(self, name: str, key: str = "joint") -> int:
        """Index of a hinge joint in the joint vector (0 .. nj-1)."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise RobotDescriptionError(self.description.source, key,
                                        f"a joint name ({', '.join(self.joint_names)})", name) from None

    def hand_index(self, name: str) -> int:
        return self.hand_names.index(name)

    @staticmethod
    def _scale_inertias(model: pin.Model, scale: Mapping[str, float]) -> None:
        default = scale.get("*", 1.0)
        for j in range(1, model.njoints):
            k = scale.get(model.names[j], default)
            if k != 1.0:
                inertia = model.inertias[j]
                model.inertias[j] = pin.Inertia(k * inertia.mass, inertia.lever, k * inertia.inertia)

    # -- configurations -----------------------------------------------------------------------
    def configuration(self, joints: Mapping[str, float], base_xy=(0.0, 0.0)) -> np.ndarray:
        """Configuration with the given joint angles [rad], base upright, soles resting at z = 0."""
        q = pin.neutral(self.model)
        for name, angle in joints.items():
            q[7 + self.joint_index(name)] = angle
        pin.framesForwardKinematics(self.model, self._scratch, q)
        sole_z = [self._scratch.oMf[f].translation[2] for f in self.foot_fids]
        q[0:2] = base_xy
        q[2] = -float(np.mean(sole_z))
        return q

    # -- the per-step cache ----------------------------------------------------------------------
    @cached_property
    def _state(self) -> RobotState:
        """The one state object: views of this robot's Pinocchio ``Data`` for what Pinocchio
        leaves unchanged until the next update, own buffers for the rest (RobotState docs)."""
        data = self.data
        base = data.oMi[1]
        # Eigen's matrices are column-major: M is symmetric (computeAllTerms fills both
        # triangles), so its transpose is the same matrix in C order; the other matrices are
        # copied into C-order buffers (C order keeps every product bit-identical downstream).
        views = {"M": data.M.T, "nle": data.nle, "com": data.com[0], "p_base": base.translation}
        state = RobotState(self, views)
        self._column_major = [(state.buffers[k], src) for k, src in (
            ("J_com", data.Jcom), ("A_G", data.Ag), ("R_base", base.rotation))]
        self._hand_frames = [data.oMf[f].translation for f in self.hand_fids]
        self._foot_frames = [(data.oMf[f].translation, data.oMf[f].rotation) for f in self.foot_fids]
        self._hg, self._vcom = data.hg.vector, data.vcom[0]
        # the lean path's plan: (destination, source) views copied every step, and per frame its
        # destination rows, made once
        w = state.buffers
        self._lean_terms = ((w["h_G"], self._hg), (w["com_vel"], self._vcom), *self._column_major)
        self._lean_frames = (*zip(w["hand_pos"], self._hand_frames),
                             *((w["foot_pos"][i], p) for i, (p, _) in enumerate(self._foot_frames)),
                             *((w["foot_rot"][i], r) for i, (_, r) in enumerate(self._foot_frames)))
        self._lean_hands = tuple(zip(self.hand_fids, w["hand_jac"], w["hand_drift"]))
        self._lean_feet = tuple(zip(self.foot_fids, w["foot_jac"], w["foot_drift"]))
        return state

    def update(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> RobotState:
        """Run Pinocchio once for (q, v) and return the robot's read-only :class:`RobotState`,
        its arrays overwritten in place (the same object every call; ``.copy()`` keeps one).

        The path is :attr:`state_update` (:func:`state_update_path`), fixed when the robot is made."""
        return self._update(q, v, t)

    def _update_lean(self, q: np.ndarray, v: np.ndarray, t: float) -> RobotState:
        """:meth:`_update_reference` with the copies planned once and one product for every J v
        (:meth:`RobotState.derive_lean`): the same Pinocchio calls in the same order."""
        model, data = self.model, self.data
        state = self._state
        w = state.buffers
        copyto, jacobian, acceleration = np.copyto, _frame_jacobian, _frame_acceleration
        copyto(w["q"], q)
        copyto(w["v"], v)
        _all_terms(model, data, q, v)
        for dst, src in self._lean_terms:        # before dccrba rewrites h_G and the CoM velocity
            copyto(dst, src)
        _frame_placements(model, data)
        for dst, src in self._lean_frames:
            copyto(dst, src)
        for f, jac, drift in self._lean_hands:
            copyto(jac, jacobian(model, data, f, LWA)[:3])
            copyto(drift, acceleration(model, data, f, LWA).linear)
        for f, jac, drift in self._lean_feet:
            copyto(jac, jacobian(model, data, f, LWA))
            copyto(drift, acceleration(model, data, f, LWA).vector)
        copyto(w["dA_G"], _dccrba(model, data, q, v))
        state.derive_lean(t)
        return state

    def _update_reference(self, q: np.ndarray, v: np.ndarray, t: float) -> RobotState:
        """The reference state update, one call per quantity: ``computeAllTerms``,
        ``updateFramePlacements``, per frame ``getFrameJacobian`` and
        ``getFrameClassicalAcceleration`` (LOCAL_WORLD_ALIGNED), ``dccrba``, then the products."""
        model, data = self.model, self.data
        state = self._state
        w = state.buffers
        np.copyto(w["q"], q)
        np.copyto(w["v"], v)
        pin.computeAllTerms(model, data, q, v)   # M (both triangles), nle, J, com, Jcom, Ag, hg, a(v̇=0)
        np.copyto(w["h_G"], self._hg)            # dccrba (last) rewrites h_G and the CoM velocity
        np.copyto(w["com_vel"], self._vcom)
        for dst, src in self._column_major:
            np.copyto(dst, src)
        pin.updateFramePlacements(model, data)
        pos, jac, drift = w["hand_pos"], w["hand_jac"], w["hand_drift"]
        for i, f in enumerate(self.hand_fids):
            pos[i] = self._hand_frames[i]
            jac[i] = pin.getFrameJacobian(model, data, f, LWA)[:3]
            drift[i] = pin.getFrameClassicalAcceleration(model, data, f, LWA).linear
        pos, rot, jac, drift = w["foot_pos"], w["foot_rot"], w["foot_jac"], w["foot_drift"]
        for i, f in enumerate(self.foot_fids):
            pos[i], rot[i] = self._foot_frames[i]
            jac[i] = pin.getFrameJacobian(model, data, f, LWA)
            drift[i] = pin.getFrameClassicalAcceleration(model, data, f, LWA).vector
        np.copyto(w["dA_G"], pin.dccrba(model, data, q, v))   # last (A_G, com, J, placements unchanged)
        state.derive(t)
        return state

_all_terms, _frame_placements, _dccrba = pin.computeAllTerms, pin.updateFramePlacements, pin.dccrba
_frame_jacobian, _frame_acceleration = pin.getFrameJacobian, pin.getFrameClassicalAcceleration


def _refuse_composite_joints(model: pin.Model, source: str) -> None:
    """A body with several MJCF joints becomes one ``JointModelComposite`` in Pinocchio, which the
    MuJoCo bridge (one Pinocchio joint per MuJoCo joint) does not map: refuse it by body name."""
    for j in range(1, model.njoints):
        if model.joints[j].shortname() == "JointModelComposite":
            body = next((f.name for f in model.frames
                         if f.type == pin.FrameType.BODY and f.parentJoint == j), model.names[j])
            raise RobotDescriptionError(source, "mjcf", "one joint per body (split the body's joints into "
                                        "nested bodies)", f"body {body!r} has several joints")


def _refuse_joint_passives(description: RobotDescription, m) -> None:
    """MuJoCo joint stiffness, damping, armature and friction loss act in the plant but are in
    neither Pinocchio's M nor its nle (``m``: the compiled MJCF): a model with any of them is
    refused, naming the joint."""
    for j in range(m.njnt):
        dof = m.jnt_dofadr[j]
        n = {mujoco.mjtJoint.mjJNT_FREE: 6, mujoco.mjtJoint.mjJNT_BALL: 3}.get(m.jnt_type[j], 1)
        values = {"stiffness": m.jnt_stiffness[j], "damping": m.dof_damping[dof:dof + n].max(initial=0.0),
                  "armature": m.dof_armature[dof:dof + n].max(initial=0.0),
                  "frictionloss": m.dof_frictionloss[dof:dof + n].max(initial=0.0)}
        bad = {k: float(v) for k, v in values.items() if v != 0.0}
        if bad:
            raise RobotDescriptionError(str(description.mjcf), f"joint {m.joint(j).name}",
                                        "stiffness, damping, armature and frictionloss 0 (not in Pinocchio's "
                                        "M and nle)", bad)
