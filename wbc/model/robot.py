"""The controller's model of the robot: Pinocchio built from the shared MJCF.

``Robot.update(q, v, t)`` is the one place Pinocchio dynamics run during a control step; it
returns a :class:`~wbc.model.state.RobotState` that every task and controller reads.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from wbc.errors import RobotDescriptionError
from wbc.model.description import RobotDescription, load_description
from wbc.model.state import RobotState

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
        model = pin.buildModelFromMJCF(str(description.mjcf))
        if model.joints[1].shortname() != "JointModelFreeFlyer":
            raise RobotDescriptionError(description.source, "free_joint", "a free joint at the base",
                                        model.joints[1].shortname())
        model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81, 0.0, 0.0, 0.0]))
        if inertia_scale:
            self._scale_inertias(model, inertia_scale)
        self.model = model
        self.data = model.createData()
        self.nq, self.nv = model.nq, model.nv
        self.joint_names: tuple[str, ...] = tuple(model.names[j] for j in range(2, model.njoints))
        self.nj = len(self.joint_names)
        self.hand_names = tuple(h.name for h in description.hands)
        self.foot_names = tuple(f.name for f in description.feet)
        self.hand_fids = tuple(self._frame(h.site, "hands") for h in description.hands)
        self.foot_fids = tuple(self._frame(f.site, "feet") for f in description.feet)
        self.limbs = {limb: np.array([self.joint_index(j, f"limbs.{limb}") for j in joints])
                      for limb, joints in description.limbs.items()}
        self.mass = float(pin.computeTotalMass(model))
        self.gravity = model.gravity.linear.copy()
        lo = model.lowerPositionLimit[7:].copy()
        hi = model.upperPositionLimit[7:].copy()
        self.joint_limits = (lo, hi)

    # -- names ------------------------------------------------------------------------------
    def _frame(self, name: str, key: str) -> int:
        if not self.model.existFrame(name):
            raise RobotDescriptionError(self.description.source, key, "a site of the MJCF", name)
        return self.model.getFrameId(name)

    def joint_index(self, name: str, key: str = "joint") -> int:
        """Index of a hinge joint in the joint vector (0 .. nj-1)."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise RobotDescriptionError(self.description.source, key,
                                        f"a joint name ({', '.join(self.joint_names)})", name) from None

    def hand_index(self, name: str) -> int:
        return self.hand_names.index(name)

    def foot_index(self, name: str) -> int:
        return self.foot_names.index(name)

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
        pin.framesForwardKinematics(self.model, self.data, q)
        sole_z = [self.data.oMf[f].translation[2] for f in self.foot_fids]
        q[0:2] = base_xy
        q[2] = -float(np.mean(sole_z))
        return q

    # -- the per-step cache ----------------------------------------------------------------------
    @cached_property
    def _state(self) -> RobotState:
        return RobotState(self)

    def update(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> RobotState:
        """Run Pinocchio once for (q, v) and return the robot's read-only :class:`RobotState`,
        its buffers overwritten in place (the same object every call; ``.copy()`` keeps one)."""
        model, data = self.model, self.data
        state = self._state
        w = state._w
        np.copyto(w["q"], q)
        np.copyto(w["v"], v)
        pin.computeAllTerms(model, data, q, v)   # M (upper), nle, J, com, Jcom, Ag, hg, a(v̇=0)
        M = w["M"]
        np.copyto(M, data.M)
        np.copyto(M, data.M.T, where=self._strict_lower)   # CRBA fills the upper triangle only
        np.copyto(w["nle"], data.nle)
        np.copyto(w["com"], data.com[0])
        np.copyto(w["com_vel"], data.vcom[0])
        np.copyto(w["J_com"], data.Jcom)
        np.copyto(w["A_G"], data.Ag)
        np.copyto(w["h_G"], data.hg.vector)
        base = data.oMi[1]
        np.copyto(w["p_base"], base.translation)
        np.copyto(w["R_base"], base.rotation)
        pos, jac, drift = w["hand_pos"], w["hand_jac"], w["hand_drift"]
        for i, f in enumerate(self.hand_fids):
            pos[i] = pin.updateFramePlacement(model, data, f).translation
            jac[i] = pin.getFrameJacobian(model, data, f, LWA)[:3]
            drift[i] = pin.getFrameClassicalAcceleration(model, data, f, LWA).linear
        pos, rot, jac, drift = w["foot_pos"], w["foot_rot"], w["foot_jac"], w["foot_drift"]
        for i, f in enumerate(self.foot_fids):
            oMf = pin.updateFramePlacement(model, data, f)
            pos[i], rot[i] = oMf.translation, oMf.rotation
            jac[i] = pin.getFrameJacobian(model, data, f, LWA)
            drift[i] = pin.getFrameClassicalAcceleration(model, data, f, LWA).vector
        np.copyto(w["dA_G"], pin.dccrba(model, data, q, v))   # last: dccrba rewrites data
        state._derive(t)
        return state

    @cached_property
    def _strict_lower(self) -> np.ndarray:
        return np.tri(self.nv, k=-1, dtype=bool)
