"""Trunk task (3-D): the base orientation holds its initial value (or an offset from it).

The base angular velocity in world axes is ``ω = R_B ω_B`` with ``ω_B = v[3:6]`` Pinocchio's
free-flyer velocity (base axes) and ``R_B`` the base rotation (docs/tasks.md). Hence
``J = [0₃ R_B 0]`` (3×nv) and, since ``Ṙ_B = R_B [ω_B]×``,
``d/dt (J v) = R_B [ω_B]× ω_B + R_B ω̇_B = J v̇``: the drift ``J̇ v`` is exactly 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from wbc.tasks.base import Task


@dataclass(frozen=True)
class TrunkSpec:
    """The ``[tasks.trunk]`` settings (wbc.scenario.tasks reads them)."""

    kp: float                         # [1/s²]
    kd: float                         # [1/s]
    offset: tuple[float, float, float]   # rotation vector of R_des R_B(0)ᵀ, world axes [rad]
    weight: Any = 1e2                 # [1/(rad/s²)²]
    priority: int = 2
    kind: str = "trunk"
    name: str = "trunk"


class TrunkTask(Task):
    """``acc_ref = K_p log3(R_des R_Bᵀ) − K_d ω`` [rad/s²], world axes, with
    ``R_des = exp3(offset) R_B(0)``; ``error = log3(R_des R_Bᵀ)`` [rad]."""

    kind = "trunk"
    outputs = ("acc_ref", "error")

    def __init__(self, spec: TrunkSpec, rot0: np.ndarray, nv: int):
        super().__init__("trunk", 3, spec.weight, spec.priority)
        self.spec = spec
        self.rot_des = pin.exp3(np.asarray(spec.offset, dtype=float)) @ np.asarray(rot0)
        self._J = np.zeros((3, nv))
        self.J = self._J.view()
        self.J.flags.writeable = False
        self.drift = np.zeros(3)
        self.drift.flags.writeable = False
        self.error, self.velocity = np.zeros(3), np.zeros(3)

    @classmethod
    def from_spec(cls, spec: TrunkSpec, robot, state0, tasks) -> TrunkTask:
        return cls(spec, state0.R_base, robot.nv)

    def update(self, t: float, state) -> None:
        R = state.R_base
        self._J[:, 3:6] = R
        np.matmul(R, state.v[3:6], out=self.velocity)              # ω, world axes
        self.error[:] = pin.log3(self.rot_des @ R.T)
        a = np.multiply(self.spec.kp, self.error, out=self.acc_ref)
        a -= self.spec.kd * self.velocity
