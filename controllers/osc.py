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
(O5) Level 1 (the tasks of priority 1: both hands by default), hybrid (Khatib 1987, S = the
     force rows of the level, S⊥ = I − S):
     F_1 = Λ_1 S⊥ ẍ_ref + S f_ref − Λ_1 b_1 − S Λ_1 D ẋ_H,   τ_1 = J_1*ᵀ F_1 = Φ*⁺G_1ᵀF_1.
     −Λ_1 b_1 is the μ + p compensation; f_ref the push on the environment (task force; the
     tasks give f_robot = −f_ref); D the force-axis damping of the hand task (as in ``rns``;
     D = 0 is Khatib's law).
(O6) Null space of level 1 (dynamically consistent):  N_1*ᵀ = I − Φ*⁺ G_1ᵀ Λ_1 G_1.
(O7) Level k ≥ 2 (the tasks of the k-th priority, stacked: by default the CoM — or the centroidal
     momentum — with the trunk if the scenario has one) in N_{k−1}*, seeing the wall:
     w_H = w + X J_Hᵀ f_H, f_H = −S (f_ref − Λ_1 D ẋ_H) the hand force (O5) implies,
     b_k = J̇_k v + J_k w_H; G_k|k−1 = G_k N_{k−1}*ᵀ,
     Λ_k = (G_k|k−1 Φ*⁺ G_k|k−1ᵀ)⁻¹,  F_k = Λ_k (ẍ_k,ref − b_k − G_k Σ_{j<k} τ_j),
     τ_k = Φ*⁺ G_k|k−1ᵀ F_k,  N_k*ᵀ = N_{k−1}*ᵀ − Φ*⁺ G_k|k−1ᵀ Λ_k G_k|k−1.
     A level with force rows is hybrid as in (O5) and its implied force enters w_H below it.
(O8) Last level, posture with joint damping in the remaining null space N_K*, Φ*⁺ as the joint
     inertia:  τ_p = N_K*ᵀ Φ*⁺ (θ̈_ref − w_H,θ − Φ* Σ τ_k),   τ = Σ τ_k + τ_p.
(O9) Normal-force bound f_n,i ≤ load_i F_max of each sole in load transfer, met by internal-force
     torques τ_int = Z y (Z: the null space of Φ*; no acceleration changes), Δλ = −J̄_cᵀ Uᵀ Z y:
     f_n,i = b_i for a sole over its bound.
(O10) ``internal_forces = "centred"`` (``auto``: when a foot swings in the scenario): y also
     minimises the soles' friction ratios and CoP offsets Σ‖C_i λ_i‖² (linearised at f_n,i) and
     keeps f_n,i ≥ f_min; ``least-norm``, or
     ``auto`` without a swing: none added (Φ*⁺'s least-norm torques, the controller of
     (O1)-(O8) unchanged). docs/osc.md.

A changing contact set (docs/osc.md): J_c stacks the active contacts only (``tasks.active_contacts``;
a swinging foot's wrench is exactly 0), a swinging foot's 6-D task joins the level of its priority
(the hands' by default); the layout is rebuilt whenever ``tasks.structure_version`` changes.

Why (O5) is exact: with the force axes blocked by the environment (S ẍ = 0, hand force along S
only) the motion rows give S⊥ẍ = S⊥ẍ_ref and the force rows a push of exactly
S (f_ref − Λ_1 D ẋ_H) — the tests check both in the controller's own constrained model (feet and
wall as constraints). Without a contact the motion axes would feel Λ_1⁻¹ S f_ref (Khatib's
coupling), which is why levels 2-3 and λ use the model with the wall (valid because the welded
feet leave the constrained robot fully actuated: J X J_Hᵀ = Λ_1⁻¹).

The levels come from the tasks' priorities (docs/tasks.md); of the CoM and momentum tasks in one
level (both priority 2 by default) ``momentum`` picks one: the CoM (3 rows, default) or the
full 6-D momentum. The momentum (``momentum = true``) leaves 2 DoF
below it (both arms' swivel), and its angular rows are weak: with the hands held, angular
momentum is made mostly by the light upper-arm yaw joints (smallest eigenvalues of
G_2|1 Φ*⁺ G_2|1ᵀ on the angular rows ≈ 0.02 kg·m² against ≈ 3-5 kg on the linear ones, HOAP-2
standing). The exact inverse spins them up (results/README.md, "`osc`'s angular rows"). With
``angular_regularization`` ρ > 0 [kg·m²] level 2 uses Λ_2|1 = (G_2|1 Φ*⁺ G_2|1ᵀ + ρ D_a)⁻¹,
D_a = diag(0₃, I₃): the linear rows stay exact (ẍ_2 = r − ρ D_a Λ_2|1 r) and each angular
direction is realised by the fraction σ/(σ + ρ) of its demand — the same soft angular row as
``rns-ns`` (docs/rns.md), ρ = 0.01 kg·m² by default. Its projector N_12* is then
built with that Λ_2|1, so the posture level may disturb the angular rows slightly.

Singularities: Λ_c, Λ_1 and Λ_2|1 are inverted by :func:`wbc.linalg.damped_psd_inverse`
(exact while σ_min ≥ ``rcond``·σ_max, damped least squares with δ = ``damping``·σ_max
otherwise); Φ*⁺ is a truncated pseudo-inverse (``phi_rcond``). Ranks and the number of damped
inverses are diagnostics, never exceptions. Diagnostics of level 1: ``F_hand``, ``rank_hand``,
``Lambda_hand_diag``, ``hand_force_model`` (f_H); of level k ≥ 2: ``F_level{k}``, ``rank_level{k}``
(over a level's rows other than swing tasks); with a schedule that lifts a foot also ``F_swing``
and ``normal_force_excess`` [N] (O9).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.controller import Command, log, setting, start_reset
from wbc.linalg import damped_psd_inverse, eigh, psd_pinv

CENTRING_PASSES = 2         # (O10) linearisations of the CoP offsets m/f_n (the second at the first's wrenches)
NORMAL_FORCE_TOL = 1e-9     # a normal force over its bound by less than this fraction of F_max is not corrected


@dataclass(frozen=True)
class OSCConfig:
    """Controller settings (``[controllers.osc]``). Task gains live in the scenario's tasks."""

    momentum: bool = setting(False)  # level 2: true = centroidal momentum [p; l_c] (6), false = CoM (3); see below
    posture: bool = setting(True)    # level 3 posture (joint PD + damping) in the remaining null space
    rcond: float = setting(1e-8, gt=0.0, max=1.0)      # σ_min/σ_max below which a task inertia is damped
    damping: float = setting(1e-4, min=0.0, max=1.0, tune=log(1e-6, 1e-2))   # δ/σ_max of the damped inverse
    phi_rcond: float = setting(1e-9, gt=0.0, max=1.0)  # truncation of Φ*⁺ (its null space: internal foot-force torques)
    predict_hand_force: bool = setting(True)  # levels 2-3 and λ of (O2) see the wall force (O5) implies
    angular_regularization: float = setting(0.01, min=0.0, tune=log(1e-3, 0.1))  # ρ [kg·m²] on the angular rows of level 2 (momentum)
    internal_forces: str = setting("auto", choices=("auto", "least-norm", "centred"))  # (O10): the soles' internal forces; auto = centred when a foot swings in the scenario
    normal_force_min: float = setting(0.02, min=0.0, max=1.0)  # (O10) f_min/(m g): a centred sole's normal force is kept above it


class OSCController:
    name = "osc"
    version = "1"
    config_class = OSCConfig
    # wbc tune: its own task gains ([controllers.osc.tasks], docs/tuning.md)
    tune_tasks = {"com.kp": log(20.0, 500.0), "com.kd": log(5.0, 80.0), "posture.kp": log(1.0, 100.0),
                  "posture.kd": log(1.0, 40.0), "hands.*.kp": log(100.0, 2000.0), "hands.*.kd": log(10.0, 150.0), "hands.*.kf": log(0.2, 5.0)}

    def reset(self, context, tasks, config) -> None:
        start_reset(self, context, tasks, config)
        self.nj = context.robot.nj
        self.tasks = tasks
        self.feet = tuple(t.name for t in tasks.of_kind("contact"))
        self.swing_feet = tuple(f for f in self.feet if f"{f}_swing" in tasks)
        self.foot_rows = {f: slice(6 * i, 6 * i + 6) for i, f in enumerate(self.feet)}
        self.force_max = float(getattr(tasks, "contact_force_max", np.inf))
        self._eye = np.eye(self.nj)
        self._rho_eye = self.config.angular_regularization * np.eye(3)
        mode = self.config.internal_forces
        self.centred = mode == "centred" or (mode == "auto" and bool(self.swing_feet))
        self.weight = context.robot.mass * float(np.linalg.norm(context.robot.model.gravity.linear))
        self.force_min = self.config.normal_force_min * self.weight
        self._build(tasks)
        self.diagnostics_layout = self.layout_of(self.levels, 6 * len(self.feet), len(self.swing_feet))

    def _build(self, tasks) -> None:
        """The layout of the current membership (O1)-(O8): the active contacts' stack, the levels
        (a swinging foot's task joins the level of its priority), made again whenever
        ``tasks.structure_version`` changes (:meth:`compute`)."""
        self.version = tasks.structure_version
        self.active = tuple(tasks.active_contacts)
        self.contacts = tasks.stacked(self.active) if self.active else None
        self.levels = tuple(tasks.stacked(level) for level in self.task_levels(tasks))
        self.posture_task = tasks["posture"] if "posture" in tasks else None
        self._prepared = None

    @staticmethod
    def layout_of(levels, n_contact: int, n_swing: int = 0) -> dict[str, int]:
        """The diagnostics of :meth:`torque_levels` (name → size, 0 = a scalar), in their order.
        A level's entries cover its rows other than swing tasks; the swing tasks' F is
        ``F_swing`` (6 per foot that swings in the scenario, NaN while it stands)."""
        layout = {}
        for k, stack in enumerate(levels, start=1):
            key = "hand" if k == 1 else f"level{k}"
            dim = sum(t.dim for t in stack.tasks if t.kind != "swing")
            if k == 1 or stack.S.any():
                layout["hand_force_model" if k == 1 else f"force_model_level{k}"] = dim
            layout[f"F_{key}"], layout[f"rank_{key}"] = dim, 0
            if k == 1:
                layout["Lambda_hand_diag"] = dim
        if n_swing:
            layout["F_swing"], layout["normal_force_excess"] = 6 * n_swing, 0
        return {**layout, "foot_wrench_ref": n_contact, "rank_Phi": 0, "rank_contact": 0, "n_damped": 0}

    def _prepare(self) -> None:
        """What depends on the levels' structure alone, made once (again if ``levels`` is
        replaced): per level its diagnostic keys, the soft angular rows (or None), whether it has
        force rows, whether its projector (O6) is needed below it, the rows of its tasks other
        than swing tasks (None: all) and where its swing rows go in ``F_swing``."""
        c = self.config
        rho, posture = c.angular_regularization, c.posture and self.posture_task is not None
        plan = []
        for k, stack in enumerate(self.levels, start=1):
            r = stack.rows.get("momentum")
            soft = (slice(r.start + 3, r.stop),) * 2 if r is not None and rho else None
            key = "hand" if k == 1 else f"level{k}"
            swing = [(stack.rows[t.name], 6 * self.swing_feet.index(t.foot)) for t in stack.tasks
                     if t.kind == "swing" and t.foot in self.swing_feet]
            keep = None
            if swing:
                keep = np.concatenate([np.arange(stack.dim)[stack.rows[t.name]] for t in stack.tasks
                                       if t.kind != "swing"] or [np.zeros(0, dtype=int)])
            plan.append((k, f"F_{key}", f"rank_{key}", "hand_force_model" if k == 1 else f"force_model_level{k}",
                         soft, bool(stack.S.any()), k < len(self.levels) or posture, keep, tuple(swing)))
        self._plan = tuple(plan)
        self._posture = posture
        self._contact_rows = np.concatenate([np.arange(6 * t.index, 6 * t.index + 6) for t in self.active]) \
            if self.active else np.zeros(0, dtype=int)
        self._prepared = self.levels

    def task_levels(self, tasks) -> list[tuple]:
        """The levels (O5)-(O7): the tasks of each priority, in priority order (default: hands;
        CoM; …). Of the CoM and momentum tasks in one level, ``momentum`` picks one (they share
        the linear rows); the posture is the last, joint-space level (O8) whatever its priority."""
        drop = "com" if self.config.momentum else "momentum"
        out = []
        for level in tasks.levels().values():
            kinds = {t.kind for t in level}
            level = tuple(t for t in level if t.kind != "posture"
                          and not (t.kind == drop and {"com", "momentum"} <= kinds))
            if level:
                out.append(level)
        return out

    # -- (O1)-(O3): contact-consistent dynamics ---------------------------------------------------
    def contact_dynamics(self, state):
        """X = N_c M⁻¹, w, Λ_c, J̄_c and the contact rank (O2) of the active contacts; ``rank_c`` <
        rows is recorded. Without an active contact (flight) X = M⁻¹, w = −M⁻¹h."""
        c, ct = self.config, self.contacts
        M_inv = state.M_inv
        if ct is None:
            return M_inv, -M_inv.dot(state.nle), np.zeros((0, 0)), np.zeros((len(M_inv), 0)), np.zeros(0), 0, False
        J_c = ct.J
        MJc = M_inv.dot(J_c.T)
        Lambda_c, rank_c, damped_c = damped_psd_inverse(J_c.dot(MJc), c.rcond, c.damping)
        Jbar_c = MJc.dot(Lambda_c)
        X = M_inv - Jbar_c.dot(MJc.T)
        r_c = ct.acc_ref - ct.drift
        w = Jbar_c.dot(r_c)
        w -= X.dot(state.nle)
        return X, w, Lambda_c, Jbar_c, r_c, rank_c, damped_c

    def internal_forces(self, state, lam, Jbar_c, Phi, rank_phi: int, exact: bool = True):
        """(O9)-(O10) The soles' internal forces: (τ_int or None, λ, the largest normal-force excess [N]).

        λ is affine in torques of the null space of Φ* (the internal-force torques of Sentis,
        Park & Khatib, IEEE T-RO 26(3), 2010): τ_int = Z y with Z the eigenvectors of Φ*'s
        truncated eigenvalues (the null space Φ*⁺ leaves out) changes no acceleration
        (X Uᵀ Z = 0) and changes λ by B y, B = −J̄_cᵀ Uᵀ Z. y minimises, when ``centred``
        (O10), Σ_i ‖C_i λ_i‖² — each sole's tangential force and its moments about the sole
        centre divided by the sole's half sizes (CoP offsets, as forces) — and, in any case,
        subject to (O9) f_n,i = b_i = load_i F_max for every sole in load transfer (load_i < 1)
        that is over its bound. Nothing is added without an internal force (one sole), while
        Λ_c is damped (``exact`` False), or when neither applies."""
        if rank_phi == self.nj or not exact:
            return None, lam, self._excess(state, lam)
        if not (self.centred or self._over(state, lam)):
            return None, lam, self._excess(state, lam)
        sigma, V = eigh(Phi)                   # ascending: the null space of Φ* first (Φ*⁺'s truncation)
        Z = V[:, :self.nj - rank_phi]
        B = -Jbar_c[6:].T.dot(Z)
        n = Z.shape[1]
        if self.centred:                       # CoP offsets and friction ratios, linearised at λ (twice)
            y = np.zeros(n)
            for _ in range(CENTRING_PASSES):
                C = self._cop_rows(state, lam + B.dot(y))
                H, g = C.dot(B), -C.dot(lam)
                y = np.linalg.lstsq(H, g, rcond=None)[0]
        else:                                  # least norm: min ‖y‖²
            H, g, y = np.eye(n), np.zeros(n), np.zeros(n)
        pinned = self._over(state, lam + B.dot(y))
        if pinned:
            E = np.zeros((len(pinned), len(lam)))
            for r, (j, _) in enumerate(pinned):
                E[r, 6 * j:6 * j + 3] = state.foot_rot[self.active[j].index][:, 2]
            e = np.array([target for _, target in pinned]) - E.dot(lam)
            EB = E.dot(B)
            K = np.block([[H.T.dot(H), EB.T], [EB, np.zeros((len(pinned), len(pinned)))]])
            y = np.linalg.lstsq(K, np.concatenate([H.T.dot(g), e]), rcond=None)[0][:n]
        tau_int = Z.dot(y)
        lam = lam + B.dot(y)
        return tau_int, lam, self._excess(state, lam)

    def _over(self, state, lam) -> list[tuple[int, float]]:
        """(sole, its normal force's target) of the active soles whose normal force in ``lam`` is
        over its bound (in load transfer: load < 1) or, when ``centred``, under the floor
        f_min = ``normal_force_min`` · m g (lowered to the bound where that is smaller)."""
        tol = NORMAL_FORCE_TOL * self.force_max
        out = []
        for j, t in enumerate(self.active):
            f_n = float(state.foot_rot[t.index][:, 2].dot(lam[6 * j:6 * j + 3]))
            bound = t.load * self.force_max if t.load < 1.0 else np.inf
            if f_n > bound + tol:
                out.append((j, max(bound, 0.0)))
            elif self.centred and f_n < min(self.force_min, bound) - tol:
                out.append((j, min(self.force_min, bound)))
        return out

    def _cop_rows(self, state, lam) -> np.ndarray:
        """C of (O10) at the wrenches ``lam``: per active sole the rows [f_x, f_y, m_x/h_y, m_y/h_x,
        m_z/h] / f_n in the sole's frame (h_x, h_y its half sizes, h = their norm, f_n its normal
        force in ``lam``, at least f_min): its friction ratio and CoP offset as fractions of the
        sole, linear in its wrench (world axes at the sole centre) at fixed f_n."""
        C = np.zeros((5 * len(self.active), 6 * len(self.active)))
        floor = max(self.force_min, 1e-3 * self.weight)
        for j, t in enumerate(self.active):
            R = state.foot_rot[t.index]
            f_n = max(float(R[:, 2].dot(lam[6 * j:6 * j + 3])), floor)
            hx, hy = t.half_size
            C[5 * j:5 * j + 2, 6 * j:6 * j + 3] = R.T[:2] / f_n
            C[5 * j + 2:5 * j + 5, 6 * j + 3:6 * j + 6] = R.T / (f_n * np.array([[hy], [hx], [np.hypot(hx, hy)]]))
        return C

    def _excess(self, state, lam) -> float:
        """max_i (f_n,i − load_i · F_max) over the active contacts [N] (≤ 0: every bound met)."""
        return max((float(state.foot_rot[t.index][:, 2].dot(lam[6 * j:6 * j + 3])) - t.load * self.force_max
                    for j, t in enumerate(self.active)), default=-np.inf)

    # -- (O4)-(O8): the levels ------------------------------------------------------------------
    def torque_levels(self, state):
        """(τ_1, …, τ_K, τ_posture, info) of (O5), (O7), (O8); ``info`` holds the diagnostics."""
        _, taus, tau_p, info = self._solve(state)
        return (*taus, tau_p, info)

    def _solve(self, state):
        """(τ = Σ τ_k + τ_posture, [τ_1, …, τ_K], τ_posture, diagnostics) of (O2)-(O8).

        Per level k (O4)-(O7): G = J_k X Uᵀ, b = J̇_k v + J_k w_H, G_k|k−1 = G N_{k−1}*ᵀ,
        Λ = (G_k|k−1 Φ*⁺ G_k|k−1ᵀ)⁻¹, F = Λ (S⊥ ẍ_ref − b − G τ_above) − f with the implied force
        f = S (f_robot + Λ D ẋ) on force rows, τ_k = Φ*⁺ G_k|k−1ᵀ F."""
        c = self.config
        if self._prepared is not self.levels:
            self._prepare()
        X, w, Lambda_c, Jbar_c, r_c, rank_c, damped_c = self.contact_dynamics(state)   # (O2)
        XU = X[:, 6:]
        Phi = XU[6:]                                                                  # (O3)
        Phi_pinv, rank_phi = psd_pinv(Phi, c.phi_rcond)
        n_damped = int(damped_c)
        info = {}
        taus, tau, NT, w_H, gen = [], None, None, w, None
        F_swing = np.full(6 * len(self.swing_feet), np.nan) if self.swing_feet else None
        for stack, (k, key_F, key_rank, key_f, soft, forced, project, keep, swing) in zip(self.levels, self._plan):
            J = stack.J
            G = J.dot(XU)                                                             # (O4)
            b = J.dot(w_H)
            b += stack.drift
            Gp = G if NT is None else G.dot(NT)                                       # G_k|k−1
            PG = Phi_pinv.dot(Gp.T)
            Lambda_inv = Gp.dot(PG)
            if soft is not None:
                Lambda_inv[soft] += self._rho_eye                                     # soft angular rows
            Lam, rank, damped = damped_psd_inverse(Lambda_inv, c.rcond, c.damping)
            n_damped += damped
            if forced:                                                                # (O5), (O7)
                r = stack.S_perp * stack.acc_ref
                r -= b
            else:
                r = stack.acc_ref - b
            if tau is not None:
                r -= G.dot(tau)
            F = Lam.dot(r)
            if forced:
                f = Lam.dot(stack.force_damping * stack.velocity)
                f += stack.force_on_robot_ref
                f *= stack.S                 # the force on the robot the level implies
                F -= f
            tau_k = PG.dot(F)
            taus.append(tau_k)
            tau = tau_k if tau is None else tau + tau_k
            if project:                                                               # (O6)
                P = PG.dot(Lam.dot(Gp))
                NT = self._eye - P if NT is None else NT - P
            if forced:
                if not c.predict_hand_force:
                    f = np.zeros_like(f)
                # The levels below see the accelerations of the model with the wall: the force
                # the level implies (on the robot) enters w.
                JTf = J.T.dot(f)
                w_H = w_H + X.dot(JTf)
                gen = JTf - state.nle if gen is None else gen + JTf
                info[key_f] = f if keep is None else f[keep]
            elif k == 1:
                info[key_f] = np.zeros(stack.dim if keep is None else len(keep))
            info[key_F] = F if keep is None else F[keep]
            info[key_rank] = float(rank)
            if k == 1:
                info["Lambda_hand_diag"] = Lam.diagonal().copy() if keep is None else Lam.diagonal()[keep]
            for rows, at in swing:
                F_swing[at:at + 6] = F[rows]

        if self._posture:                                                             # (O8)
            theta_acc = self.posture_task.acc_ref - w_H[6:]
            if tau is not None:
                theta_acc -= Phi.dot(tau)
            tau_p = Phi_pinv.dot(theta_acc)
            if NT is not None:
                tau_p = NT.dot(tau_p)
        else:
            tau_p = np.zeros(self.nj)
        tau = tau_p if tau is None else tau + tau_p
        if gen is None:
            gen = -state.nle
        gen[6:] += tau
        lam = Lambda_c.dot(r_c)                                                        # (O2)
        lam -= Jbar_c.T.dot(gen)
        tau_int, lam, excess = self.internal_forces(state, lam, Jbar_c, Phi, rank_phi, not damped_c)  # (O9)-(O10)
        if tau_int is not None:
            tau = tau + tau_int
        if len(lam) == 6 * len(self.feet):
            info["foot_wrench_ref"] = lam
        else:                                          # an inactive contact's wrench is exactly 0
            wrenches = np.zeros(6 * len(self.feet))
            wrenches[self._contact_rows] = lam
            info["foot_wrench_ref"] = wrenches
        if F_swing is not None:
            info["F_swing"] = F_swing
            info["normal_force_excess"] = excess
        info["rank_Phi"] = float(rank_phi)
        info["rank_contact"] = float(rank_c)
        info["n_damped"] = float(n_damped)
        return tau, taus, tau_p, info

    def compute(self, state, t: float) -> Command:
        if self.tasks.structure_version != self.version:     # the contact set changed: a new layout
            self._build(self.tasks)
        tau, _, _, info = self._solve(state)
        return Command(tau=tau, diagnostics=info)
