"""``pd-hold``: joint PD around the initial posture with contact-consistent gravity compensation.

A reference controller so the runner has something to run before RNS/OSC/QP: it does not
track hand or CoM tasks. Static equilibrium ``g = Uᵀτ + J_Fᵀ λ`` splits into base rows
``g_B = J_F,Bᵀ λ`` (minimum-norm foot wrenches λ that carry the robot's weight) and link rows
``τ = g_l − J_F,lᵀ λ``; a PD term scaled by the link inertia is added:
``τ += M_l (K_p (θ0 − θ) − K_d θ̇)`` (uniform bandwidth for heavy legs and light arms).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.controller import Command, log, setting, start_reset
from wbc.model.statics import static_foot_split


@dataclass(frozen=True)
class PDHoldConfig:
    kp: float = setting(100.0, min=0.0, tune=log(10.0, 1000.0))   # [1/s²]
    kd: float = setting(20.0, min=0.0, tune=log(1.0, 100.0))    # [1/s]


class PDHoldController:
    name = "pd-hold"
    version = "1"
    config_class = PDHoldConfig

    def reset(self, context, tasks, config) -> None:
        start_reset(self, context, tasks, config)
        self.feet, self.posture = tasks.stacked("contact"), tasks["posture"]
        self._theta0 = np.array(self.posture.theta0)       # constant: the initial posture
        self._kp, self._kd = self.config.kp, self.config.kd
        self.diagnostics_layout = {"foot_wrench_ref": self.feet.dim}

    def compute(self, state, t: float) -> Command:
        tau, lam = static_foot_split(state, self.feet.J)
        theta_err = self._theta0 - state.theta
        tau += state.M[6:, 6:] @ (self._kp * theta_err - self._kd * state.dtheta)
        return Command(tau=tau, diagnostics={"foot_wrench_ref": lam})
