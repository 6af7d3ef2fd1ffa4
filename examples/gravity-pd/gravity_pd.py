"""``gravity-pd``: an example controller plugin that stands.

Static equilibrium of the floating base with the feet in contact, ``g(q) = Uᵀτ + J_Fᵀλ``,
gives the support wrenches λ (minimum norm, base rows) and the joint torques that hold the
robot against gravity (link rows); :func:`wbc.model.statics.static_foot_split` solves both.
A joint PD around the initial posture θ0 is added:

    τ = g(q)_joints − J_F,jointsᵀ λ + K_p (θ0 − θ) − K_d θ̇       [N·m]

Unlike the shipped ``pd-hold`` the gains are plain joint stiffness and damping (not scaled by
the link inertia), so the same numbers act on every joint. The lightest joint bounds them: at a
control period Δt a damping K_d ≥ 2 I/Δt makes the sampled loop unstable; HOAP-2's upper-arm yaw
has I ≈ 1.1e-4 kg·m², so K_d < 0.22 N·m·s/rad at 1 kHz (the default is 0.05).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.controller import Command, setting, start_reset
from wbc.model.statics import static_foot_split


@dataclass(frozen=True)
class GravityPDConfig:
    """``[controllers.gravity-pd]`` of a scenario, checked when the scenario loads."""

    kp: float = setting(5.0, min=0.0)      # joint stiffness K_p [N·m/rad]
    kd: float = setting(0.05, min=0.0)     # joint damping K_d [N·m·s/rad]


class GravityPD:
    name = "gravity-pd"
    version = "1"
    config_class = GravityPDConfig

    def reset(self, context, tasks, config) -> None:
        """Read the settings (``start_reset``), the stacked foot Jacobian and θ0 (``context.q0``)."""
        start_reset(self, context, tasks, config)
        self.feet = tasks.stacked("contact")                       # J_F (6 nf × nv), world-aligned
        self.theta0 = np.array(context.q0[7:])                     # initial joint angles [rad]
        self.tau_max = context.torque_limits                       # the plant's |τ| bounds [N·m]
        self.diagnostics_layout = {"support_force_z": 0}

    def compute(self, state, t: float) -> Command:
        tau, lam = static_foot_split(state, self.feet.J)           # g(q) over feet and joints
        tau = tau + self.config.kp * (self.theta0 - state.theta) - self.config.kd * state.dtheta
        support_z = float(sum(lam[6 * k + 2] for k in range(len(lam) // 6)))   # Σ vertical foot forces [N]
        return Command(tau=np.clip(tau, -self.tau_max, self.tau_max),
                       diagnostics={"support_force_z": support_z})
