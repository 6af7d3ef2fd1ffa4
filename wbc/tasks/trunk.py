"""Trunk task (3-D): the base orientation holds its initial value (or an offset from it).

The base angular velocity in world axes is ``ω = R_B ω_B`` with ``ω_B = v[3:6]`` Pinocchio's
free-flyer velocity (base axes) and ``R_B`` the base rotation (docs/tasks.md). Hence
``J = [0₃ R_B 0]`` (3×nv) and, since ``Ṙ_B = R_B [ω_B]×``,
``d/dt (J v) = R_B [ω_B]× ω_B + R_B ω̇_B = J v̇``: the drift ``J̇ v`` is exactly 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from wbc.tasks.base import Task, constant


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
    # an object whose ``into(t, out)`` writes the rows x, ẋ, ẍ (3, 3) of a rotation vector about a
    # fixed world axis turning R_des (a walk's heading, wbc.gait.references.HeadingOffset); pure in t
    reference: Any = field(default=None, compare=False)


class TrunkTask(Task):
    """``acc_ref = K_p log3(R_des R_Bᵀ) − K_d ω`` [rad/s²], world axes, with
    ``R_des = exp3(offset) R_B(0)``; ``error = log3(R_des R_Bᵀ)`` [rad]. With a ``reference``
    (rows x, ẋ, ẍ of a rotation vector about a fixed axis): ``R_des(t) = exp3(x) exp3(offset) R_B(0)``
    and ``acc_ref = ẍ + K_d (ẋ − ω) + K_p log3(R_des(t) R_Bᵀ)`` (ẋ, ẍ are then ω_des, ω̇_des)."""

    kind = "trunk"
    outputs = ("acc_ref", "error")

    def __init__(self, spec: TrunkSpec, rot0: np.ndarray, nv: int):
        super().__init__("trunk", 3, spec.weight, spec.priority)
        self.spec = spec
        self.rot_des = constant(pin.exp3(np.asarray(spec.offset, dtype=float)) @ np.asarray(rot0))
        self._J = np.zeros((3, nv))
        self.J = self._J.view()
        self.J.flags.writeable = False
        self.drift = np.zeros(3)
        self.drift.flags.writeable = False
        self._own("error", np.zeros(3))
        self._own("velocity", np.zeros(3))
        self._reference = spec.reference
        self._ref = np.zeros((3, 3))

    @classmethod
    def from_spec(cls, spec: TrunkSpec, robot, state0, tasks) -> TrunkTask:
        return cls(spec, state0.R_base, robot.nv)

    def update(self, t: float, state) -> None:
        R, w = state.R_base, self._w
        self._J[:, 3:6] = R
        np.matmul(R, state.v[3:6], out=w.velocity)                 # ω, world axes
        if self._reference is None:
            w.error[:] = pin.log3(self.rot_des @ R.T)
            a = np.multiply(self.spec.kp, w.error, out=w.acc_ref)
            a -= self.spec.kd * w.velocity
            return
        x = self._reference.into(t, self._ref)
        w.error[:] = pin.log3(pin.exp3(x[0]) @ self.rot_des @ R.T)
        a = np.multiply(self.spec.kp, w.error, out=w.acc_ref)
        a += self.spec.kd * (x[1] - w.velocity)
        a += x[2]
