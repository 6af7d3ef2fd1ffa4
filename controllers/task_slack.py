"""Task slack of ``rns-ns``'s foot QP when a joint torque limit binds (docs/rns.md §4).

When no internal force u meets the torque rows, the hand force axes (σ) and the linear momentum
rate (δ) are relaxed in one QP in x = [u; σ; δ]; this mixin builds their exact affine effect on the
foot wrenches, hand forces, joint torques (eq. 12) and momentum rate, and the relaxed problem.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from wbc.tasks.contact_wrench import columns_to_sole


class TaskSlack:
    """Methods of :class:`wbc.controllers.rns_ns.RNSNullSpaceController` for the task slack.

    They read the controller's ``config``, ``rns``, ``hands``, ``feet``, ``nh``, ``nf``,
    ``reference_acceleration``, ``task_map`` and the rows it sets at reset: ``slack_rows`` (the
    force-axis rows of f_H that may be relaxed), ``limited_joints`` (the joints with a torque
    row) and ``sole_cone_rows`` ((nf, nc, 6) the sole-frame cone rows, zero-padded)."""

    def force_slack_map(self, state):
        """σ (one per hand force axis) → (δF_F, δτ): the hand force on the robot changes by δf_H = E σ
        (E: unit columns on the force-axis rows) and foot 0 takes the opposite wrench about itself,
        δF_0 = −[E σ; (r_h − r_0) × E σ], so [P_FHf P_Fm] δ[f; m] = 0 (F_imp of eq. 10 unchanged).
        Returns Y (6nf × k) with δF_F = Y σ and T_σ (nj × k) with δτ = T_σ σ = −J_H,θᵀ E σ − J_F,θᵀ Y σ
        (eq. 12 is affine in f_H and F_F) [N, N·m per N]."""
        rows, k = self.slack_rows, len(self.slack_rows)
        E = np.zeros((3 * self.nh, k))
        Y = np.zeros((6 * self.na, k))
        for c, r in enumerate(rows):
            E[r, c] = 1.0
            Y[0:3, c] = -E[3 * (r // 3):3 * (r // 3) + 3, c]
            Y[3:6, c] = -np.cross(state.hand_pos[r // 3] - state.foot_pos[self.contact_feet[0]], E[3 * (r // 3):3 * (r // 3) + 3, c])
        T_s = -(self.hands.J[:, 6:].T @ E) - self.feet.J[:, 6:].T @ Y
        return Y, T_s, E

    def momentum_slack_map(self, state, s, vdot_ref):
        """δ (the linear rows ṗ_ref of Ḣ_ref, eq. 8) → (δF_F, δf_H, δτ, δḢ*): the chain (5), stacked
        solve, (10)-(12) is affine in Ḣ_ref, so each column is the exact difference of the chain at
        Ḣ_ref + e_i and at Ḣ_ref [N, N·m, 1/s² per N]. Only the linear rows: a slack on the angular
        rows is realised by the light joints of §1 (measured: they spin up)."""
        M_BBl, C_B = s.M_BBl, s.C_B
        cols = []
        for i in range(3):
            Hr = s.Hdot_ref.copy()
            Hr[i] += 1.0
            Hr[3:] += np.cross(s.r_bc, np.eye(3)[i])         # δḢ = [e_i; r_bc × e_i]: l̇_c unchanged
            v0, Hd = self.rns.accelerations(state, M_BBl, Hr, C_B)
            si = replace(s, Hdot_ref=Hr, vdot_ref=v0)
            vd = self.reference_acceleration(state, si)
            if self.config.angular_regularization and self.config.consistent:
                Hd = M_BBl @ vd + C_B
            si = self.rns.end_link_wrenches(state, si, Hd)
            cols.append((si.F_F - s.F_F, si.f_H - s.f_H, vd - vdot_ref, Hd - s.Hdot))
        self.task_map(M_BBl)                                   # restore this step's A
        dF, dfH, dv, dH = (np.column_stack(c) for c in zip(*cols))
        dtau = state.M[6:] @ dv - self.feet.J[:, 6:].T @ dF - self.hands.J[:, 6:].T @ dfH
        return dF, dfH, dtau, dH

    def relaxed_problem(self, state, s, vdot_ref, H, g, Cu):
        """The foot QP with task freedom (docs/rns.md §4), in x = [u; ξ]: blocks ξ of self-motion
        accelerations (no task changes), hand force-axis slack σ and momentum-rate slack δ, each
        with its affine effect on the foot wrenches, the hand forces, τ and v̇_ref;
        min ½uᵀHu + gᵀu + Σ ½ w_b ‖ξ_b‖² s.t. the same cone and torque rows, and
        0 ≤ −sgn(f) σ ≤ |f| (σ only shrinks each force-axis force towards 0). Returns
        (H_x, g_x, C_x, extra bounds, effect matrices (F, f_H, τ, v̇) of ξ)."""
        c = self.config
        blocks = []                                            # (dF, dfH, dtau, weight)
        k_s = len(self.slack_rows)
        if k_s:
            Y, T_s, E = self.force_slack_map(state)
            blocks.append((Y, E, T_s, np.zeros((6, k_s)), c.force_slack_weight))
        if c.momentum_slack:
            blocks.append((*self.momentum_slack_map(state, s, vdot_ref), c.momentum_slack_weight))
        dF, dfH, dtau, dH = (np.hstack([b[i] for b in blocks]) for i in range(4))
        wts = np.concatenate([np.full(b[0].shape[1], b[4]) for b in blocks])
        k, n = dF.shape[1], H.shape[0]
        F_sole = columns_to_sole(dF, self.contact_rot(state))
        j = self.limited_joints
        Cs = np.vstack([(self.sole_cone_rows @ F_sole).reshape(-1, k), dtau[j], -dtau[j]])
        Hx = np.zeros((n + k, n + k))
        Hx[:n, :n] = H
        Hx[n:, n:] = np.diag(wts)
        Cx = np.hstack([Cu, Cs])
        bb = np.zeros(0)
        if k_s:
            f = s.f_H[self.slack_rows]
            sgn = np.where(f >= 0.0, 1.0, -1.0)
            off = n
            Cb = np.zeros((2 * k_s, n + k))
            Cb[:k_s, off:off + k_s] = np.diag(sgn)
            Cb[k_s:, off:off + k_s] = -np.diag(sgn)
            Cx, bb = np.vstack([Cx, Cb]), np.concatenate([np.zeros(k_s), np.abs(f)])
        return Hx, np.concatenate([g, np.zeros(k)]), Cx, bb, (dF, dfH, dtau, dH)
