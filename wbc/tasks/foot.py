"""Foot contact task: the sole stays where it started (zero spatial acceleration)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from wbc.tasks.base import Task
from wbc.tasks.contact_wrench import SoleWrenchRows, sole_wrench_rows

if TYPE_CHECKING:
    from wbc.scenario import Feet, FootTask


class FootContactTask(Task):
    """Surface contact of one sole; 6-D, [linear; angular], world axes at the sole centre.

    ``acc_ref = K_p e − K_d V`` with ``e`` the pose error to the initial sole pose (position,
    and ``log3(R0 Rᵀ)`` for orientation) — zero gains give the pure constraint J a + J̇ v = 0.
    Friction ``mu`` and the sole rectangle ``half_size`` (x, y) [m] bound the contact wrench:
    :meth:`wrench_constraints` gives its rows.
    """

    def __init__(self, name: str, index: int, spec: FootTask, feet: Feet, sole: tuple[float, float],
                 pos0: np.ndarray, rot0: np.ndarray):
        self.name, self.index, self.spec = name, index, spec
        self.mu, self.mode = feet.friction, feet.mode        # mode: "weld" or "contact"
        self.half_size = np.array(sole) / 2.0
        self.pos0, self.rot0 = np.array(pos0), np.array(rot0)
        self._zero = np.zeros(6)
        self._zero.flags.writeable = False

    def wrench_constraints(self, facets: int = 4, phase: float = 0.0, margin: float = 0.0,
                           f_min: float = 0.0, yaw: bool = False) -> SoleWrenchRows:
        """``C w ≤ d`` on this sole's sole-frame wrench [f; m]: friction pyramid, CoP rectangle
        shrunk by ``margin`` [m], ``f_z ≥ f_min`` [N] (and the yaw faces): see
        :func:`wbc.tasks.contact_wrench.sole_wrench_rows`."""
        return sole_wrench_rows(self.mu, self.half_size, facets, phase, margin, f_min, yaw)

    @property
    def error(self) -> np.ndarray:
        """Pose error (6) [pos0 − p; log3(R0 Rᵀ)] at the last update, computed when read."""
        i, s = self.index, self._state
        return np.concatenate([self.pos0 - s.foot_pos[i], pin.log3(self.rot0 @ s.foot_rot[i].T)])

    def update(self, t: float, state) -> None:
        i, sp = self.index, self.spec
        self._state = state
        self.velocity = state.foot_vel[i]
        if sp.kp:
            self.acc_ref = sp.kp * self.error - sp.kd * self.velocity
        elif sp.kd:                               # K_p e = 0: the pose error is not needed
            self.acc_ref = -(sp.kd * self.velocity)
        else:                                     # the pure constraint J a + J̇ v = 0
            self.acc_ref = self._zero
        self.jacobian = state.foot_jac[i]
        self.drift = state.foot_drift[i]
