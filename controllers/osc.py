"""``osc``: Khatib's operational-space controller, whole-body, contact-consistent, hybrid motion/force.

Khatib, "A unified approach for motion and force control of robot manipulators: the operational
space formulation", IEEE J. Robotics & Automation 3(1), 1987 (the paper's ref. [1]); Sentis &
Khatib, "Synthesis of whole-body behaviors through hierarchical control of behavioral
primitives", IJHR 2(4), 2005 (ref. [11]) for the floating base with contacts.

Numbered equations of this module (O1)-(O8), in Pinocchio coordinates, U = [0 I] (nj × nv):

(O1) Dynamics with the feet constraint:  M v̇ + h = Uᵀτ + J_cᵀλ,  J_c v̇ + J̇_c v = a_c
     (a_c = the foot tasks' acc_ref; zero gains give the pure constraint).
(O2) Contact-consistent solution (f_H: the hand force of the model with the wall, see (O5)):
     Λ_c = (J_c M⁻¹ J_cᵀ)⁻¹, J̄_c = M⁻¹J_cᵀΛ_c, N_c = I − J̄_c J_c,
     v̇ = X Uᵀτ + w  with  X = N_c M⁻¹ (= M⁻¹N_cᵀ)  and  w = J̄_c (a_c − J̇_c v) − X h,
     λ = Λ_c (a_c − J̇_c v) − J̄_cᵀ (Uᵀτ − h + J_Hᵀ f_H).
(O3) Torque-space inverse inertia:  Φ* = U N_c M⁻¹ N_cᵀ Uᵀ = U X Uᵀ  (nj × nj, rank nv − rank J_c).
(O4) A task x_k with Jacobian J_k:  ẍ_k = G_k τ + b_k,  G_k = J_k X Uᵀ (= J_k* Φ*),
     b_k = J̇_k v + J_k w.  J_k* = G_k Φ*⁺ is Sentis' contact-consistent Jacobian and
     Λ_k* = (J_k* Φ* J_k*ᵀ)⁻¹ = (G_k Φ*⁺ G_kᵀ)⁻¹ its inertia.
(O5) Level 1, both hands, hybrid (Khatib 1987, S = S_H force axes, S⊥ = I − S):
     F_1 = Λ_1 S⊥ ẍ_ref + S f_ref − Λ_1 b_1 − S Λ_1 D ẋ_H,   τ_1 = J_1*ᵀ F_1 = Φ*⁺G_1ᵀF_1.
     −Λ_1 b_1 is the μ + p compensation; f_ref the push on the environment (task force);
     D the force-axis damping of the hand task (as in ``rns``; D = 0 is Khatib's law).
(O6) Null space of level 1 (dynamically consistent):  N_1*ᵀ = I − Φ*⁺ G_1ᵀ Λ_1 G_1.
(O7) Level 2, centroidal momentum (or CoM) in N_1*, seeing the wall: w_H = w + X J_Hᵀ f_H,
     f_H = −S (f_ref − Λ_1 D ẋ_H) the hand force (O5) implies, b_2 = J̇_2 v + J_2 w_H;
     G_2|1 = G_2 N_1*ᵀ,
     Λ_2|1 = (G_2|1 Φ*⁺ G_2|1ᵀ)⁻¹,  F_2 = Λ_2|1 (ḣ_ref − b_2 − G_2 τ_1),  τ_2 = Φ*⁺ G_2|1ᵀ F_2,
     N_12*ᵀ = N_1*ᵀ − Φ*⁺ G_2|1ᵀ Λ_2|1 G_2|1.
(O8) Level 3, posture with joint damping in the remaining null space, Φ*⁺ as the joint inertia:
     τ_3 = N_12*ᵀ Φ*⁺ (θ̈_ref − w_H,θ − Φ* (τ_1 + τ_2)),   τ = τ_1 + τ_2 + τ_3.

Why (O5) is exact: with the force axes blocked by the environment (S ẍ = 0, hand force along S
only) the motion rows give S⊥ẍ = S⊥ẍ_ref and the force rows a push of exactly
S (f_ref − Λ_1 D ẋ_H) — the tests check both in the controller's own constrained model (feet and
wall as constraints). Without a contact the motion axes would feel Λ_1⁻¹ S f_ref (Khatib's
coupling), which is why levels 2-3 and λ use the model with the wall (valid because the welded
feet leave the constrained robot fully actuated: J X J_Hᵀ = Λ_1⁻¹).

Level 2 defaults to the CoM (3 rows). The full 6-D momentum (``momentum = true``) leaves 2 DoF
below it (both arms' swivel), and its angular rows are weak: with the hands held, angular
momentum is made mostly by the light upper-arm yaw joints (smallest eigenvalues of
G_2|1 Φ*⁺ G_2|1ᵀ on the angular rows ≈ 0.02 kg·m² against ≈ 3-5 kg on the linear ones, HOAP-2
standing). The exact inverse spins them up (``com-sway`` diverged at 1.1 s, measured). With
``angular_regularization`` ρ > 0 [kg·m²] level 2 uses Λ_2|1 = (G_2|1 Φ*⁺ G_2|1ᵀ + ρ D_a)⁻¹,
D_a = diag(0₃, I₃): the linear rows stay exact (ẍ_2 = r − ρ D_a Λ_2|1 r) and each angular
direction is realised by the fraction σ/(σ + ρ) of its demand — the same soft angular row as
``rns-ns`` (docs/rns.md). ρ = 0.01 kg·m²: com-sway ok (measured). Its projector N_12* is then
built with that Λ_2|1, so the posture level may disturb the angular rows slightly.

Singularities: Λ_c, Λ_1 and Λ_2|1 are inverted by :func:`wbc.linalg.damped_psd_inverse`
(exact while σ_min ≥ ``rcond``·σ_max, damped least squares with δ = ``damping``·σ_max
otherwise); Φ*⁺ is a truncated pseudo-inverse (``phi_rcond``). Ranks and the number of damped
inverses are diagnostics, never exceptions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.controller import Command, setting, start_reset
from wbc.linalg import damped_psd_inverse, psd_pinv


@dataclass(frozen=True)
class OSCConfig:
    """Controller settings (``[controllers.osc]``). Task gains live in the scenario's tasks."""

    momentum: bool = setting(False)  # level 2: true = centroidal momentum [p; l_c] (6), false = CoM (3); see below
    posture: bool = setting(True)    # level 3 posture (joint PD + damping) in the remaining null space
    rcond: float = setting(1e-8, gt=0.0, max=1.0)      # σ_min/σ_max below which a task inertia is damped
    damping: float = setting(1e-4, min=0.0, max=1.0)   # δ/σ_max of the damped inverse
    phi_rcond: float = setting(1e-9, gt=0.0, max=1.0)  # truncation of Φ*⁺ (its null space: internal foot-force torques)
    predict_hand_force: bool = setting(True)  # levels 2-3 and λ of (O2) see the wall force (O5) implies
    angular_regularization: float = setting(0.01, min=0.0)  # ρ [kg·m²] on the angular rows of level 2 (momentum)


class OSCController:
    name = "osc"
    version = "1"
    config_class = OSCConfig

    def reset(self, context, tasks, config) -> None:
        start_reset(self, context, tasks, config)
        self.nj = context.robot.nj

    # -- (O1)-(O3): contact-consistent dynamics ---------------------------------------------------
    def contact_dynamics(self, state):
        """X = N_c M⁻¹, w, Λ_c, J̄_c and the contact rank (O2); ``rank_c`` < rows is recorded."""
        t, c = self.tasks, self.config
        J_c = t.foot_jacobian
        MJc = state.M_inv @ J_c.T
        Lambda_c, rank_c, damped_c = damped_psd_inverse(J_c @ MJc, c.rcond, c.damping)
        Jbar_c = MJc @ Lambda_c
        X = state.M_inv - Jbar_c @ MJc.T
        r_c = t.foot_acc_ref - t.foot_drift
        w = Jbar_c @ r_c - X @ state.nle
        return X, w, Lambda_c, Jbar_c, r_c, rank_c, damped_c

    @staticmethod
    def task_maps(J, drift, XU, w):
        """G = J X Uᵀ and b = J̇v + J w of (O4)."""
        return J @ XU, drift + J @ w

    # -- (O5): level 1, hybrid hands -------------------------------------------------------------
    def hand_task_force(self, Lambda_1, b_1):
        """F_1 = Λ_1 S⊥ ẍ_ref + S f_ref − Λ_1 b_1 − S Λ_1 D ẋ_H (O5)."""
        t = self.tasks
        F = Lambda_1 @ (t.S_H_perp * t.hand_acc_ref - b_1)
        F += t.S_H * (t.hand_force_ref - Lambda_1 @ (t.hand_force_damping * t.hand_velocity))
        return F

    def level2_task(self, state):
        """(J_2, J̇_2 v, ẍ_2,ref): momentum (A_G, Ȧ_G v, ḣ_ref) or CoM (J_com, J̇_com v, r̈_c,ref)."""
        com = self.tasks.com
        if self.config.momentum:
            return com.jacobian, com.drift, com.hdot_ref
        return com.com_jacobian, com.com_drift, com.acc_ref

    def torque_levels(self, state):
        """(τ_1, τ_2, τ_3, info) of (O5), (O7), (O8); ``info`` holds the diagnostics' sources."""
        c, tasks = self.config, self.tasks
        X, w, Lambda_c, Jbar_c, r_c, rank_c, damped_c = self.contact_dynamics(state)   # (O2)
        XU = X[:, 6:]
        Phi = XU[6:]                                                                  # (O3)
        Phi_pinv, rank_phi = psd_pinv(Phi, c.phi_rcond)
        n_damped = int(damped_c)

        J_H = tasks.hand_jacobian
        G1, b1 = self.task_maps(J_H, tasks.hand_drift, XU, w)                         # (O4)
        PG1 = Phi_pinv @ G1.T
        Lambda_1, rank_1, damped = damped_psd_inverse(G1 @ PG1, c.rcond, c.damping)
        n_damped += damped
        F1 = self.hand_task_force(Lambda_1, b1)                                       # (O5)
        tau1 = PG1 @ F1
        NT = np.eye(self.nj) - PG1 @ (Lambda_1 @ G1)                                  # (O6)

        # The levels below see the accelerations of the model with the wall: the hand force
        # along S that (O5) implies, f_H = −S (f_ref − Λ_1 D ẋ_H) on the robot, enters w.
        f_H = self.predicted_hand_force(Lambda_1)
        w_H = w + X @ (J_H.T @ f_H)

        J2, drift2, ref2 = self.level2_task(state)                                     # (O7)
        G2, b2 = self.task_maps(J2, drift2, XU, w_H)
        G21 = G2 @ NT
        PG21 = Phi_pinv @ G21.T
        Lambda_21_inv = G21 @ PG21
        if c.momentum and c.angular_regularization:
            Lambda_21_inv[3:, 3:] += c.angular_regularization * np.eye(3)     # soft angular rows
        Lambda_21, rank_2, damped = damped_psd_inverse(Lambda_21_inv, c.rcond, c.damping)
        n_damped += damped
        F2 = Lambda_21 @ (ref2 - b2 - G2 @ tau1)
        tau2 = PG21 @ F2
        NT = NT - PG21 @ (Lambda_21 @ G21)

        tau3 = np.zeros(self.nj)
        if c.posture:                                                                 # (O8)
            theta_acc = tasks.posture.acc_ref - w_H[6:] - Phi @ (tau1 + tau2)
            tau3 = NT @ (Phi_pinv @ theta_acc)

        gen = J_H.T @ f_H - state.nle
        gen[6:] += tau1 + tau2 + tau3
        lam = Lambda_c @ r_c - Jbar_c.T @ gen                                          # (O2)
        info = {
            "F_hand": F1, "F_level2": F2, "Lambda_hand_diag": np.diag(Lambda_1).copy(),
            "hand_force_model": f_H, "foot_wrench_ref": lam, "rank_Phi": float(rank_phi),
            "rank_contact": float(rank_c), "rank_hand": float(rank_1), "rank_level2": float(rank_2),
            "n_damped": float(n_damped),
        }
        return tau1, tau2, tau3, info

    def predicted_hand_force(self, Lambda_1):
        """Hand force on the robot in the model with the wall (S ẍ_H = 0): −S (f_ref − Λ_1 D ẋ_H).

        Zero with ``predict_hand_force = false`` (free-space Khatib) and on motion-only hands."""
        t = self.tasks
        if not self.config.predict_hand_force:
            return np.zeros_like(t.hand_force_ref)
        return -t.S_H * (t.hand_force_ref - Lambda_1 @ (t.hand_force_damping * t.hand_velocity))

    def compute(self, state, t: float) -> Command:
        tau1, tau2, tau3, info = self.torque_levels(state)
        return Command(tau=tau1 + tau2 + tau3, diagnostics=info)
