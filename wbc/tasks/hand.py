"""Hand task: a point contact with per-axis selection of motion or force control.

Sign convention (docs/conventions.md): scenario files and this task speak of the force the hand
applies **to the environment** (``force_ref``, ``force_measured``); the force acting **on the
robot**, the ``f`` of eq. (1), is its negative: ``force_on_robot_ref = −force_ref``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wbc.tasks.base import AxisTrajectories, Task

if TYPE_CHECKING:
    from wbc.scenario import HandTask as HandTaskSpec


class HandTask(Task):
    """Hybrid motion/force task of one hand, in world axes.

    ``S`` (3, 0/1) selects force-controlled axes (the diagonal of S_H), ``S_perp = 1 − S``.
    After :meth:`update`: ``pos_des``, ``vel_des``, ``acc_des``; ``error`` = pos_des − pos;
    ``error_vel``; ``acc_ref = acc_des + K_d error_vel + K_p error`` (meaningful on motion
    axes); ``force_des`` and ``force_ref = f_des + K_Hf (f_des − f_meas)`` (eq. 11, on force
    axes; zero on motion axes); ``force_error = f_des − f_meas``; ``jacobian`` (3×nv),
    ``drift`` (3); ``velocity`` (3); ``force_damping`` D [1/s].
    """

    def __init__(self, spec: HandTaskSpec, index: int, pos0: np.ndarray,
                 acc_ref: np.ndarray | None = None, force_ref: np.ndarray | None = None):
        """``acc_ref`` / ``force_ref``: optional (3) buffers the task writes its references into
        (rows of the task set's stacked arrays); fresh ones otherwise."""
        self.spec = spec
        self.name = spec.name
        self.index = index
        self.pos0 = np.array(pos0, dtype=float)
        self.S = np.array(spec.force_axes, dtype=float)
        self.S_perp = 1.0 - self.S
        self.force_damping = spec.force_damping
        self.force_measured = np.zeros(3)
        self._position = AxisTrajectories(spec.position)
        self._force = AxisTrajectories(spec.force)
        self.acc_ref = np.zeros(3) if acc_ref is None else acc_ref
        self.force_ref = np.zeros(3) if force_ref is None else force_ref

    def set_measured_force(self, force_on_env: np.ndarray) -> None:
        """Measured force the hand applies to the environment [N] (world axes)."""
        self.force_measured = np.asarray(force_on_env, dtype=float)

    def desired(self, t: float):
        x, xd, xdd = self._position(t)
        return self.pos0 + x, xd, xdd, self._force(t)[0]

    def update(self, t: float, state) -> None:
        s, i = self.spec, self.index
        self.pos_des, self.vel_des, self.acc_des, f_des = self.desired(t)
        self.position = state.hand_pos[i]
        self.velocity = state.hand_vel[i]
        self.error = self.pos_des - self.position
        self.error_vel = self.vel_des - self.velocity
        a = np.multiply(s.kd, self.error_vel, out=self.acc_ref)     # a_des + K_d ė + K_p e
        np.add(self.acc_des, a, out=a)
        a += s.kp * self.error
        self.force_des = self.S * f_des
        self.force_error = self.S * (f_des - self.force_measured)
        f = np.multiply(s.kf, self.force_error, out=self.force_ref)  # f_des + K_Hf (f_des − f_m)
        np.add(self.force_des, f, out=f)
        self.force_on_robot_ref = -f
        self.jacobian = state.hand_jac[i]
        self.drift = state.hand_drift[i]
