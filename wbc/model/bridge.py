"""MuJoCo <-> Pinocchio coordinate maps (docs/conventions.md).

Both engines load the same MJCF, but they disagree on three things:

* quaternion order: MuJoCo ``qpos[3:7]`` is (w, x, y, z), Pinocchio ``q[3:7]`` is (x, y, z, w);
* free-joint linear velocity: MuJoCo's is in the world frame, Pinocchio's in the base frame,
  so ``v_mj = T v_pin`` with ``T = blkdiag(R, I3, I20)``, R the base orientation;
* consequently accelerations differ by ``Ṫ v_pin``: ``a_mj_lin = R (a_pin_lin + ω × v_pin_lin)``,
  and generalized forces map by power invariance, ``f_pin = Tᵀ f_mj``.

Hinge joints are matched by name, never by index. A bridge refuses (one line,
:class:`~wbc.errors.ModelMismatchError`) two models whose bodies and sites disagree at MuJoCo's
``qpos0`` (``base_frame.check_neutral_pose``). All maps here are exact and tested
(tests/test_bridge.py) against MuJoCo's own forward dynamics.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from wbc.errors import RobotDescriptionError
from wbc.model.base_frame import check_neutral_pose


def as_slice(index: np.ndarray) -> slice | np.ndarray:
    """A contiguous increasing index array as the equal slice (a view, no gather), else the array."""
    index = np.asarray(index)
    if len(index) and np.array_equal(index, np.arange(index[0], index[0] + len(index))):
        return slice(int(index[0]), int(index[0]) + len(index))
    return index


class Bridge:
    """Index maps between one MuJoCo model and one Pinocchio model of the same robot."""

    def __init__(self, mj_model: mujoco.MjModel, pin_model: pin.Model, free_joint: str, source: str = "model",
                 check_neutral: bool = True):
        jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, free_joint)
        if jid < 0 or mj_model.jnt_type[jid] != mujoco.mjtJoint.mjJNT_FREE:
            raise RobotDescriptionError(source, "free_joint", "the name of the MJCF free joint", free_joint)
        self.mj_free_qadr = int(mj_model.jnt_qposadr[jid])
        self.mj_free_vadr = int(mj_model.jnt_dofadr[jid])
        names = [pin_model.names[j] for j in range(2, pin_model.njoints)]
        self.joint_names: tuple[str, ...] = tuple(names)
        mj_q, mj_v, pin_q, pin_v = [], [], [], []
        for j, name in enumerate(names, start=2):
            mid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if mid < 0:
                raise RobotDescriptionError(source, "joints", "the same joints in MuJoCo and Pinocchio", name)
            mj_q.append(mj_model.jnt_qposadr[mid])
            mj_v.append(mj_model.jnt_dofadr[mid])
            pin_q.append(pin_model.idx_qs[j])
            pin_v.append(pin_model.idx_vs[j])
        # Index arrays: pinocchio hinge slot k <-> MuJoCo slot mj_*[k].
        self.mj_jq, self.mj_jv = np.array(mj_q), np.array(mj_v)
        self.pin_jq, self.pin_jv = np.array(pin_q), np.array(pin_v)
        self.nq_mj, self.nv_mj = mj_model.nq, mj_model.nv
        fq, fv = self.mj_free_qadr, self.mj_free_vadr
        self._mj_pos, self._mj_quat = slice(fq, fq + 3), slice(fq + 3, fq + 7)
        self._mj_lin, self._mj_ang = slice(fv, fv + 3), slice(fv + 3, fv + 6)
        # Actuators: torque vector tau (pinocchio joint order, 20) -> ctrl (MuJoCo actuator order).
        act_joint = {int(mj_model.actuator_trnid[a, 0]): a for a in range(mj_model.nu)}
        ctrl_idx = []
        for name in names:
            mid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if mid not in act_joint:
                raise RobotDescriptionError(source, "actuator", "one motor per hinge joint", name)
            ctrl_idx.append(act_joint[mid])
        self.ctrl_idx = np.array(ctrl_idx)
        self.gear = mj_model.actuator_gear[self.ctrl_idx, 0].copy()
        # the same maps as slices where they are contiguous (the usual case: views, no gathers)
        self._pin_jq_s, self._mj_jq_s = as_slice(self.pin_jq), as_slice(self.mj_jq)
        self._pin_jv_s, self._mj_jv_s = as_slice(self.pin_jv), as_slice(self.mj_jv)
        self._ctrl_s = as_slice(self.ctrl_idx)
        self._R = np.empty(9)
        if check_neutral:       # off only for a caller that makes finer checks of its own
            check_neutral_pose(mj_model, pin_model, self.q_to_pin(mj_model.qpos0), source)

    # -- configurations -------------------------------------------------------------------
    @staticmethod
    def rotation_from_mj_quat(quat_wxyz: np.ndarray) -> np.ndarray:
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, quat_wxyz)
        return mat.reshape(3, 3)

    def q_to_pin(self, qpos: np.ndarray) -> np.ndarray:
        q = np.empty(7 + len(self.pin_jq))
        q[0:3] = qpos[self._mj_pos]
        quat = qpos[self._mj_quat]
        q[3:6] = quat[1:]                  # (x, y, z, w) from MuJoCo's (w, x, y, z)
        q[6] = quat[0]
        q[self._pin_jq_s] = qpos[self._mj_jq_s]
        return q

    def q_to_mj(self, q: np.ndarray, qpos: np.ndarray | None = None) -> np.ndarray:
        qpos = np.zeros(self.nq_mj) if qpos is None else qpos.copy()
        qpos[self._mj_pos] = q[0:3]
        qpos[self._mj_quat] = (q[6], q[3], q[4], q[5])
        qpos[self.mj_jq] = q[self.pin_jq]
        return qpos

    # -- velocities, accelerations, forces ------------------------------------------------
    def v_to_pin(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        mujoco.mju_quat2Mat(self._R, qpos[self._mj_quat])
        v = np.empty(6 + len(self.pin_jv))
        np.matmul(self._R.reshape(3, 3).T, qvel[self._mj_lin], out=v[0:3])
        v[3:6] = qvel[self._mj_ang]
        v[self._pin_jv_s] = qvel[self._mj_jv_s]
        return v

    def v_to_mj(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        qvel = np.zeros(self.nv_mj)
        qvel[self._mj_lin] = R @ v[0:3]
        qvel[self._mj_ang] = v[3:6]
        qvel[self.mj_jv] = v[self.pin_jv]
        return qvel

    def a_to_mj(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``qacc = T a + Ṫ v``: linear part ``R (a_lin + ω × v_lin)`` (world frame)."""
        R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        qacc = np.zeros(self.nv_mj)
        qacc[self._mj_lin] = R @ (a[0:3] + pin.skew(v[3:6]) @ v[0:3])
        qacc[self._mj_ang] = a[3:6]
        qacc[self.mj_jv] = a[self.pin_jv]
        return qacc

    def a_to_pin(self, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> np.ndarray:
        R = self.rotation_from_mj_quat(qpos[self._mj_quat])
        v_lin = R.T @ qvel[self._mj_lin]
        a = np.empty(6 + len(self.pin_jv))
        a[0:3] = R.T @ qacc[self._mj_lin] - pin.skew(qvel[self._mj_ang]) @ v_lin
        a[3:6] = qacc[self._mj_ang]
        a[self.pin_jv] = qacc[self.mj_jv]
        return a

    def force_to_pin(self, qpos: np.ndarray, qfrc: np.ndarray) -> np.ndarray:
        """Generalized force, MuJoCo -> Pinocchio: ``f_pin = Tᵀ f_mj`` (same power)."""
        R = self.rotation_from_mj_quat(qpos[self._mj_quat])
        f = np.empty(6 + len(self.pin_jv))
        f[0:3] = R.T @ qfrc[self._mj_lin]
        f[3:6] = qfrc[self._mj_ang]
        f[self.pin_jv] = qfrc[self.mj_jv]
        return f

    def force_to_mj(self, q: np.ndarray, f: np.ndarray) -> np.ndarray:
        R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        qfrc = np.zeros(self.nv_mj)
        qfrc[self._mj_lin] = R @ f[0:3]
        qfrc[self._mj_ang] = f[3:6]
        qfrc[self.mj_jv] = f[self.pin_jv]
        return qfrc

    def tau_to_ctrl(self, tau: np.ndarray, ctrl: np.ndarray) -> None:
        """Write joint torques (Pinocchio joint order) into MuJoCo's ``ctrl`` (motor order)."""
        if isinstance(self._ctrl_s, slice):
            np.divide(tau, self.gear, out=ctrl[self._ctrl_s])
        else:
            ctrl[self.ctrl_idx] = tau / self.gear
