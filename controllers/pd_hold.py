"""``pd-hold``: joint PD around the initial posture with contact-consistent gravity compensation.

A reference controller so the runner has something to run before RNS/OSC/QP: it does not
track hand or CoM tasks. Static equilibrium ``g = Uᵀτ + J_Fᵀ λ`` splits into base rows
``g_B = J_F,Bᵀ λ`` (minimum-norm foot wrenches λ that carry the robot's weight) and link rows
``τ = g_l − J_F,lᵀ λ``; a PD term scaled by the link inertia is added:
``τ += M_l (K_p (θ0 − θ) − K_d θ̇)`` (uniform bandwidth for heavy legs and light arms).
The weight is split over the **active** contacts (``tasks.active_contacts``, rebuilt when
``tasks.structure_version`` changes); a lifted foot's wrench is 0.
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
        self.posture = tasks["posture"]
        self._theta0 = np.array(self.posture.theta0)       # constant: the initial posture
        self._kp, self._kd = self.config.kp, self.config.kd
        self.n_feet = len(tasks.of_kind("contact"))
        self._build()
        self.diagnostics_layout = {"foot_wrench_ref": 6 * self.n_feet}

    def _build(self) -> None:
        tasks = self.tasks
        self.feet = tasks.stacked(tasks.active_contacts)
        self._active = [c.index for c in tasks.active_contacts]
        self._version = tasks.structure_version

    def compute(self, state, t: float) -> Command:
        if self.tasks.structure_version != self._version:
            self._build()
        tau, lam = static_foot_split(state, self.feet.J)
        if len(self._active) != self.n_feet:
            full = np.zeros((self.n_feet, 6))
            full[self._active] = lam.reshape(-1, 6)
            lam = full.reshape(-1)
        theta_err = self._theta0 - state.theta
        tau += state.M[6:, 6:] @ (self._kp * theta_err - self._kd * state.dtheta)
        return Command(tau=tau, diagnostics={"foot_wrench_ref": lam})
