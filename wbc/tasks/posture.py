"""Posture task: joint PD towards the initial posture (lowest priority / damping)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wbc.tasks.base import Task

if TYPE_CHECKING:
    from wbc.scenario import PostureTask as PostureSpec


class PostureTask(Task):
    """``acc_ref = K_p (θ0 − θ) − K_d θ̇`` on the nj joints; ``jacobian = [0 I]`` (nj×nv)."""

    name = "posture"

    def __init__(self, spec: PostureSpec, theta0: np.ndarray, nv: int):
        self.spec = spec
        self.theta0 = np.array(theta0)
        nj = len(theta0)
        self.jacobian = np.hstack([np.zeros((nj, nv - nj)), np.eye(nj)])
        self.jacobian.flags.writeable = False
        self.drift = np.zeros(nj)

    def update(self, t: float, state) -> None:
        self.error = self.theta0 - state.theta
        self.acc_ref = self.spec.kp * self.error - self.spec.kd * state.dtheta
