"""CoM / centroidal-momentum task: CoM PD in momentum form, angular momentum about the CoM → 0."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wbc.tasks.base import AxisTrajectories, Task

if TYPE_CHECKING:
    from wbc.scenario import ComTask


class CentroidalTask(Task):
    """Reference rate of centroidal momentum about the CoM (world axes), paper eq. (8) and the
    CoM-point part of (9):

    ``ṗ_ref = m (r̈_des + K_dv ė + K_pv e)``, ``l̇_c,ref = l̇_c,des + K_dω (l_c,des − l_c)`` with
    ``e = r_des − r_c`` and ``l_c,des = 0``. The moment-about-the-base terms of (9) are added by the
    controller that uses the base as reference point (RNS).

    After :meth:`update`: ``error`` (3, CoM), ``error_vel`` (3), ``acc_ref`` (3, r̈_c,ref),
    ``angular_error`` (3), ``hdot_ref`` (6, [ṗ; l̇_c]), ``jacobian`` = A_G (6×nv),
    ``drift`` = Ȧ_G v (6), ``com_jacobian`` (3×nv), ``com_drift`` (3).
    """

    name = "com"

    def __init__(self, spec: ComTask, com0: np.ndarray, mass: float):
        self.spec = spec
        self.com0 = np.array(com0, dtype=float)
        self.mass = mass
        self._trajectory = AxisTrajectories(spec.trajectory)
        self._moving = bool(self._trajectory.active)      # else the desired values are constant
        self.com_des, self.com_vel_des, self.com_acc_des = self.desired(0.0)
        self.hdot_ref = np.zeros(6)

    def desired(self, t: float):
        x, xd, xdd = self._trajectory(t)
        return self.com0 + x, xd, xdd

    def update(self, t: float, state) -> None:
        s = self.spec
        if self._moving:
            self.com_des, self.com_vel_des, self.com_acc_des = self.desired(t)
        self.error = self.com_des - state.com
        self.error_vel = self.com_vel_des - state.com_vel
        self.acc_ref = self.com_acc_des + s.kd * self.error_vel + s.kp * self.error
        self.angular_error = -state.h_G[3:]
        h = self.hdot_ref
        np.multiply(self.mass, self.acc_ref, out=h[:3])
        np.multiply(s.k_angular, self.angular_error, out=h[3:])
        self.jacobian = state.A_G
        self.drift = state.dA_G @ state.v
        self.com_jacobian = state.J_com
        self.com_drift = state.com_drift
