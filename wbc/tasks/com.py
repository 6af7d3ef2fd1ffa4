"""CoM task (3-D): the CoM follows its trajectory, paper eq. (8) in acceleration form."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wbc.tasks.base import AxisTrajectories, Task, constant, readonly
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
    # instead of ``trajectory``: an object whose ``into(t, out)`` writes the rows x, ẋ, ẍ (3, 3) of
    # the offset from the initial CoM (a walk's CoM, wbc.gait.references.ComOffset); pure in t
    reference: Any = field(default=None, compare=False)


class ComTask(Task):
    """``J = J_com`` (3×nv), ``drift = J̇_com v``, ``acc_ref = r̈_c,ref = r̈_des + K_dv ė + K_pv e``
    with ``e = r_des − r_c`` (``error``) and ``ė = ṙ_des − ṙ_c`` (``error_vel``) [m, m/s, m/s²];
    ``com_des``, ``com_vel_des``, ``com_acc_des``: the desired CoM (initial CoM + trajectory)."""

    kind = "com"
    outputs = ("acc_ref", "error", "error_vel")

    def __init__(self, spec: ComSpec, com0: np.ndarray):
        super().__init__("com", 3, spec.weight, spec.priority)
        self.spec = spec
        self.com0 = constant(com0)
        self._trajectory = spec.reference if spec.reference is not None else AxisTrajectories(spec.trajectory)
        self._traj = np.zeros((3, 3))                    # rows x, ẋ, ẍ, written in place
        self._own("com_des", self.com0 + self._traj[0])  # constant without a trajectory
        self.com_vel_des, self.com_acc_des = readonly(self._traj[1]), readonly(self._traj[2])
        self._own("error", np.zeros(3))
        self._own("error_vel", np.zeros(3))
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
        s, w = self.spec, self._w
        if self._trajectory.active:
            np.add(self.com0, self._trajectory.into(t, self._traj)[0], out=w.com_des)
        np.subtract(w.com_des, state.com, out=w.error)
        np.subtract(self._traj[1], state.com_vel, out=w.error_vel)
        a = np.multiply(s.kd, w.error_vel, out=w.acc_ref)            # (r̈_des + K_dv ė) + K_pv e
        np.add(self._traj[2], a, out=a)
        a += np.multiply(s.kp, w.error, out=self._tmp)
        if state is not self._state:
            self._state = state
            self.J, self.drift = state.J_com, state.com_drift
