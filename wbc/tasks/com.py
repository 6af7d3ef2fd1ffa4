"""CoM task (3-D): the CoM follows its trajectory, paper eq. (8) in acceleration form."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wbc.tasks.base import AxisTrajectories, Task
from wbc.tasks.trajectory import Trajectory


@dataclass(frozen=True)
class ComSpec:
    """The ``[tasks.com]`` settings (wbc.scenario.tasks reads them)."""

    kp: float                         # K_pv [1/s²]
    kd: float                         # K_dv [1/s]
    trajectory: tuple[Trajectory, Trajectory, Trajectory]
    weight: Any = 1e4                 # [1/(m/s²)²]
    priority: int = 2
    kind: str = "com"
    name: str = "com"


class ComTask(Task):
    """``J = J_com`` (3×nv), ``drift = J̇_com v``, ``acc_ref = r̈_c,ref = r̈_des + K_dv ė + K_pv e``
    with ``e = r_des − r_c`` (``error``) and ``ė = ṙ_des − ṙ_c`` (``error_vel``) [m, m/s, m/s²];
    ``com_des``, ``com_vel_des``, ``com_acc_des``: the desired CoM (initial CoM + trajectory)."""

    kind = "com"
    outputs = ("acc_ref", "error", "error_vel")

    def __init__(self, spec: ComSpec, com0: np.ndarray):
        super().__init__("com", 3, spec.weight, spec.priority)
        self.spec = spec
        self.com0 = np.array(com0, dtype=float)
        self._trajectory = AxisTrajectories(spec.trajectory)
        self._traj = np.zeros((3, 3))                    # rows x, ẋ, ẍ, written in place
        self.com_des = self.com0 + self._traj[0]         # constant without a trajectory
        self.com_vel_des, self.com_acc_des = self._traj[1], self._traj[2]
        self.error, self.error_vel = np.zeros(3), np.zeros(3)
        self._tmp = np.zeros(3)
        self._state = None

    @classmethod
    def from_spec(cls, spec: ComSpec, robot, state0, tasks) -> ComTask:
        return cls(spec, state0.com)

    def desired(self, t: float):
        """(com_des, com_vel_des, com_acc_des) at time ``t`` [s], new arrays."""
        x, xd, xdd = self._trajectory(t)
        return self.com0 + x, xd, xdd

    def update(self, t: float, state) -> None:
        s = self.spec
        if self._trajectory.active:
            np.add(self.com0, self._trajectory.into(t, self._traj)[0], out=self.com_des)
        np.subtract(self.com_des, state.com, out=self.error)
        np.subtract(self.com_vel_des, state.com_vel, out=self.error_vel)
        a = np.multiply(s.kd, self.error_vel, out=self.acc_ref)      # (r̈_des + K_dv ė) + K_pv e
        np.add(self.com_acc_des, a, out=a)
        a += np.multiply(s.kp, self.error, out=self._tmp)
        if state is not self._state:
            self._state = state
            self.J, self.drift = state.J_com, state.com_drift
