"""Hand task: a point contact with per-axis selection of motion or force control.

Sign convention (docs/conventions.md): scenario files and this task speak of the force the hand
applies **to the environment** (``force_ref``, ``force_measured``); the force acting **on the
robot**, the ``f`` of eq. (1), is its negative: ``force_on_robot_ref = −force_ref``, the one
negation every controller reads.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wbc.tasks.base import AxisTrajectories, Task, constant, readonly
from wbc.tasks.trajectory import Trajectory


@dataclass(frozen=True)
class HandSpec:
    """The ``[tasks.hands.<hand>]`` settings of one hand (wbc.scenario.tasks reads them)."""

    name: str
    force_axes: tuple[bool, bool, bool]   # True where the axis is force-controlled (S_H = 1)
    kp: float
    kd: float
    kf: float                         # K_Hf, force feedback gain [-]
    force_damping: float              # D on force axes [1/s]; 0 = the paper's literal law
    position: tuple[Trajectory, Trajectory, Trajectory]   # offsets from the initial point [m]
    force: tuple[Trajectory, Trajectory, Trajectory]      # force the hand applies to the world [N]
    weight: Any = 1e4                 # acceleration rows [1/(m/s²)²]
    force_weight: Any = 1e6           # force rows [1/N²]
    priority: int = 1
    kind: str = "hand"
    # instead of ``position``: an object whose ``into(t, out)`` writes the rows x, ẋ, ẍ (3, 3) of
    # the offset from the initial point (a hand held in a walk's frame,
    # wbc.gait.references.WalkingFrameOffset); pure in t
    reference: Any = field(default=None, compare=False)


class HandTask(Task):
    """Hybrid motion/force task of one hand (3-D, world axes).

    ``S`` (3, 0/1) selects force-controlled axes (the diagonal of S_H), ``S_perp = 1 − S``.
    After :meth:`update`: ``pos_des``, ``vel_des``, ``acc_des``; ``error`` = pos_des − pos;
    ``error_vel``; ``acc_ref = acc_des + K_d error_vel + K_p error`` (meaningful on motion
    axes); ``force_des`` and ``force_ref = f_des + K_Hf (f_des − f_meas)`` (eq. 11, on force
    axes; zero on motion axes), ``force_on_robot_ref = −force_ref`` [N];
    ``force_error = f_des − f_meas``; ``J`` (3×nv), ``drift`` (3); ``velocity`` (3);
    ``force_damping`` D [1/s] on every row; ``weight`` on the acceleration rows,
    ``force_weight`` on the force rows.
    """

    kind = "hand"
    outputs = ("acc_ref", "force_ref", "force_on_robot_ref", "error", "error_vel")

    def __init__(self, spec: HandSpec, index: int, pos0: np.ndarray):
        super().__init__(spec.name, 3, spec.weight, spec.priority)
        self.spec = spec
        self.index = index
        self.pos0 = constant(pos0)
        self.S = constant(spec.force_axes)
        self.S_perp = constant(1.0 - self.S)
        self.force_damping = constant(np.full(3, spec.force_damping))
        self.force_weight = constant(np.broadcast_to(np.asarray(spec.force_weight, dtype=float), (3,)))
        self._own("force_measured", np.zeros(3))
        self._position = spec.reference if spec.reference is not None else AxisTrajectories(spec.position)
        self._force = AxisTrajectories(spec.force)
        # the desired values, written in place (constant where the task has no trajectory)
        self._pos_traj, self._force_traj = np.zeros((3, 3)), np.zeros((3, 3))
        self._own("pos_des", self.pos0 + self._pos_traj[0])
        self.vel_des, self.acc_des = readonly(self._pos_traj[1]), readonly(self._pos_traj[2])
        self._f_des = self._force_traj[0]
        self._own("force_des", self.S * self._f_des)
        for name in ("force_error", "force_ref", "force_on_robot_ref", "error", "error_vel"):
            self._own(name, np.zeros(3))
        self._tmp = np.zeros(3)
        self._state = None

    @classmethod
    def from_spec(cls, spec: HandSpec, robot, state0, tasks) -> HandTask:
        i = robot.hand_names.index(spec.name)
        return cls(spec, i, state0.hand_pos[i])

    def set_measured_force(self, force_on_env: np.ndarray) -> None:
        """Measured force the hand applies to the environment [N] (world axes), copied into the
        task's own buffer (``force_measured`` is a read-only view of it)."""
        self._w.force_measured[:] = force_on_env

    def desired(self, t: float):
        """(pos_des, vel_des, acc_des, f_des) at time ``t`` [s], new arrays."""
        x, xd, xdd = self._position(t)
        return self.pos0 + x, xd, xdd, self._force(t)[0]

    def update(self, t: float, state) -> None:
        s, i, w = self.spec, self.index, self._w
        if state is not self._state:
            self._state = state
            self.position, self.velocity = state.hand_pos[i], state.hand_vel[i]
            self.J, self.drift = state.hand_jac[i], state.hand_drift[i]
        if self._position.active:
            np.add(self.pos0, self._position.into(t, self._pos_traj)[0], out=w.pos_des)
        if self._force.active:
            self._force.into(t, self._force_traj)
            np.multiply(self.S, self._f_des, out=w.force_des)
        np.subtract(w.pos_des, self.position, out=w.error)
        np.subtract(self._pos_traj[1], self.velocity, out=w.error_vel)
        a = np.multiply(s.kd, w.error_vel, out=w.acc_ref)           # a_des + K_d ė + K_p e
        np.add(self._pos_traj[2], a, out=a)
        a += np.multiply(s.kp, w.error, out=self._tmp)
        fe = np.subtract(self._f_des, w.force_measured, out=w.force_error)
        fe *= self.S
        f = np.multiply(s.kf, fe, out=w.force_ref)                  # f_des + K_Hf (f_des − f_m)
        np.add(w.force_des, f, out=f)
        np.negative(f, out=w.force_on_robot_ref)
