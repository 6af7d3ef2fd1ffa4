"""``rns-ns``: the ``rns`` controller with the two open problems of the paper's conclusion (§4)
solved: redundancy resolved in the null space of M_BBl instead of by the torque switch (13), and
a friction- and CoP-aware distribution of the foot wrenches instead of the minimum-norm internal
forces of (10)-(11). Everything else is ``rns`` (eqs. 2-12 through :meth:`RNSController.solve`).

1. Redundancy in the null space of M_BBl (no torque switch; active at every step)
---------------------------------------------------------------------------------
With v̇₀ = M_BBl⁺ (Ḣ_ref − C_B) the reference acceleration of eq. (5) and the stacked task map ::

    A = [J_F; M_BBl; J_H]            (6 nf + 6 + 3 nh) × nv = 24 × 26 for HOAP-2 (rank 24)

``rns-ns`` commands  v̇_ref = v̇₀ + Δv̇_c + Δv̇_n  and the torque of eq. (12) with that v̇_ref
(so Δτ = M_l,rows (Δv̇_c + Δv̇_n); no other term of (12) changes) ::

    Δv̇_c = M⁻¹Aᵀ (A M⁻¹ Aᵀ)⁻¹ r,   r = [ẍ_F,ref − J̇_F v − J_F v̇₀;  0₆;  −J̇_H v − J_H v̇₀]
    Δv̇_n = N̄ a₀,   N̄ = I − M⁻¹Aᵀ (A M⁻¹ Aᵀ)⁻¹ A,   a₀ = −k_d v + k_p [0; θ₀ − θ]

Both lie in N(M_BBl) (the momentum rows of r are 0 and A N̄ = 0), so M_BBl v̇_ref + C_B = Ḣ_ref
exactly as in ``rns``: the momentum rate (eq. 3) is untouched.

Δv̇_n is the damping / posture term that replaces (13), Δv̇_c completes (5) so that it holds the
feet and leaves the hands to (11) (``consistent = false`` drops it: ablation); why each is what it
is (dynamically consistent, realisable with the feet held, power ≤ 0) is in docs/rns.md §5.

Soft angular rows (``angular_regularization`` ρ [kg·m²], default 0.03; docs/rns.md): with feet
and hands held the angular-momentum rows are weak (eigenvalues ≈ 0.02 kg·m² of their Schur
complement on HOAP-2, made by the light upper-arm yaws) and exact rows spin those joints up
(``com-sway`` diverged at 0.31 s). With ρ > 0 the solve is v̇ = w + X λ, (A M⁻¹Aᵀ + ρ D_a) λ =
b − A w (D_a: the angular rows): the minimiser of ½‖v̇ − w‖²_M + ‖l̇_b − l̇_b,ref‖²/(2ρ) with
every other row exact. The rate it realises, Ḣ* = M_BBl v̇_ref + C_B, replaces Ḣ_ref in F_imp of
(10)-(11) (:meth:`compute`), so accelerations and wrenches stay mutually exact; Δv̇_n then is
free of linear but not exactly of angular momentum. ρ = 0 is the exact solve above.

(A M⁻¹ Aᵀ) is factored by Cholesky; the solution is accepted when A v̇_ref = b holds to a relative
1e-11, else refined once; if the factorisation fails or the residual stays (a singular A), an
eigenvalue pseudo-inverse is used instead, counted in ``ns_pinv_count``.

2. Foot force distribution (replaces the min-norm foot part of (10)-(11))
------------------------------------------------------------------------
Given F_imp and the hand rows f_H of (11) (both unchanged), every set of foot wrenches that sums
with the hands to F_imp is ``F = F_mn + Z u``: F_mn the foot wrenches of ``rns`` and u ∈ R^{6(nf−1)}
the internal force/moment between the feet. For foot k ≥ 1 paired with foot 0 ::

    F_k += (f, m),   F_0 −= (f, m + (r_k − r_0) × f)        ([P_Ff P_Fm] Z = 0 exactly)

so the hand rows hold as equality constraints by construction (exact to rounding, not to a
solver tolerance). u solves the QP ::

    min ½ ‖N f_FH(u)‖² + ½ ‖m_F(u)‖²         (the min-norm objective of (11): ‖f_I‖² + ‖m_I‖²)
    s.t. C₀,i [R_iᵀ f_i; R_iᵀ m_i] ≤ d_i  for each foot i (sole axes, moment about the sole centre)

with C₀ the contact wrench cone of the sole, ``foot.wrench_constraints(n, π/n, δ, f_min, yaw=True)``
(:mod:`wbc.tasks.contact_wrench`, rows in newtons): four corner point contacts on the sole rectangle
shrunk by the margin δ, each in a pyramid inscribed in its Coulomb cone with edges on the axes
(n = 4: |f_x| + |f_y| ≤ μ f_z, MuJoCo's pyramidal cone) — the friction pyramid of the resultant,
the CoP inside the shrunk sole, the yaw-moment faces, and f'_z ≥ f_min.

Its unconstrained minimiser is u = 0, the ``rns`` choice: admissible min-norm wrenches are kept
without calling the solver; otherwise proxsuite (dense, 6 variables, the shared warm-start
wrapper :class:`~wbc.controllers.qp.solvers.WarmProxsuite`) redistributes them. No admissible
distribution (proxsuite: primal infeasible) or a solver stopping short: a cold second problem
(``foot_qp_retry_count``; the main one restarts cold after it) finds the least-violating one ::

    min ½ uᵀHu + gᵀu + w t   s.t.  C_u u − t ≤ b,  t ≥ 0        (w = 10³, rows scaled to O(1))

(the smallest largest row violation t [N], then the objective). Admissible after all: counted as
redistributed; else commanded with ``foot_qp_status = 2`` (``foot_qp_infeasible_count``). A solver
failure keeps the min-norm wrenches (status 3, ``foot_qp_failed_count``). ``foot_violation`` [N]
is the largest row violation of the command (≤ 0: admissible), ``foot_violation_minnorm`` that
of the ``rns`` choice.

Joint torque limits (``torque_rows``, docs/rns.md §3): τ = τ₀ + T u (eq. 12 is affine in u), so
|τ_j| ≤ τ_max,j (the context's limits) are rows ±T_j u ≤ τ_max,j ∓ τ₀,j beside the cone rows;
``torque_limit_binding_count`` counts steps whose min-norm torques exceed a limit,
``torque_excess`` [N·m] is max_j |τ_j| − τ_max,j of the command. Task slack (``force_slack``,
``momentum_slack``, docs/rns.md §4): when a limit binds and no u is admissible, one QP in
x = [u; σ; δ] relaxes the hand force axes and the linear momentum rate (status 4,
``task_slack_count``, ``hand_force_slack`` and ``momentum_slack`` [N]).

There is no torque switch: ``tasks.switched`` is ignored and ``switched`` is always 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from wbc.controllers.qp.solvers import WarmProxsuite
from wbc.controllers.rns import METRICS, RNSController
from wbc.controllers.task_slack import TaskSlack
from wbc.controller import Command, linear, log, parse_config, setting
from wbc.errors import ConfigError
from wbc.tasks.contact_wrench import columns_to_sole, rows_to_world, wrench_to_sole

QP_STATUS = {"min-norm admissible": 0, "redistributed": 1, "no admissible distribution": 2,
             "solver failed": 3, "tasks relaxed": 4}
ADMISSIBLE_TOL = 1e-7       # [N] a (scaled) row counts as satisfied up to this
RESIDUAL_TOL = 1e-11        # relative residual of A v̇ = b accepted from the Cholesky solve
_RESIDUAL_TOL2 = RESIDUAL_TOL**2


@dataclass(frozen=True)
class RNSNSConfig:
    """Settings of ``rns-ns`` (``[controllers.rns-ns]``); task gains stay in ``[tasks.*]``."""

    null_kd: float = setting(10.0, min=0.0, tune=log(1.0, 50.0))         # k_d, damping of the self-motion [1/s]
    null_kp: float = setting(0.0, min=0.0)            # k_p, posture stiffness towards θ₀ in the null space [1/s²]
    consistent: bool = setting(True)                  # add Δv̇_c (feet held, hands left to (11)); false = Δv̇_n only
    foot_qp: bool = setting(True)                     # false: keep the min-norm foot wrenches of (10)-(11)
    friction_faces: int = setting(4, min=3, max=64)   # edges of each corner's pyramid inscribed in the cone (≥ 3)
    min_normal_force: float = setting(1.0, min=0.0)   # f_min [N]
    cop_margin: float = setting(0.005, min=0.0, tune=linear(0.0, 0.01))       # δ, distance the CoP keeps from the sole edge [m]
    qp_eps: float = setting(1e-9, gt=0.0)             # proxsuite absolute tolerance [N]
    qp_max_iter: int = setting(200, min=1)
    exact_base_moment: bool = setting(True)           # as in rns
    inertia_damping: float = setting(0.0, min=0.0)    # μ [1/kg] of M_H in (11), as in rns
    moment_length: float = setting(1.0, gt=0.0)       # ℓ [m] of U = ℓ I, as in rns (the foot QP's moments cost ‖m‖²/ℓ²)
    momentum_metric: str = setting("euclidean", choices=METRICS)  # v̇₀ of eq. (5), as in rns
    angular_regularization: float = setting(0.03, min=0.0, tune=log(0.003, 0.3))  # ρ [kg·m²]: soft angular-momentum rows (§1)
    torque_rows: bool = setting(True)                 # the plant's joint torque limits as rows of the foot QP
    force_slack: bool = setting(True)                 # relax the hand force axes when no u meets a binding torque row
    force_slack_weight: float = setting(1.0, gt=0.0)  # w_f [1/N²]: cost of the hand force-axis slack σ (§4)
    momentum_slack: bool = setting(True)              # relax the linear momentum rate ṗ_ref when still infeasible
    momentum_slack_weight: float = setting(1.0, gt=0.0)  # w_p [1/N²]: cost of the linear momentum-rate slack δ


def _check(cfg: RNSNSConfig, source: str, prefix: str, half_sizes, mus) -> None:
    if min(mus) <= 0:
        raise ConfigError(source, "feet.friction", "a friction coefficient > 0 (rns-ns bounds the foot wrenches "
                          "by their friction cones)", min(mus))
    smallest = float(min(np.min(h) for h in half_sizes))
    if cfg.cop_margin >= smallest:
        raise ConfigError(source, f"{prefix}.cop_margin", f"a margin below the smallest sole half size ({smallest:g} m)",
                          cfg.cop_margin)


class RNSNullSpaceController(TaskSlack):
    """``rns`` (its own :class:`RNSController`, ``self.rns``, configured from these settings) with
    the two additions of the module docstring."""

    name = "rns-ns"
    version = "1"
    config_class = RNSNSConfig
    # wbc tune: its own task gains ([controllers.rns-ns.tasks], docs/tuning.md)
    tune_tasks = {"com.kp": log(20.0, 500.0), "com.kd": log(5.0, 80.0), "momentum.k_angular": log(1.0, 50.0),
                  "hands.*.kp": log(100.0, 2000.0), "hands.*.kd": log(10.0, 150.0), "hands.*.kf": log(0.2, 5.0)}

    def reset(self, context, tasks, config) -> None:
        prefix, source, robot = f"controllers.{self.name}", context.source, context.robot
        cfg = parse_config(RNSNSConfig, config, prefix, source)
        contacts = tasks.of_kind("contact")
        _check(cfg, source, prefix, [f.half_size for f in contacts], [f.mu for f in contacts])
        self.rns = rns = RNSController()                           # eqs. (2)-(12), no switch (13)
        rns.reset(context, tasks, {"exact_base_moment": cfg.exact_base_moment, "use_switch": False,
                                   "momentum_metric": cfg.momentum_metric, "load_weighting": False,
                                   "inertia_damping": cfg.inertia_damping, "moment_length": cfg.moment_length,
                                   "angular_regularization": cfg.angular_regularization})
        self.config, self.robot, self.tasks = cfg, robot, tasks
        self.nf, self.nh = rns.nf, rns.nh
        limits = context.torque_limits
        self.limited_joints = np.flatnonzero(np.isfinite(limits)) if cfg.torque_rows else np.array([], dtype=int)
        self.tau_max = limits
        n = cfg.friction_faces                                     # edges on the axes: phase π/n
        rows = [f.wrench_constraints(n, np.pi / n, cfg.cop_margin, cfg.min_normal_force, yaw=True)
                for f in contacts]
        nc = max(len(r.d) for r in rows)                           # pad with 0 ≤ 0 rows to stack
        self._foot_cone_rows = np.stack([np.vstack([r.C, np.zeros((nc - len(r.d), 6))]) for r in rows])  # per robot foot
        self._foot_d = np.stack([np.concatenate([r.d, np.zeros(nc - len(r.d))]) for r in rows])
        self._normal_row = np.array([int(r.rows("normal")[0]) for r in rows])   # −f_z ≤ −f_min
        self.force_max = float(tasks.contact_force_max)            # the load bound's scale [N]
        self._qps = WarmProxsuite(cfg.qp_eps, cfg.qp_max_iter)
        self.counts = {"foot_qp_solved": 0, "foot_qp_infeasible": 0, "foot_qp_failed": 0, "foot_qp_retry": 0,
                       "ns_pinv": 0, "torque_limit_binding": 0, "task_slack": 0}
        self._count_keys = {k: f"{k}_count" for k in self.counts}
        self._counted: dict[str, int] = {}
        self.diagnostics_layout = {**self.rns.diagnostics_layout, **dict.fromkeys(
            ("foot_qp_status", "foot_violation", "torque_excess", "foot_violation_minnorm", "foot_qp_iter",
             "hand_force_slack", "momentum_slack", *self._count_keys.values()), 0)}
        self.layout_version = None
        self.sync_layout()

    def sync_layout(self) -> bool:
        """Rebuild ``rns``'s and this controller's layout when ``tasks.structure_version`` changed."""
        self.rns.sync_layout()
        if self.layout_version == self.rns.layout_version:
            return False
        self.build_layout()
        self.layout_version = self.rns.layout_version
        return True

    def build_layout(self) -> None:
        """Sizes and constant blocks for the contacts active now: A = [J_F; M_BBl; J_H; J_S] (the
        swing feet beside the hands, left to (11)), the cone rows of the active soles and the
        internal-wrench basis Z relative to the first active contact (docs/rns.md §6)."""
        rns, cfg = self.rns, self.config
        self.na, self.ns, self.contact_feet = rns.na, rns.ns, rns.contact_feet
        self.n_fh = rns.n_fh
        self.feet, self.hands, self.links = rns.feet, rns.hands, rns.links   # stacked tasks
        na, n_links = self.na, len(rns.links.acc_ref)
        self._nF = 6 * na                                          # rows of J_F in A
        self._A = np.zeros((6 * na + 6 + n_links, self.robot.nv))
        self._b = np.zeros(6 * na + 6 + n_links)
        every = rns._all_feet                                     # every foot in contact, in order
        self._cone_rows = self._foot_cone_rows if every else self._foot_cone_rows[self.contact_feet]   # (na, nc, 6)
        self.sole_cone_rows = self._cone_rows
        self._d_full = self._foot_d.ravel() if every else self._foot_d[self.contact_feet].ravel()
        self._d = self._d_full
        self.n_u = 6 * (na - 1)
        self._Z = np.zeros((6 * na, self.n_u))
        for k in range(1, na):
            c = slice(6 * (k - 1), 6 * k)
            self._Z[6 * k:6 * k + 6, c] = np.eye(6)
            self._Z[0:6, c] = -np.eye(6)
        self._ridge = 1e-9 * np.eye(self.n_u)
        self.slack_rows = (np.flatnonzero(self.hands.S > 0.5) if cfg.force_slack   # force-axis rows of f_H
                           else np.array([], dtype=int))
        # the task slack is derived for feet and hands only (no swing end links)
        self._relax = bool(len(self.limited_joints)) and (cfg.force_slack or cfg.momentum_slack) and not self.ns

    def apply_loads(self) -> None:
        """The load bound of each active contact as a row of the foot QP: f_z ≤ load · F_max (sole
        axes, F_max = ``tasks.contact_force_max``), with f_min lowered to it where it is smaller.
        Nothing is added while every active contact is fully loaded."""
        loads = np.array([c.load for c in self.rns.contacts])
        if np.all(loads == 1.0):
            self.sole_cone_rows, self._d = self._cone_rows, self._d_full
            return
        na, nc = self._cone_rows.shape[:2]
        upper = loads * self.force_max
        rows = np.zeros((na, nc + 1, 6))
        rows[:, :nc] = self._cone_rows
        rows[:, nc, 2] = 1.0                                        # f_z ≤ load F_max
        d = np.zeros((na, nc + 1))
        d[:, :nc] = self._d_full.reshape(na, nc)
        normal = self._normal_row[self.contact_feet]
        d[np.arange(na), normal] = np.maximum(d[np.arange(na), normal], -upper)   # −f_z ≤ −min(f_min, load F_max)
        d[:, nc] = upper
        self.sole_cone_rows, self._d = rows, d.ravel()

    # -- 1. redundancy in N(M_BBl) ------------------------------------------------------------------
    def task_map(self, M_BBl) -> np.ndarray:
        """A = [J_F; M_BBl; J_H] (the rows Δv̇_n must not change), written into a reused buffer."""
        A, nF = self._A, self._nF
        A[:nF] = self.feet.J
        A[nF:nF + 6] = M_BBl
        A[nF + 6:] = self.links.J
        return A

    def reference_acceleration(self, state, s) -> np.ndarray:
        """v̇_ref = v̇₀ + Δv̇_c + Δv̇_n = w + M⁻¹Aᵀ (A M⁻¹Aᵀ)⁻¹ (b − A w), w = v̇₀ + a₀ [m/s², rad/s²].

        b = [ẍ_F,ref − J̇_F v; Ḣ_ref − C_B; −J̇_H v] (``consistent``) or A v̇₀ (not: Δv̇_c = 0), so
        v̇_ref − v̇₀ = Δv̇_c + N̄ a₀ as in the module docstring; ``s`` is ``self.rns.solve``'s result.
        """
        c, t, nF = self.config, self.tasks, self._nF
        vdot0 = s.vdot_ref
        w = vdot0 - c.null_kd * state.v                                   # v̇₀ + a₀
        if c.null_kp:
            w[6:] += c.null_kp * t["posture"].error
        A = self.task_map(s.M_BBl)
        if c.consistent:
            b = self._b
            np.subtract(self.feet.acc_ref, self.feet.drift, out=b[:nF])
            np.subtract(s.Hdot_ref, s.C_B, out=b[nF:nF + 6])
            np.negative(self.links.drift, out=b[nF + 6:])
        else:
            b = A @ vdot0
        X = lapack.dpotrs(state.M_cho, A.T, lower=1)[0]                    # M⁻¹Aᵀ (cached factor of M)
        G = A @ X
        rho = c.angular_regularization if c.consistent else 0.0
        ang = slice(nF + 3, nF + 6)                                         # the angular-momentum rows
        if rho:
            G[ang, ang] += rho * np.eye(3)                                  # (G + ρ D_a) λ = b − A w
        rhs = b - A @ w

        def residual(vdot, lam):          # of (G + ρ D_a) λ = b − A w, with v̇ = w + X λ
            res = b - A @ vdot
            if rho:
                res[ang] -= rho * lam[ang]
            return res
        L, info = lapack.dpotrf(G, lower=1, clean=0)
        if info == 0:
            lam = lapack.dpotrs(L, rhs, lower=1)[0]
            vdot = w + X @ lam
            tol = _RESIDUAL_TOL2 * (1.0 + rhs @ rhs)
            res = residual(vdot, lam)
            if res @ res > tol:                      # one step of iterative refinement
                dlam = lapack.dpotrs(L, res, lower=1)[0]
                lam += dlam
                vdot += X @ dlam
                res = residual(vdot, lam)
            if res @ res <= tol:
                return vdot
        self.counts["ns_pinv"] += 1
        G_pinv = np.linalg.pinv(G, rcond=1e-10, hermitian=True)
        lam = G_pinv @ rhs
        vdot = w + X @ lam
        dlam = G_pinv @ residual(vdot, lam)
        return vdot + X @ dlam

    # -- 2. foot force distribution -----------------------------------------------------------------
    def internal_foot_basis(self, state) -> np.ndarray:
        """Z (6na × 6(na−1)): per active contact wrenches [f; m] that sum to zero at the base, each
        contact k ≥ 1 paired with the first active one (module docstring)."""
        Z = self._Z.copy()
        feet = self.contact_feet
        r0 = state.foot_pos[feet[0]]
        for k in range(1, self.na):
            c = 6 * (k - 1)
            Z[3:6, c:c + 3] = -pin.skew(state.foot_pos[feet[k]] - r0)
        return Z

    def contact_rot(self, state):
        """Sole orientations of the active contacts (na, 3, 3)."""
        return state.foot_rot if self.rns._all_feet else state.foot_rot[self.contact_feet]

    def foot_constraints(self, state) -> tuple[np.ndarray, np.ndarray]:
        """Rows (na, nc, 6) on each active contact's world-axes wrench [f; m] and bounds d: C F ≤ d [N]."""
        return rows_to_world(self.sole_cone_rows, self.contact_rot(state)), self._d

    def foot_residual(self, state, F_F) -> np.ndarray:
        """C F − d [N] of foot wrenches F_F (per foot [f; m], world axes), rows in sole axes."""
        w_sole = wrench_to_sole(F_F.reshape(self.na, 6), self.contact_rot(state))[..., None]   # [Rᵀf; Rᵀm]
        return (self.sole_cone_rows @ w_sole).ravel() - self._d

    def foot_qp(self, state, s, residual=None):
        """The QP of the module docstring in u: (H, g, C_u, b) with C_u u ≤ b, and the basis Z.
        ``residual`` = C F_mn − d if already computed (then b = −residual)."""
        nf, nfh, n_u = self.na, self.n_fh, self.n_u
        Z = self.internal_foot_basis(state)
        Zr = Z.reshape(nf, 2, 3, n_u)
        Zf, Zm = Zr[:, 0].reshape(3 * nf, n_u), Zr[:, 1].reshape(3 * nf, n_u)
        B = s.N[:, :3 * nf] @ Zf                                # N D_f (hand rows of D_f are 0)
        w = s.wrenches
        ell = self.config.moment_length
        Zm_l, w_m = (Zm, w[nfh:]) if ell == 1.0 else (Zm / ell, w[nfh:] / ell)   # ½‖m_F(u)‖²/ℓ²: U = ℓ I
        H = B.T @ B + Zm_l.T @ Zm_l + self._ridge                  # tiny ridge: unique, smooth in time
        g = B.T @ w[:nfh] + Zm_l.T @ w_m                          # ≈ 0: u = 0 is the min-norm choice
        Z_sole = columns_to_sole(Z, self.contact_rot(state))      # [Rᵀ; Rᵀ] Z
        Cu = (self.sole_cone_rows @ Z_sole).reshape(-1, n_u)
        if residual is None:
            residual = self.foot_residual(state, s.F_F)
        return H, g, Cu, -residual, Z

    def _qp_solve(self, key: str, H, g, C, b, warm: bool = True):
        """min ½xᵀHx + gᵀx s.t. C x ≤ b, the proxsuite problem ``key`` of the shared warm-start
        wrapper (dense; ``warm = False``: a fresh cold solve). Returns (x or None, iterations)."""
        r = self._qps.solve(key, H, g, None, None, C, None, b, cold=not warm,
                            eps_primal_inf=1e-12 if key == "slack" else None)   # slack: always feasible
        return r.x, r.iterations

    def least_violation(self, H, g, Cu, b):
        """The fallback when no admissible u is found: min ½uᵀHu + gᵀu + w t s.t. C_u u − t ≤ b,
        t ≥ 0 — t is the largest row violation [N], driven to its least value (w = 10³ on the
        problem scaled by 1/max(1, ‖b‖∞)); returns (u or None, iterations)."""
        n, m = H.shape[0], len(b)
        k = 1.0 / max(1.0, float(np.abs(b).max()))
        Ha = np.zeros((n + 1, n + 1))
        Ha[:n, :n] = H
        Ha[n, n] = 1e-6
        ga = np.append(k * g, 1e3)
        Ca = np.zeros((m + 1, n + 1))
        Ca[:m, :n] = Cu
        Ca[:, n] = -1.0
        x, iters = self._qp_solve("slack", Ha, ga, Ca, np.append(k * b, 0.0), warm=False)   # rare: cold
        return (None if x is None else x[:n] / k), iters

    def torque_rows(self, state, s, vdot_ref, Z):
        """Joint torque limits as rows in u: τ(u) = τ₀ + T u with τ₀ the torque (12) of the min-norm
        wrenches and T = −J_F,θᵀ Z (eq. 12 is affine in the foot wrenches). Returns (C_τ, b_τ, τ₀, T)
        with C_τ u ≤ b_τ ⇔ |τ_j(u)| ≤ τ_max,j on every joint with a finite limit [N·m]."""
        tau0 = self.rns.torques(state, vdot_ref, s.F_F, s.f_E, False)
        T = -(self.feet.J[:, 6:].T @ Z)
        j = self.limited_joints
        Tj, lim = T[j], self.tau_max[j]
        return np.vstack([Tj, -Tj]), np.concatenate([lim - tau0[j], lim + tau0[j]]), tau0, T

    def torque_excess(self, tau) -> float:
        """max_j (|τ_j| − τ_max,j) [N·m] over the limited joints; ≤ 0: inside the limits."""
        j = self.limited_joints
        return float(np.max(np.abs(tau[j]) - self.tau_max[j])) if len(j) else 0.0

    def distribute_feet(self, state, s, vdot_ref):
        """Foot wrenches F_F (per foot [f; m]), hand forces f_H, the torque τ of eq. (12) they give with
        ``vdot_ref``, and (status, cone violation, min-norm cone violation, iterations, slack) with
        slack None or ([σ; δ], δḢ*) when the tasks were relaxed (:meth:`relaxed_problem`)."""
        F_mn, f_H = s.F_F, s.f_H
        r_mn = self.foot_residual(state, F_mn)
        v_mn = float(r_mn.max())
        n_c = len(r_mn)
        Z = self.internal_foot_basis(state)
        C_tau, b_tau, tau0, T = self.torque_rows(state, s, vdot_ref, Z)
        worst = max(v_mn, float(-b_tau.min()) if len(b_tau) else -np.inf)
        if worst <= ADMISSIBLE_TOL or not self.config.foot_qp or self.n_u == 0:
            return F_mn, f_H, tau0, (QP_STATUS["min-norm admissible"], v_mn, v_mn, 0, None)
        binding = bool(len(b_tau)) and b_tau.min() < -ADMISSIBLE_TOL
        if binding:
            self.counts["torque_limit_binding"] += 1
        H, g, Cu, b, Z = self.foot_qp(state, s, r_mn)
        Cu, b = np.vstack([Cu, C_tau]), np.concatenate([b, b_tau])
        u, iters = self._qp_solve("main", H, g, Cu, b)
        viol = np.inf if u is None else float((Cu @ u - b).max())      # = max(C F − d, |τ| − τ_max)
        n_u, sigma = self.n_u, None
        if viol > ADMISSIBLE_TOL:                          # infeasible, or the solver stopped short
            self._qps.forget("main")                       # its next solve starts cold
            if self._relax and binding:                    # a torque limit binds: relax the tasks
                H, g, Cu, bb, eff = self.relaxed_problem(state, s, vdot_ref, H, g, Cu)
                b = np.concatenate([b, bb])
                x, more = self._qp_solve("relaxed", H, g, Cu, b)
                iters += more
                viol = np.inf if x is None else float((Cu @ x - b).max())
                if viol > ADMISSIBLE_TOL:
                    self._qps.forget("relaxed")
            if viol > ADMISSIBLE_TOL:
                self.counts["foot_qp_retry"] += 1
                x, more = self.least_violation(H, g, Cu, b)
                iters += more
                if x is None:
                    self.counts["foot_qp_failed"] += 1
                    return F_mn, f_H, tau0, (QP_STATUS["solver failed"], v_mn, v_mn, iters, None)
                viol = float((Cu @ x - b).max())
            u = x[:n_u]
            if len(x) > n_u:
                sigma = x[n_u:]
        F = F_mn + Z @ u
        tau = tau0 + T @ u
        slack = None
        if sigma is not None:                              # x = [u; σ; δ]: apply the task slack
            dF, dfH, dtau, dH = eff
            F, tau, f_H = F + dF @ sigma, tau + dtau @ sigma, f_H + dfH @ sigma
            slack = (sigma, dH @ sigma)
        x = u if sigma is None else np.concatenate([u, sigma])
        v_cone = float((Cu[:n_c] @ x - b[:n_c]).max())
        if viol > ADMISSIBLE_TOL:
            self.counts["foot_qp_infeasible"] += 1
            status = "no admissible distribution"
        elif slack is not None and np.any(slack[0]):
            status = "tasks relaxed"
        else:
            self.counts["foot_qp_solved"] += 1
            status = "redistributed"
        if slack is not None and np.any(slack[0]):
            self.counts["task_slack"] += 1
        return F, f_H, tau, (QP_STATUS[status], v_cone, v_mn, iters, slack)

    # -- eq. (12) with both additions ---------------------------------------------------------------
    def compute(self, state, t: float) -> Command:
        self.sync_layout()
        self.apply_loads()
        s = self.rns.solve(state)                                                   # eqs. (2)-(11)
        vdot_ref = self.reference_acceleration(state, s)                        # (5) + N(M_BBl) terms
        if self.config.angular_regularization and self.config.consistent:     # Ḣ* of the stacked solve
            s = self.rns.end_link_wrenches(state, s, s.M_BBl @ vdot_ref + s.C_B)
        F_F, f_H, tau, (status, viol, viol_mn, iters, slack) = self.distribute_feet(state, s, vdot_ref)  # (12)
        sigma, delta, Hdot, F_imp = 0.0, 0.0, s.Hdot, s.F_imp
        if slack is not None:                                   # the task slack [σ; δ] and its δḢ*
            k_s = len(self.slack_rows)
            sigma = float(np.abs(slack[0][:k_s]).max(initial=0.0))
            delta = float(np.abs(slack[0][k_s:]).max(initial=0.0))
            Hdot, F_imp = Hdot + slack[1], F_imp + slack[1]
        Fr = F_F.reshape(self.na, 6)
        if self.ns:                                             # the swing feet's [f; m] of (11)
            Sw = s.f_E[3 * self.nh:].reshape(self.ns, 6)
            f_FH = np.concatenate([Fr[:, :3].ravel(), f_H, Sw[:, :3].ravel()])
            m_F = np.concatenate([Fr[:, 3:].ravel(), Sw[:, 3:].ravel()])
        else:
            f_FH, m_F = np.concatenate([Fr[:, :3].ravel(), f_H]), Fr[:, 3:].ravel()
        f_I, m_I = self.rns.internal_in_robot_order(s.N @ f_FH, m_F)
        diag = {
            "Hdot_ref": s.Hdot_ref, "Hdot_cmd": Hdot, "F_imp": F_imp, "f_I": f_I,
            "m_I": m_I, "foot_wrench_ref": self.rns.foot_wrenches(F_F), "hand_force_ref": f_H, "switched": 0.0,
            "foot_qp_status": float(status), "foot_violation": viol, "torque_excess": self.torque_excess(tau),
            "foot_violation_minnorm": viol_mn, "foot_qp_iter": float(iters),
            "hand_force_slack": sigma, "momentum_slack": delta,
        }
        for key, n in self.counts.items():             # events of this step (the summary sums them)
            diag[self._count_keys[key]] = float(n - self._counted.get(key, 0))
            self._counted[key] = n
        return Command(tau=tau, diagnostics=diag)
