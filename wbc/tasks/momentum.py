"""Centroidal-momentum task (6-D): rate of momentum about the CoM, paper eqs. (8)-(9)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wbc.tasks.base import Task


@dataclass(frozen=True)
class MomentumSpec:
    """The ``[tasks.momentum]`` settings (wbc.scenario.tasks reads them)."""

    k_angular: float                  # K_dω [1/s]
    weight: Any = (0.0, 0.0, 0.0, 1e2, 1e2, 1e2)   # [1/N²] linear rows, [1/(N·m)²] angular rows
    priority: int = 2
    kind: str = "momentum"
    name: str = "momentum"


class MomentumTask(Task):
    """``J = A_G`` (6×nv), ``drift = Ȧ_G v``, ``acc_ref = ḣ_ref = [m r̈_c,ref; K_dω (0 − l_c)]``
    [N, N·m] about the CoM, world axes: the linear rows are the CoM task's reference times the
    mass (eq. 8), the angular rows drive the angular momentum about the CoM to 0 (eq. 9, CoM
    point). ``error = [m e; −l_c]`` with e the CoM task's error. The moment-about-the-base terms
    of (9) are added by the controller that uses the base as reference point (``rns``)."""

    kind = "momentum"
    outputs = ("acc_ref", "error")

    def __init__(self, spec: MomentumSpec, com_task, mass: float):
        super().__init__("momentum", 6, spec.weight, spec.priority)
        self.spec, self.com, self.mass = spec, com_task, mass
        self.error = np.zeros(6)
        self._state = None
        self._halves = None

    @classmethod
    def from_spec(cls, spec: MomentumSpec, robot, state0, tasks) -> MomentumTask:
        return cls(spec, tasks["com"], robot.mass)

    def update(self, t: float, state) -> None:
        """After the CoM task's update (the task set's order)."""
        if state is not self._state:
            self._state = state
            self.J = state.A_G
            self.drift = np.zeros(6)
            self._l_c = state.h_G[3:]
        h, e = self.acc_ref, self.error
        if self._halves is None or self._halves[0] is not h or self._halves[1] is not e:
            self._halves = (h, e, h[:3], h[3:], e[:3], e[3:])   # (the task set may rebind h, e)
        _, _, h_lin, h_ang, e_lin, e_ang = self._halves
        np.multiply(self.mass, self.com.acc_ref, out=h_lin)
        np.negative(self._l_c, out=e_ang)
        np.multiply(self.spec.k_angular, e_ang, out=h_ang)
        np.multiply(self.mass, self.com.error, out=e_lin)
        state.dA_G.dot(state.v, out=self.drift)
