"""Posture task: joint PD towards the initial posture (lowest priority / damping)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wbc.tasks.base import Task


@dataclass(frozen=True)
class PostureSpec:
    """The ``[tasks.posture]`` settings (wbc.scenario.tasks reads them)."""

    kp: float
    kd: float
    weight: Any = 1e-2                # [1/(rad/s²)²]
    priority: int = 3
    kind: str = "posture"
    name: str = "posture"


class PostureTask(Task):
    """``acc_ref = K_p (θ0 − θ) − K_d θ̇`` on the nj joints [rad/s²]; ``J = [0 I]`` (nj×nv),
    ``drift = 0``; ``columns``: the v indices J selects (its rows are unit rows)."""

    kind = "posture"
    outputs = ("acc_ref", "error")

    def __init__(self, spec: PostureSpec, theta0: np.ndarray, nv: int):
        nj = len(theta0)
        super().__init__("posture", nj, spec.weight, spec.priority)
        self.spec = spec
        self.theta0 = np.array(theta0)
        self.J = np.hstack([np.zeros((nj, nv - nj)), np.eye(nj)])
        self.J.flags.writeable = False
        self.columns = slice(nv - nj, nv)
        self.drift = np.zeros(nj)
        self.drift.flags.writeable = False
        self.error = np.zeros(nj)
        self._tmp = np.zeros(nj)
        self._state = None

    @classmethod
    def from_spec(cls, spec: PostureSpec, robot, state0, tasks) -> PostureTask:
        return cls(spec, state0.theta, robot.nv)

    def update(self, t: float, state) -> None:
        if state is not self._state:
            self._state = state
            self._theta, self._dtheta = state.theta, state.dtheta
        np.subtract(self.theta0, self._theta, out=self.error)
        a = np.multiply(self.spec.kp, self.error, out=self.acc_ref)
        a -= np.multiply(self.spec.kd, self._dtheta, out=self._tmp)
