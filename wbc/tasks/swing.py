"""Swing task: a foot out of contact follows its sole trajectory (6-D, like a hand's motion task).

``J`` is the sole Jacobian [linear; angular] (world axes at the sole centre, 6×nv), ``drift`` its
``J̇ v`` (the classical acceleration at v̇ = 0), ``acc_ref = A_des + K_d (V_des − V) + K_p e`` with
``e = [p_des − p; log3(R_des Rᵀ)]`` (``error``) and ``V`` the sole velocity; the desired pose,
velocity and acceleration (``pos_des``, ``rot_des``, ``vel_des``, ``acc_des``) come from the
trajectory of the foot's current swing phase (:mod:`wbc.tasks.schedule`). The task is a member of
the task set only while its foot is in swing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from wbc.tasks.base import Task


@dataclass(frozen=True)
class SwingSpec:
    """The ``[tasks.swing]`` settings (one table for every foot)."""

    name: str                         # "<foot>_swing"
    foot: str
    kp: float = 400.0                 # [1/s²]
    kd: float = 40.0                  # [1/s]
    weight: Any = 1e4                 # [1/(m/s²)², 1/(rad/s²)²]
    priority: int = 1
    kind: str = "swing"


class SwingTask(Task):
    """The 6-D motion task of one swinging sole (module docstring)."""

    kind = "swing"
    outputs = ("acc_ref", "error", "error_vel")

    def __init__(self, spec: SwingSpec, index: int, pos0: np.ndarray, rot0: np.ndarray):
        super().__init__(spec.name, 6, spec.weight, spec.priority)
        self.spec, self.index, self.foot = spec, index, spec.foot
        self._own("pos_des", np.array(pos0, dtype=float))
        self._own("rot_des", np.array(rot0, dtype=float))
        self._own("vel_des", np.zeros(6))
        self._own("acc_des", np.zeros(6))
        self._own("error", np.zeros(6))
        self._own("error_vel", np.zeros(6))
        self.trajectory = None
        self._state = None

    @classmethod
    def from_spec(cls, spec: SwingSpec, robot, state0, tasks) -> SwingTask:
        i = robot.foot_names.index(spec.foot)
        return cls(spec, i, state0.foot_pos[i], state0.foot_rot[i])

    def follow(self, trajectory) -> None:
        """Follow ``trajectory`` (a :class:`~wbc.tasks.sole_trajectory.SoleTrajectory`) from now on."""
        self.trajectory = trajectory

    def update(self, t: float, state) -> None:
        i, s, w = self.index, self.spec, self._w
        if state is not self._state:
            self._state = state
            self.velocity = state.foot_vel[i]
            self.J, self.drift = state.foot_jac[i], state.foot_drift[i]
        if self.trajectory is not None:
            p, R = self.trajectory.pose(t)
            w.pos_des[:], w.rot_des[:] = p, R
            w.vel_des[:] = self.trajectory.velocity(t)
            w.acc_des[:] = self.trajectory.acceleration(t)
        e = w.error
        np.subtract(w.pos_des, state.foot_pos[i], out=e[:3])
        e[3:] = pin.log3(w.rot_des @ state.foot_rot[i].T)
        np.subtract(w.vel_des, self.velocity, out=w.error_vel)
        a = np.multiply(s.kd, w.error_vel, out=w.acc_ref)
        a += w.acc_des
        a += s.kp * e
