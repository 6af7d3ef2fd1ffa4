"""``rns``: the Reaction Null-Space motion/force + momentum-rate balance controller.

Okawa, Muramatsu, Taguchi, Sato, Kanamiya, "Motion/Force Control of Humanoid Robots With the
Reaction Null-Space Method", equations (2)-(13), as read in docs/paper-reading.md.
Read top to bottom against the paper; every method names the equations it implements.

Conventions: Pinocchio coordinates, world-aligned axes. H = [p; l_b] is the momentum about the
base origin. Contact forces f are forces **on the robot** (eq. 1, +Jᵀf); the tasks speak of the
force the hand applies to the environment: :meth:`hand_force_targets` reads the task's force on the robot.
End links are ordered [right foot, left foot, right hand, left hand] (robot description order)
when both feet are in contact; on a changing contact set the layout of (10)-(11) is [active
contacts, hands, swing feet] and is rebuilt whenever ``tasks.structure_version`` changes
(:meth:`RNSController.build_layout`, docs/rns.md §6).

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
    load_weighting: bool = setting(True)  # min-norm of (10)-(11) weighted by 1/load of each contact (load transfer)
    inertia_damping: float = setting(0.0, min=0.0)  # μ [1/kg]: M_H = (J_H M_l⁻¹ J_Hᵀ + μ I)⁻¹ of (11); 0 = the paper
    moment_length: float = setting(1.0, gt=0.0)  # ℓ [m]: U = ℓ I in (10), a moment m costs as a force m/ℓ; 1: U = I


skew = pin.skew   # v× as a 3×3 matrix (far cheaper than np.cross per call)


def active_set(tasks) -> tuple[tuple, tuple]:
    """(the active contact tasks, the swing tasks) of the task set now, in foot order."""
    return tuple(tasks.active_contacts), tasks.of_kind("swing")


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
    f_E: np.ndarray | None = None        # hands then swing feet: the rows eq. (11) sets (= f_H in stance)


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
        self.momentum = tasks["momentum"]                # ḣ_ref of eqs. (8)-(9) about the CoM
        self.nh, self.nf = len(robot.hand_names), len(robot.foot_names)
        self.K_d = self.config.k_d * np.eye(robot.nj)
        self.weight = robot.mass * context.gravity       # m g (force of gravity) [N]
        self._minus_G_B = np.concatenate([self.weight, np.zeros(3)])   # −G_B = [m g; r_bc × m g]
        self.layout_version = None
        self.sync_layout()
        n_f = 3 * (self.nf + self.nh)                    # every foot is a contact or a swing end link
        self.diagnostics_layout = {"Hdot_ref": 6, "Hdot_cmd": 6, "F_imp": 6, "f_I": n_f, "m_I": 3 * self.nf,
                                   "foot_wrench_ref": 6 * self.nf, "hand_force_ref": 3 * self.nh, "switched": 0}

    # -- the end links of (10)-(11) on the contact set of now ------------------------------------
    def sync_layout(self) -> bool:
        """Rebuild the layout of (10)-(11) when the task set's contact structure changed since it
        was built (``tasks.structure_version``); True if it was rebuilt."""
        version = self.tasks.structure_version
        if version == self.layout_version:
            return False
        self.build_layout()
        self.layout_version = version
        return True

    def build_layout(self) -> None:
        """End links of (10)-(11) for the contacts active now (docs/rns.md §6): point forces at
        [active contacts, hands, swing feet] and moments at [active contacts, swing feet].
        The active contacts carry the floor's wrench; the hands and the swing feet are the
        motion/force end links of (11) (a swing foot: six motion axes, S = 0), whose rows
        (``target_rows``) eq. (11) sets. One contact: the internal-force subspace of the feet is
        empty and (11) determines every wrench; two: the 6-D internal wrench between them is left
        to the min-norm choice, as in the paper."""
        tasks = self.tasks
        contacts, swings = active_set(tasks)
        self.contacts, self.swings = contacts, swings
        self.na, self.ns = len(contacts), len(swings)
        self.contact_feet = np.array([c.index for c in contacts], dtype=int)   # robot foot indices
        self.swing_feet = np.array([s.index for s in swings], dtype=int)      # robot foot indices
        self._all_feet = self.na == self.nf and bool(np.all(self.contact_feet == np.arange(self.nf)))
        self.feet = tasks.stacked(contacts)
        self.hands = tasks.stacked("hand")
        self.links = tasks.stacked(tasks.of_kind("hand") + swings) if swings else self.hands
        self._links_S_perp = (self.hands.S_perp if not swings
                              else np.concatenate([self.hands.S_perp, np.ones(6 * self.ns)]))
        na, nh, ns = self.na, self.nh, self.ns
        self.n_points, self.n_moments = na + nh + ns, na + ns
        n_f = 3 * self.n_points
        self.n_fh = n_f                                  # rows of f_FH (12 for HOAP-2)
        self.hand_rows = slice(3 * na, 3 * (na + nh))    # [·]_H: the hand rows of f_FH
        if ns:                                           # (11)'s rows: hands, then per swing foot [f; m]
            swing_rows = [np.r_[3 * (na + nh + k):3 * (na + nh + k + 1), n_f + 3 * (na + k):n_f + 3 * (na + k + 1)]
                          for k in range(ns)]
            self.target_rows = np.concatenate([np.arange(3 * na, 3 * (na + nh)), *swing_rows])
        else:
            self.target_rows = self.hand_rows
        # P_Fm = [[0, …], [I, …]] (6 × 3 n_m): moments act on the base unchanged.
        self.P_Fm = np.zeros((6, 3 * self.n_moments))
        for i in range(self.n_moments):
            self.P_Fm[3:, 3 * i:3 * i + 3] = np.eye(3)
        ell = self.config.moment_length                  # U = ℓ I (ℓ = 1: U = I, docs/paper-reading.md)
        self.U = np.eye(3 * self.n_moments) if ell == 1.0 else ell * np.eye(3 * self.n_moments)
        self._init_templates()

    def _init_templates(self) -> None:
        """Constant parts of P_FHf and W, index maps that write the skew blocks in one go, and the
        buffers and index maps of the per-step kernels (built once here, reused every step)."""
        n_links, na = self.n_points, self.na
        self._r = np.empty((n_links, 3))                 # end-link positions relative to the base
        self._r_flat = self._r.reshape(-1)
        self._eye_fh = np.eye(self.n_fh)
        # [f_FH; m_F] → per active contact [f; m] (the order of the J_F rows)
        self._F_index = np.array([[3 * i + j for j in range(3)] + [self.n_fh + 3 * i + j for j in range(3)]
                                  for i in range(na)], dtype=int).ravel()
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
        n_m = 3 * self.n_moments
        self._W = np.zeros((self.n_fh + n_m, self.n_fh + n_m))
        self._W[self.n_fh:, self.n_fh:] = self.U
        # views of W written each step: N, and −P⁺P_Fm as (n_fh, n_m, 3) (one block per moment)
        self._W_N = self._W[:self.n_fh, :self.n_fh]
        self._W_m = self._W[:self.n_fh, self.n_fh:].reshape(self.n_fh, self.n_moments, 3)
        assert np.shares_memory(self._W_m, self._W)      # a view, not a copy
        # the layout's end links → the robot's order: f_I as [feet; hands], m_I and wrenches per foot
        feet_in_layout = np.concatenate([self.contact_feet, self.swing_feet]).astype(int)
        pts = np.concatenate([feet_in_layout[:na], self.nf + np.arange(self.nh), feet_in_layout[na:]])
        self._f_order = np.argsort(pts, kind="stable")             # f_FH rows by robot end link
        self._m_order = np.argsort(feet_in_layout, kind="stable")  # moment blocks by robot foot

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
        """P_FHf = [P_Ff P_Hf P_Sf] (6 × 3 n_points): [[I ...], [r× ...]] with r from the base to
        each end link of the layout (active contacts, hands, swing feet)."""
        r, na = self._r, self.na
        if self._all_feet:
            np.subtract(state.foot_pos, state.p_base, out=r[:na])
        else:
            np.subtract(state.foot_pos[self.contact_feet], state.p_base, out=r[:na])
        np.subtract(state.hand_pos, state.p_base, out=r[na:na + self.nh])
        if self.ns:
            np.subtract(state.foot_pos[self.swing_feet], state.p_base, out=r[na + self.nh:])
        P = self._P_template.copy()
        P.reshape(-1)[self._skew_flat] = self._skew_sign * self._r_flat[self._skew_src]
        return P

    def load_scale(self):
        """(s_f, s_m): √load of each active contact on its force and moment columns (1 on the hands
        and swing feet), or None when every active contact is fully loaded (docs/rns.md §6)."""
        if not self.config.load_weighting:
            return None
        loads = [c.load for c in self.contacts]
        if all(x == 1.0 for x in loads):
            return None
        root = np.sqrt(np.clip(loads, 0.0, 1.0))
        s_f = np.ones(self.n_fh)
        s_f[:3 * self.na] = np.repeat(root, 3)
        s_m = np.ones(self.n_moments)
        s_m[:self.na] = root
        return s_f, s_m

    def decomposition(self, P_FHf, moment_scale=None):
        """The matrices of eq. (10): P⁺ = P_FHfᵀ (P_FHf P_FHfᵀ)⁻¹ and the internal-force map
        W = [[N, −P⁺P_Fm], [0, U]] whose columns span N([P_FHf P_Fm]).

        N = I − P⁺P_FHf = E Eᵀ stands in for E: the min-norm solution of (11) and the wrenches
        it gives are identical (‖Eᵀf‖ = ‖f‖ on range(E)), and N needs no SVD. ``f_I`` is then
        reported in force coordinates (12) — the internal forces themselves, E f_I of the paper.
        With ``moment_length`` ℓ, U = ℓ I: the internal moments are m_I = m/ℓ and the min-norm of
        (11) weighs a moment as a force of m/ℓ (docs/rns.md §6). ``moment_scale`` (one per moment block): P_Fm's blocks scaled, for the load-weighted
        coordinates of :meth:`load_scale` (P_FHf then is already column-scaled).
        """
        P_pinv = linalg.solve(P_FHf.dot(P_FHf.T), P_FHf).T
        N = np.subtract(self._eye_fh, P_pinv.dot(P_FHf))
        self._W_N[...] = N
        # P⁺P_Fm: P_Fm is 0/1, so each foot's block is P⁺'s moment columns, exactly
        np.negative(P_pinv[:, None, 3:6], out=self._W_m)
        if moment_scale is not None:
            self._W_m *= moment_scale[None, :, None]
        if self.config.moment_length != 1.0:             # −P⁺P_Fm U with U = ℓ I
            self._W_m *= self.config.moment_length
        return P_pinv, N, self._W.copy()

    # -- (11): hand hybrid motion/force through the internal forces ------------------------------
    def hand_inertia(self, state):
        """M_H = (J_H M_l⁻¹ J_Hᵀ)⁻¹ with J_H the joint part of both hands' linear Jacobians (eq. 11);
        with feet in swing, J_H is [J_H; J_S] (their 6-D Jacobians) and M_H their joint-space
        inertia, coupled as the two hands' are."""
        J_H = self.links.J[:, 6:]
        Lambda_inv = J_H @ state.solve_Ml(J_H.T)
        if self.config.inertia_damping:
            Lambda_inv += self.config.inertia_damping * np.eye(len(Lambda_inv))
        return linalg.inv(Lambda_inv)

    def hand_force_targets(self, state, M_H):
        """Force on the robot at each hand row: S_H f_robot − S_H⊥ M_H v̇_ref + S_H M_H D v_H.

        f_robot = −f_ref is the task's force on the robot (eq. (1) takes forces on the robot; the
        scenario's f_ref is the push on the environment). The sign of the motion part is fixed by
        the test that a commanded hand acceleration is realised in MuJoCo (tests/test_rns.py). D
        (force-axis damping, 1/s) is our addition; D = 0 gives the paper's literal law. A swing
        foot's six rows follow (S = 0, S⊥ = 1): −M_H v̇_ref with its [linear; angular] v̇_ref.
        """
        h = self.links
        S = h.S
        target = S * h.force_on_robot_ref
        target -= self._links_S_perp * (M_H @ h.acc_ref)
        target += S * (M_H @ (h.force_damping * h.velocity))
        return target

    def internal_forces(self, W, f_base, hand_target):
        """[f_I; m_I]_ref = [E −P⁺P_Fm]_H⁺ (target − [P⁺ F_imp]_H) (eq. 11), min-norm; [·]_H are
        the rows of the hands and swing feet (``target_rows``)."""
        A = W[self.target_rows]
        rhs = hand_target - f_base[self.target_rows]
        return A.T.dot(linalg.solve(A.dot(A.T), rhs))

    # -- (12)-(13): joint torques ------------------------------------------------------------------
    def torques(self, state, vdot_ref, F_F, f_H, switched):
        """τ = M_Blᵀ V̇_B + M_l θ̈ + c_l + g_l − J_Fᵀ F_F − J_Hᵀ f_H (eq. 12);
        after the switch τ = c_l + g_l − J_Fᵀ F_F − J_Hᵀ f_H − K_d θ̇ (eq. 13). J_F: the active
        contacts; with feet in swing, f_H holds the hands' then the swing feet's wrenches (rows of
        ``links``, :attr:`RNSSolution.f_E`)."""
        tau = state.nle[6:] - self.feet.J[:, 6:].T @ F_F - self.links.J[:, 6:].T @ f_H
        if switched:
            return tau - self.K_d @ state.dtheta
        return tau + state.M[6:].dot(vdot_ref)

    def foot_wrenches(self, F_F):
        """Per robot foot [f; m] (6 nf, world axes, on the robot) from the active contacts'
        ``F_F``: 0 for a foot in swing."""
        if self._all_feet:
            return F_F
        out = np.zeros((self.nf, 6))
        out[self.contact_feet] = F_F.reshape(-1, 6)
        return out.ravel()

    def internal_in_robot_order(self, f_I, m_I):
        """(f_I by robot end link [feet; hands], m_I by robot foot) from the layout's order."""
        if self._all_feet:
            return f_I, m_I
        return f_I.reshape(-1, 3)[self._f_order].ravel(), m_I.reshape(-1, 3)[self._m_order].ravel()

    def solve(self, state) -> RNSSolution:
        """Eqs. (2)-(11) at one state: the reference accelerations and end-link wrenches, with the
        intermediate quantities a derived controller reuses (``rns-ns``); Ḣ* = Ḣ_ref unless
        regularised. The layout follows the contact set first (:meth:`sync_layout`)."""
        self.sync_layout()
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
        (_, _, S, rd_x_p), scale = s.offset, self.load_scale()
        minus_G_B = self._minus_G_B                                                  # (4): −G_B
        np.dot(S, self.weight, out=minus_G_B[3:])
        F_imp = Hdot - minus_G_B
        if self.config.exact_base_moment:
            F_imp[3:] -= rd_x_p
        geometry = s.geometry
        if geometry is None:
            P_FHf = self.pose_matrices(state)                                        # (10)
            P_w = P_FHf if scale is None else P_FHf * scale[0]                       # load-weighted columns
            geometry = (P_FHf, *self.decomposition(P_w, None if scale is None else scale[1]),
                        self.hand_inertia(state))                                    # (10), (11)
        P_FHf, P_pinv, N, W, M_H = geometry
        f_base = np.zeros(self.n_fh + 3 * self.n_moments)
        np.dot(P_pinv, F_imp, out=f_base[:self.n_fh])
        hand_target = self.hand_force_targets(state, M_H)
        internal = self.internal_forces(W, f_base, hand_target)
        wrenches = f_base + W.dot(internal)             # [f_FH; m_F] on the robot
        if scale is not None:                           # back from the load-weighted coordinates
            wrenches[:self.n_fh] *= scale[0]
            wrenches[self.n_fh:] *= np.repeat(scale[1], 3)
        F_F = wrenches[self._F_index]                 # per active contact [f; m], the order of J_F rows
        f_E = wrenches[self.target_rows]
        return RNSSolution(M_BBl=s.M_BBl, C_B=s.C_B, Hdot_ref=s.Hdot_ref, vdot_ref=s.vdot_ref, r_bc=s.r_bc,
                           rd_bc=s.rd_bc, offset=s.offset, geometry=geometry, Hdot=Hdot, F_imp=F_imp,
                           P_FHf=P_FHf, N=N, internal=internal, wrenches=wrenches, F_F=F_F,
                           f_H=wrenches[self.hand_rows], f_E=f_E)

    def compute(self, state, t: float) -> Command:
        s = self.solve(state)
        switched = self.config.use_switch and self.tasks.switched
        tau = self.torques(state, s.vdot_ref, s.F_F, s.f_E, switched)                # (12)/(13)
        internal = s.internal
        f_I, m_I = self.internal_in_robot_order(s.N.dot(internal[:self.n_fh]), internal[self.n_fh:])
        return Command(tau=tau, diagnostics={
            "Hdot_ref": s.Hdot_ref, "Hdot_cmd": s.Hdot, "F_imp": s.F_imp, "f_I": f_I,
            "m_I": m_I, "foot_wrench_ref": self.foot_wrenches(s.F_F), "hand_force_ref": s.f_H,
            "switched": float(switched),
        })
