"""``rns``: the Reaction Null-Space motion/force + momentum-rate balance controller.

Okawa, Muramatsu, Taguchi, Sato, Kanamiya, "Motion/Force Control of Humanoid Robots With the
Reaction Null-Space Method", equations (2)-(13), as read in docs/paper-reading.md.
Read top to bottom against the paper; every method names the equations it implements.

Conventions: Pinocchio coordinates, world-aligned axes. H = [p; l_b] is the momentum about the
base origin. Contact forces f are forces **on the robot** (eq. 1, +Jᵀf); the tasks speak of the
force the hand applies to the environment: :meth:`hand_force_targets` reads the task's force on the robot.
End links are ordered [right foot, left foot, right hand, left hand] (robot description order).

Eq. (5) beyond the paper (docs/rns.md): with ``momentum_metric = "inertia"`` the momentum-rate
solution is the least-kinetic-energy one, v̇ = M⁻¹M_BBlᵀ (M_BBl M⁻¹ M_BBlᵀ)⁻¹ (Ḣ_ref − C_B), and
``angular_regularization`` ρ > 0 [kg·m²] makes the angular rows soft:

    v̇ = W⁻¹M_BBlᵀ λ,   (M_BBl W⁻¹ M_BBlᵀ + ρ D_a) λ = Ḣ_ref − C_B,   D_a = diag(0₃, I₃)

(W = I or M), the minimiser of ½‖v̇‖²_W + ‖l̇_b − l̇_b,ref‖²/(2ρ) s.t. the linear rows. The
momentum rate it commands, Ḣ* = M_BBl v̇ + C_B = Ḣ_ref − ρ D_a λ (linear rows exact), replaces
Ḣ_ref in F_imp of (10), so eqs. (4), (10)-(12) stay mutually exact. ρ = 0 and W = I is the paper.

Numerics (per step, ≈ 30 BLAS/LAPACK calls on 6- to 26-wide arrays, so call overhead dominates):
the small systems are solved by numpy's own LAPACK gufuncs without numpy.linalg's wrapper
(:mod:`wbc.linalg`), products of contiguous arrays use ``ndarray.dot`` (the BLAS call of ``@``),
the shared cross terms are formed once (:meth:`base_offset`), P_FHf and W are written into
buffers and views built in ``reset``, the 0/1 products (P⁺P_Fm, the foot wrench order) are
copies, and the matrices of (10)-(11) that depend on the state alone are kept in :meth:`solve`'s
result for later calls at the same state. Every operation is the one of the literal formula, so
the results are the same bits (tests/test_rns.py); ``tests/test_rns.py::test_bench_rns_compute``
times a step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wbc import linalg
from wbc.controller import Command, choice, log, setting, start_reset

METRICS = ("euclidean", "inertia")     # eq. (5): M_BBl⁺ (the paper) | least kinetic energy


@dataclass(frozen=True)
class RNSConfig:
    """Controller settings (``[controllers.rns]`` in a scenario). Task gains live in the tasks:
    K_pv, K_dv in ``tasks.com``, K_dω in ``tasks.momentum``; hand PD, K_Hf and the force-axis damping in ``tasks.hands``."""

    k_d: float = setting(0.05, min=0.0, tune=log(0.005, 0.5))  # K_d = k_d I₂₀ of eq. (13) [N·m·s/rad]
    use_switch: bool = setting(True)     # apply eq. (13) from the scenario's switch time on
    exact_base_moment: bool = setting(True)  # F_imp includes −[0; ṙ_bc × p] (moving base point, docs/paper-reading.md)
    momentum_metric: str = setting("euclidean", choices=METRICS, tune=choice(*METRICS))  # eq. (5): M_BBl⁺ (paper) | M⁻¹ metric
    angular_regularization: float = setting(0.0, min=0.0)  # ρ [kg·m²]: soft angular rows of eq. (5); 0 = the paper


skew = pin.skew   # v× as a 3×3 matrix (far cheaper than np.cross per call)


@dataclass(frozen=True)
class MomentumSolution:
    """Eqs. (2)-(3), (5), (8)-(9) at one state: M_BBl (6×nv), C_B (6), Ḣ_ref (6), v̇_ref of (5)
    (nv), r_bc and ṙ_bc (3, base → CoM), ``offset`` (:meth:`RNSController.base_offset`) and
    ``geometry``: the state-only matrices (P_FHf, P⁺, N, W, M_H) of (10)-(11) once computed
    (:meth:`RNSController.end_link_wrenches` reuses them for this state) [SI units]."""

    M_BBl: np.ndarray
    C_B: np.ndarray
    Hdot_ref: np.ndarray
    vdot_ref: np.ndarray
    r_bc: np.ndarray
    rd_bc: np.ndarray
    offset: tuple
    geometry: tuple | None = None


@dataclass(frozen=True)
class RNSSolution(MomentumSolution):
    """:class:`MomentumSolution` and eqs. (4), (10)-(11) for the commanded momentum rate Ḣ*
    (``Hdot``): F_imp (6), P_FHf (6×3(nf+nh)), N, the internal forces, the end-link wrenches
    [f_FH; m_F] on the robot, per-foot F_F ([f; m], the order of the J_F rows) and f_H."""

    Hdot: np.ndarray | None = None
    F_imp: np.ndarray | None = None
    P_FHf: np.ndarray | None = None
    N: np.ndarray | None = None
    internal: np.ndarray | None = None
    wrenches: np.ndarray | None = None
    F_F: np.ndarray | None = None
    f_H: np.ndarray | None = None


class RNSController:
    name = "rns"
    version = "1"
    config_class = RNSConfig
    # wbc tune: its own task gains ([controllers.rns.tasks], docs/tuning.md)
    tune_tasks = {"com.kp": log(20.0, 500.0), "com.kd": log(5.0, 80.0), "momentum.k_angular": log(1.0, 50.0),
                  "hands.*.kp": log(100.0, 2000.0), "hands.*.kd": log(10.0, 150.0), "hands.*.kf": log(0.2, 5.0)}

    def reset(self, context, tasks, config) -> None:
        start_reset(self, context, tasks, config)
        robot = context.robot
        self.hands, self.feet = tasks.stacked("hand"), tasks.stacked("contact")
        self.momentum = tasks["momentum"]                # ḣ_ref of eqs. (8)-(9) about the CoM
        self.nh, self.nf = len(robot.hand_names), len(robot.foot_names)
        n_f = 3 * (self.nf + self.nh)                    # rows of f_FH (12 for HOAP-2)
        self.n_fh = n_f
        self.hand_rows = slice(3 * self.nf, n_f)          # [·]_H: the hand rows of f_FH
        # P_Fm = [[0, 0], [I, I]] (6 × 3nf): foot moments act on the base unchanged.
        self.P_Fm = np.zeros((6, 3 * self.nf))
        for i in range(self.nf):
            self.P_Fm[3:, 3 * i:3 * i + 3] = np.eye(3)
        self.U = np.eye(3 * self.nf)                     # U = I (free internal moments), docs/paper-reading.md
        self.K_d = self.config.k_d * np.eye(robot.nj)
        self._init_templates()
        self.weight = robot.mass * context.gravity       # m g (force of gravity) [N]
        self._minus_G_B = np.concatenate([self.weight, np.zeros(3)])   # −G_B = [m g; r_bc × m g]

    def _init_templates(self) -> None:
        """Constant parts of P_FHf and W, index maps that write the skew blocks in one go, and the
        buffers and index maps of the per-step kernels (built once here, reused every step)."""
        n_links = self.nf + self.nh
        self._r = np.empty((n_links, 3))                 # end-link positions relative to the base
        self._r_flat = self._r.reshape(-1)
        self._eye_fh = np.eye(self.n_fh)
        # [f_FH; m_F] → per foot [f; m] (the order of the J_F rows)
        self._F_index = np.array([[3 * i + j for j in range(3)] + [self.n_fh + 3 * i + j for j in range(3)]
                                  for i in range(self.nf)]).ravel()
        self._P_template = np.zeros((6, self.n_fh))
        rows, cols, src, sign = [], [], [], []
        for k in range(n_links):
            self._P_template[0:3, 3 * k:3 * k + 3] = np.eye(3)
            # skew(r) = [[0, -z, y], [z, 0, -x], [-y, x, 0]]
            for (i, j, comp, sg) in ((0, 1, 2, -1), (0, 2, 1, 1), (1, 0, 2, 1), (1, 2, 0, -1),
                                     (2, 0, 1, -1), (2, 1, 0, 1)):
                rows.append(3 + i)
                cols.append(3 * k + j)
                src.append(3 * k + comp)
                sign.append(sg)
        self._skew_rows, self._skew_cols = np.array(rows), np.array(cols)
        self._skew_flat = self._skew_rows * self.n_fh + self._skew_cols     # flat indices into P_FHf
        self._skew_src, self._skew_sign = np.array(src), np.array(sign, dtype=float)
        n_m = 3 * self.nf
        self._W = np.zeros((self.n_fh + n_m, self.n_fh + n_m))
        self._W[self.n_fh:, self.n_fh:] = self.U
        # views of W written each step: N, and −P⁺P_Fm as (n_fh, nf, 3) (one block per foot)
        self._W_N = self._W[:self.n_fh, :self.n_fh]
        self._W_m = self._W[:self.n_fh, self.n_fh:].reshape(self.n_fh, self.nf, 3)
        assert np.shares_memory(self._W_m, self._W)      # a view, not a copy
        self.diagnostics_layout = {"Hdot_ref": 6, "Hdot_cmd": 6, "F_imp": 6, "f_I": self.n_fh, "m_I": n_m,
                                   "foot_wrench_ref": 6 * self.nf, "hand_force_ref": 3 * self.nh, "switched": 0}

    # -- (2)-(3): momentum about the base --------------------------------------------------------
    @staticmethod
    def base_offset(state):
        """(r_bc, ṙ_bc, [r_bc×], ṙ_bc × p): the CoM relative to the base origin, its rate (world
        axes) and the two cross terms that eqs. (3), (9) and (10) share [m, m/s, N·s]."""
        r_bc = state.com - state.p_base
        v_base_world = state.R_base.dot(state.v[0:3])
        rd_bc = state.com_vel - v_base_world
        return r_bc, rd_bc, skew(r_bc), skew(rd_bc).dot(state.h_G[:3])

    def momentum_map(self, state):
        """M_BBl = X A_G and C_B = X Ȧ_G v + [0; ṙ_bc × p] (eqs. 2-3, exact via ccrba/dccrba).

        X = [[I, 0], [r_bc×, I]] moves the centroidal momentum to the base origin (eq. 7).
        Returns (M_BBl 6×nv, C_B 6, H 6, r_bc, ṙ_bc).
        """
        offset = self.base_offset(state)
        M_BBl, C_B = self._momentum_map(state, offset)
        H = state.h_G.copy()
        H[3:] += offset[2].dot(state.h_G[:3])
        return M_BBl, C_B, H, offset[0], offset[1]

    @staticmethod
    def _momentum_map(state, offset):
        """(M_BBl, C_B) of :meth:`momentum_map` from :meth:`base_offset`."""
        S, rd_x_p = offset[2], offset[3]
        M_BBl = state.A_G.copy()
        M_BBl[3:] += S.dot(state.A_G[:3])
        C_B = state.dA_G.dot(state.v)                      # Ȧ_G v, then moved to the base origin
        C_B[3:] += S.dot(C_B[:3]) + rd_x_p
        return M_BBl, C_B

    # -- (8)-(9): reference momentum rate about the base ---------------------------------------
    def momentum_rate_ref(self, state, r_bc, rd_bc, offset=None):
        """Ḣ_ref = [ṗ_ref; l̇_c,ref + ṙ_bc × p + r_bc × ṗ_ref] (eqs. 8-9, p = m ṙ_c, ṗ_ref = m r̈_c,ref).
        ``offset``: :meth:`base_offset` if already computed (then r_bc, ṙ_bc are not read)."""
        S, rd_x_p = (skew(r_bc), skew(rd_bc).dot(state.h_G[:3])) if offset is None else offset[2:]
        hdot_G = self.momentum.acc_ref                    # [ṗ_ref; l̇_c,ref] about the CoM (eq. 8, 9)
        Hdot = hdot_G.copy()
        Hdot[3:] += rd_x_p + S.dot(hdot_G[:3])
        return Hdot

    # -- (5): reference accelerations ------------------------------------------------------------
    def acceleration_map(self, state, M_BBl):
        """(X, G) of eq. (5): v̇ = X G⁻¹ (Ḣ_ref − C_B), X = W⁻¹M_BBlᵀ, G = M_BBl X + ρ D_a."""
        c = self.config
        X = state.solve_M(M_BBl.T) if c.momentum_metric == "inertia" else M_BBl.T
        G = M_BBl.dot(X)
        if c.angular_regularization:
            G[3:, 3:] += c.angular_regularization * np.eye(3)
        return X, G

    def accelerations(self, state, M_BBl, Hdot_ref, C_B):
        """(v̇_ref, Ḣ*) of eq. (5): v̇ = W⁻¹M_BBlᵀ (M_BBl W⁻¹M_BBlᵀ + ρ D_a)⁻¹ (Ḣ_ref − C_B) and the
        momentum rate it realises, Ḣ* = M_BBl v̇ + C_B [N, N·m] (module docstring). W = I, ρ = 0:
        [V̇_B; θ̈]_ref = M_BBl⁺ (Ḣ_ref − C_B), Moore-Penrose by the normal equations, Ḣ* = Ḣ_ref."""
        X, G = self.acceleration_map(state, M_BBl)
        rho = self.config.angular_regularization
        lam = linalg.solve(G, Hdot_ref - C_B)
        Hdot = Hdot_ref.copy()
        if rho:
            Hdot[3:] -= rho * lam[3:]
        return X.dot(lam), Hdot

    # -- (10): end-link force decomposition ------------------------------------------------------
    def pose_matrices(self, state):
        """P_FHf = [P_Ff P_Hf] (6 × 12): [[I ...], [r× ...]] with r from the base to each end link."""
        r, nf = self._r, self.nf
        np.subtract(state.foot_pos, state.p_base, out=r[:nf])
        np.subtract(state.hand_pos, state.p_base, out=r[nf:])
        P = self._P_template.copy()
        P.reshape(-1)[self._skew_flat] = self._skew_sign * self._r_flat[self._skew_src]
        return P

    def decomposition(self, P_FHf):
        """The matrices of eq. (10): P⁺ = P_FHfᵀ (P_FHf P_FHfᵀ)⁻¹ and the internal-force map
        W = [[N, −P⁺P_Fm], [0, U]] whose columns span N([P_FHf P_Fm]).

        N = I − P⁺P_FHf = E Eᵀ stands in for E: the min-norm solution of (11) and the wrenches
        it gives are identical (‖Eᵀf‖ = ‖f‖ on range(E)), and N needs no SVD. ``f_I`` is then
        reported in force coordinates (12) — the internal forces themselves, E f_I of the paper.
        """
        P_pinv = linalg.solve(P_FHf.dot(P_FHf.T), P_FHf).T
        N = np.subtract(self._eye_fh, P_pinv.dot(P_FHf))
        self._W_N[...] = N
        # P⁺P_Fm: P_Fm is 0/1, so each foot's block is P⁺'s moment columns, exactly
        np.negative(P_pinv[:, None, 3:6], out=self._W_m)
        return P_pinv, N, self._W.copy()

    # -- (11): hand hybrid motion/force through the internal forces ------------------------------
    def hand_inertia(self, state):
        """M_H = (J_H M_l⁻¹ J_Hᵀ)⁻¹ with J_H the joint part of both hands' linear Jacobians (eq. 11)."""
        J_H = self.hands.J[:, 6:]
        Lambda_inv = J_H @ state.solve_Ml(J_H.T)
        return linalg.inv(Lambda_inv)

    def hand_force_targets(self, state, M_H):
        """Force on the robot at each hand row: S_H f_robot − S_H⊥ M_H v̇_ref + S_H M_H D v_H.

        f_robot = −f_ref is the task's force on the robot (eq. (1) takes forces on the robot; the
        scenario's f_ref is the push on the environment). The sign of the motion part is fixed by
        the test that a commanded hand acceleration is realised in MuJoCo (tests/test_rns.py). D
        (force-axis damping, 1/s) is our addition; D = 0 gives the paper's literal law.
        """
        h = self.hands
        S = h.S
        target = S * h.force_on_robot_ref
        target -= h.S_perp * (M_H @ h.acc_ref)
        target += S * (M_H @ (h.force_damping * h.velocity))
        return target

    def internal_forces(self, W, f_base, hand_target):
        """[f_I; m_I]_ref = [E −P⁺P_Fm]_H⁺ (target − [P⁺ F_imp]_H) (eq. 11), min-norm."""
        A = W[self.hand_rows]
        rhs = hand_target - f_base[self.hand_rows]
        return A.T.dot(linalg.solve(A.dot(A.T), rhs))

    # -- (12)-(13): joint torques ------------------------------------------------------------------
    def torques(self, state, vdot_ref, F_F, f_H, switched):
        """τ = M_Blᵀ V̇_B + M_l θ̈ + c_l + g_l − J_Fᵀ F_F − J_Hᵀ f_H (eq. 12);
        after the switch τ = c_l + g_l − J_Fᵀ F_F − J_Hᵀ f_H − K_d θ̇ (eq. 13)."""
        tau = state.nle[6:] - self.feet.J[:, 6:].T @ F_F - self.hands.J[:, 6:].T @ f_H
        if switched:
            return tau - self.K_d @ state.dtheta
        return tau + state.M[6:].dot(vdot_ref)

    def solve(self, state) -> RNSSolution:
        """Eqs. (2)-(11) at one state: the reference accelerations and end-link wrenches, with the
        intermediate quantities a derived controller reuses (``rns-ns``); Ḣ* = Ḣ_ref unless
        regularised."""
        offset = self.base_offset(state)
        M_BBl, C_B = self._momentum_map(state, offset)                              # (2)-(3)
        Hdot_ref = self.momentum_rate_ref(state, None, None, offset)                # (8)-(9)
        vdot_ref, Hdot = self.accelerations(state, M_BBl, Hdot_ref, C_B)            # (5)
        m = MomentumSolution(M_BBl=M_BBl, C_B=C_B, Hdot_ref=Hdot_ref, vdot_ref=vdot_ref, r_bc=offset[0],
                             rd_bc=offset[1], offset=offset)
        return self.end_link_wrenches(state, m, Hdot)

    def end_link_wrenches(self, state, s: MomentumSolution, Hdot) -> RNSSolution:
        """Eqs. (4), (10)-(11) for the commanded momentum rate Ḣ* = ``Hdot``: F_imp = Ḣ* + G_B (plus
        the exactness term), the min-norm internal forces and the wrenches, with ``s``'s momentum part.

        ``s`` is a solution at this ``state``: the matrices that depend on the state alone (P_FHf,
        P⁺, N, W, M_H) are kept in the result (``geometry``) and reused when it is called again
        with it or a ``dataclasses.replace`` of it (``rns-ns``: Ḣ* of its stacked solve, the task
        slack)."""
        nf, (_, _, S, rd_x_p) = self.nf, s.offset
        minus_G_B = self._minus_G_B                                                  # (4): −G_B
        np.dot(S, self.weight, out=minus_G_B[3:])
        F_imp = Hdot - minus_G_B
        if self.config.exact_base_moment:
            F_imp[3:] -= rd_x_p
        geometry = s.geometry
        if geometry is None:
            P_FHf = self.pose_matrices(state)                                        # (10)
            geometry = (P_FHf, *self.decomposition(P_FHf), self.hand_inertia(state))  # (10), (11)
        P_FHf, P_pinv, N, W, M_H = geometry
        f_base = np.zeros(self.n_fh + 3 * nf)
        np.dot(P_pinv, F_imp, out=f_base[:self.n_fh])
        hand_target = self.hand_force_targets(state, M_H)
        internal = self.internal_forces(W, f_base, hand_target)
        wrenches = f_base + W.dot(internal)             # [f_FH; m_F] on the robot
        F_F = wrenches[self._F_index]                 # per foot [f; m], the order of J_F rows
        return RNSSolution(M_BBl=s.M_BBl, C_B=s.C_B, Hdot_ref=s.Hdot_ref, vdot_ref=s.vdot_ref, r_bc=s.r_bc,
                           rd_bc=s.rd_bc, offset=s.offset, geometry=geometry, Hdot=Hdot, F_imp=F_imp,
                           P_FHf=P_FHf, N=N, internal=internal, wrenches=wrenches, F_F=F_F,
                           f_H=wrenches[self.hand_rows])

    def compute(self, state, t: float) -> Command:
        s = self.solve(state)
        switched = self.config.use_switch and self.tasks.switched
        tau = self.torques(state, s.vdot_ref, s.F_F, s.f_H, switched)                # (12)/(13)
        internal = s.internal
        return Command(tau=tau, diagnostics={
            "Hdot_ref": s.Hdot_ref, "Hdot_cmd": s.Hdot, "F_imp": s.F_imp, "f_I": s.N.dot(internal[:self.n_fh]),
            "m_I": internal[self.n_fh:], "foot_wrench_ref": s.F_F, "hand_force_ref": s.f_H,
            "switched": float(switched),
        })
