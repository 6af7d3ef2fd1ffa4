"""``qp``: QP inverse-dynamics whole-body controller (the formulation of TSID / mc_rtc users).

One quadratic programme per control step, built by the pure function :func:`build_qp` from the
step's :class:`~wbc.model.RobotState` and the shared task objects (the same ones ``rns`` reads),
and solved by a solver layer (:class:`ProxsuiteDirect` — proxsuite's dense solver called
directly, initialised once, then ``update`` + warm start — or :class:`QpsolversBackend`, any
installed qpsolvers back end). Read top to bottom against the equations (Q1)-(Q9) below.

Decision variables ``x = [v̇ (nv); λ (6 nf); f_h (n_fa)]``:
v̇ generalized accelerations (Pinocchio coordinates); λ per foot ``[f; m]`` the wrench **on the
robot** at the sole centre, world axes (the rows of J_F, LOCAL_WORLD_ALIGNED); f_h the force on
the robot along every hand force axis (``S_H = 1``), world axes. Hand motion axes carry no force.

Constraints
  (Q1) base rows of ``M v̇ + h = Uᵀτ + J_Fᵀλ + J_Hfᵀ f_h``:  ``M_B v̇ − J_F,Bᵀλ − J_Hf,Bᵀ f_h = −h_B``
  (Q2) foot accelerations: ``J_F v̇ + J̇_F v = a_F,ref`` (``tasks.feet[i].acc_ref``; 0 for fixed feet)
  (Q3) torques from the link rows, ``τ = M_l· v̇ + h_l − J_F,lᵀλ − J_Hf,lᵀ f_h``, with ``|τ| ≤ τ_max``
  (Q4) friction pyramid in the sole frame, ``n`` facets inscribed in the Coulomb cone:
       ``cos φ_k f_x + sin φ_k f_y ≤ μ cos(π/n) f_z``, ``φ_k = 2πk/n``
  (Q5) centre of pressure inside the sole rectangle (half sizes X, Y, minus a margin):
       ``|m_y| ≤ X f_z``, ``|m_x| ≤ Y f_z`` (CoP = (−m_y/f_z, m_x/f_z), sole frame)
  (Q6) minimum normal force ``f_z ≥ f_min``
  (Q7) joint limits by a one-step lookahead of length ``h``: ``θ + h θ̇ + ½h² θ̈ ∈ [θ_lo, θ_hi]``
       and ``|θ̇ + h θ̈| ≤ θ̇_max`` (box bounds on θ̈; position wins where the two conflict)
Cost ``½ Σ_k w_k ‖T_k x − r_k‖² + ½ ε_a ‖v̇‖² + ½ ε_f ‖[λ; f_h]‖²`` over the task rows
  (Q8) every row of every task of priority ≥ 1 with weight w_k > 0 (the tasks' ``weight``; a
       row of weight 0 costs nothing and is left out), in the task set's order (docs/tasks.md):
       ``J v̇ + J̇ v = acc_ref`` — hands (motion axes ``a_H,ref``; force axes ``−D v_H``, the
       task's force-axis damping D as an acceleration), CoM ``r̈_c,ref``, momentum (by default
       its angular rows only: ``l̇_c,ref``), trunk; then the hand force rows ``f_h =
       S_H f_robot`` (``force_on_robot_ref``, weight ``force_weight``); then the unit rows of the
       posture ``θ̈ = θ̈_ref``
  (Q9) ``levels = 2``: strict priorities — level 1 = the rows of every task but those of the
       largest priority (by default: hands, hand force, CoM, angular momentum, trunk); level 2 =
       the tasks of the largest priority (the posture), solved with the level-1 task values of
       the first solution held (``|T₁ x − T₁ x₁*| ≤ band``, a band of ``level_band``).

Failures (solver status not solved, non-finite x, or a returned x violating a constraint by more
than ``feasibility_tol``) fall back, in this order, and are counted in the diagnostics (per step,
``*_count``; the runner's summary reports their run totals):
  1. ``relaxed``: the same QP without torque limits (Q3), CoP (Q5) and joint limits (Q7), one
     weighted level;  2. ``equality``: minimise the cost subject to (Q1)-(Q2) only (a KKT solve,
     no inequalities);  3. ``hold``: the previous step's torques (zero before the first step).
The torques of a fallback are not clipped by the controller (the plant's actuators clamp them to
their ctrlrange). With ``levels = 2`` a failed second level keeps the level-1 solution and is
counted as ``qp_level2_failure_count``. Diagnostics also give ``qp_iter`` (solver iterations of
the step), ``qp_solve_us`` (solver calls incl. fallbacks) and ``qp_build_us`` [µs].

``equality_shortcut = true`` (levels = 1) first solves the QP with its equalities only (one
LAPACK ``sysv`` of the KKT system) and keeps that x when it satisfies every inequality — it is
then the optimum, the KKT conditions holding with zero inequality multipliers; otherwise the
solver runs as above. Off by default (proxsuite is the default solver); on paper-wipe no
inequality is active, so every step takes the shortcut (counted as ``qp_shortcut_count``).

Weights (the tasks' defaults, measured on paper-wipe; docs/tasks.md): the smallest singular
value of the stacked task Jacobian on the contact null space is ≈ 5e-3, so task weights of 1e4
against ε_a = 1e-6 and a posture weight of 1e-2 keep the regularisation and the posture from
pulling the tasks; ε_f = 1e-4 fixes the internal foot forces well enough that back ends agree
to ~1e-6 (with 1e-6 they differed by 1e-3 N at solver tolerance 1e-9); the angular-momentum weight
1e2 lets the posture restore the configuration that a zero angular momentum alone does not hold;
the hand force weight 1e6 because 1 N on the hand is worth ~10 m/s²
of hand acceleration (hand inertia ~0.1 kg). The QP keeps its posture task after the task ends
and does not use the eq. (13) switch of ``rns``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from scipy.linalg import lapack

from wbc.controller import Command, parse_config, setting
from wbc.errors import ConfigError
from wbc.model.actuators import torque_limits

PROXSUITE = "proxsuite"
FALLBACKS = ("none", "relaxed", "equality", "hold")    # diag qp_fallback = index in this tuple


@dataclass(frozen=True)
class QPConfig:
    """Controller settings (``[controllers.qp]`` of a scenario). Task gains, weights and
    priorities live in the tasks (``[tasks.*]``)."""

    solver: str = setting(PROXSUITE)   # "proxsuite" (direct, warm-started) or a qpsolvers back end name
    levels: int = setting(1, choices=(1, 2))  # 1 = weighted, 2 = strict priorities (Q9)
    level_band: float = setting(1e-4, gt=0.0)  # levels = 2: level-1 task rows held within ± this [task units]
    reg_acc: float = setting(1e-6, gt=0.0)  # ε_a on ‖v̇‖²
    reg_force: float = setting(1e-4, gt=0.0)  # ε_f on ‖[λ; f_h]‖² (sets the internal foot forces)
    hand_force_variables: bool = setting(True)  # f_h as variables; false: f_h = −S_H f_ref fixed in (Q1)/(Q3)
    friction_facets: int = setting(4, min=4, max=64)  # n of (Q4), ≥ 4
    min_normal_force: float = setting(1.0, min=0.0)  # f_min of (Q6) [N]
    cop_margin: float = setting(0.0, min=0.0)  # shrinks the sole rectangle of (Q5) on every side [m]
    torque_limit: float = setting(0.0, min=0.0)  # τ_max of (Q3) [N·m]; 0 = the plant's (scenario or MJCF ctrlrange)
    max_joint_velocity: float = setting(6.0, gt=0.0)  # θ̇_max of (Q7) [rad/s] (the MJCF gives none)
    limit_horizon: float = setting(0.05, gt=0.0)  # h of (Q7) [s]; at least the control period
    eps_abs: float = setting(1e-6, gt=0.0)  # solver tolerance (absolute, primal and dual)
    max_iter: int = setting(100, min=1)  # solver iteration cap (an infeasible step costs about this many)
    feasibility_tol: float = setting(1e-5, gt=0.0)  # a returned x violating a constraint by more is a failure
    equality_shortcut: bool = setting(False)  # levels = 1: try the equality-constrained optimum first


# -- layout ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class QPLayout:
    """Sizes and index maps of x, of the equality rows A and of the inequality rows C.

    A = [foot rows (Q2) (6 nf); base rows (Q1) (6)], C = [torque rows (Q3) (nj); contact rows
    (Q4)-(Q6)], so that the base rows and the torque rows — together the nv rows of the
    dynamics ``[M, −J_Fᵀ, −J_Hfᵀ]`` — are one contiguous block of the stacked ``[A; C]``.
    """

    nv: int
    nj: int
    nf: int
    nh3: int                       # stacked hand rows (3 nh)
    n_fa: int                      # hand force variables (0 if hand_force_variables is false)
    fa_rows: np.ndarray            # rows of the stacked hand block (3 nh) that are force axes
    n_facets: int
    K: np.ndarray                  # (nf, n_contact, 6): contact rows on each sole-frame wrench [f; m]
    contact_lower: np.ndarray      # (n_contact): l of the contact rows (−∞ or f_min)
    contact_upper: np.ndarray      # (n_contact): u of the contact rows (0 or +∞)

    @cached_property
    def n(self) -> int:
        return self.nv + 6 * self.nf + self.n_fa

    @cached_property
    def acc(self) -> slice:
        return slice(0, self.nv)

    @cached_property
    def lam(self) -> slice:
        return slice(self.nv, self.nv + 6 * self.nf)

    @cached_property
    def fh(self) -> slice:
        return slice(self.nv + 6 * self.nf, self.n)

    @cached_property
    def n_eq(self) -> int:
        return 6 * self.nf + 6

    @cached_property
    def n_contact(self) -> int:
        return self.K.shape[1]

    @cached_property
    def n_in(self) -> int:
        return self.nj + self.n_contact

    # rows of A
    @cached_property
    def foot_eq(self) -> slice:
        return slice(0, 6 * self.nf)

    @cached_property
    def base_eq(self) -> slice:
        return slice(6 * self.nf, 6 * self.nf + 6)

    # rows of C
    @cached_property
    def torque(self) -> slice:
        return slice(0, self.nj)

    @cached_property
    def contact(self) -> slice:
        return slice(self.nj, self.n_in)

    @cached_property
    def friction(self) -> slice:
        return slice(self.nj, self.nj + self.nf * self.n_facets)

    @cached_property
    def normal(self) -> slice:
        s = self.friction.stop
        return slice(s, s + self.nf)

    @cached_property
    def cop(self) -> slice:
        s = self.normal.stop
        return slice(s, s + 4 * self.nf)


def contact_rows(mu: float, half_size, n_facets: int, margin: float, f_min: float):
    """Rows of (Q4)-(Q6) on the sole-frame wrench [f; m] of one foot: (K (rows × 6), lower, upper).

    Order: n friction facets (≤ 0), one normal-force row (≥ f_min), four CoP rows (≤ 0).
    """
    X, Y = float(half_size[0]) - margin, float(half_size[1]) - margin
    phi = 2.0 * np.pi * np.arange(n_facets) / n_facets
    K = np.zeros((n_facets + 5, 6))
    K[:n_facets, 0], K[:n_facets, 1] = np.cos(phi), np.sin(phi)
    K[np.abs(K) < 1e-15] = 0.0                                     # exact zeros of cos/sin
    K[:n_facets, 2] = -mu * math.cos(math.pi / n_facets)           # apothem of the inscribed polygon
    K[n_facets, 2] = 1.0                                           # f_z ≥ f_min
    c = n_facets + 1
    K[c:c + 2, 2], K[c, 4], K[c + 1, 4] = -X, -1.0, 1.0            # |m_y| ≤ X f_z
    K[c + 2:c + 4, 2], K[c + 2, 3], K[c + 3, 3] = -Y, 1.0, -1.0    # |m_x| ≤ Y f_z
    lower = np.full(n_facets + 5, -np.inf)
    upper = np.zeros(n_facets + 5)
    lower[n_facets], upper[n_facets] = f_min, np.inf
    return K, lower, upper


def make_layout(robot, tasks, config: QPConfig) -> QPLayout:
    nv, nj, nf = robot.nv, robot.nj, len(robot.foot_names)
    S_H = tasks.stacked("hand").S
    fa_rows = np.nonzero(S_H)[0] if config.hand_force_variables else np.zeros(0, dtype=int)
    nfac = config.friction_facets
    rows = [contact_rows(f.mu, f.half_size, nfac, config.cop_margin, config.min_normal_force)
            for f in tasks.of_kind("contact")]
    nc = nfac + 5
    # contact rows grouped by kind: friction (nf·nfac), normal (nf), CoP (nf·4)
    groups = [(0, nfac), (nfac, nfac + 1), (nfac + 1, nc)]
    order = [(i, k) for a, z in groups for i in range(nf) for k in range(a, z)]
    K = np.zeros((nf, len(order), 6))
    lower, upper = np.empty(len(order)), np.empty(len(order))
    for row, (i, k) in enumerate(order):
        K[i, row] = rows[i][0][k]
        lower[row], upper[row] = rows[i][1][k], rows[i][2][k]
    return QPLayout(nv=nv, nj=nj, nf=nf, nh3=len(S_H), n_fa=len(fa_rows), fa_rows=fa_rows,
                    n_facets=nfac, K=K, contact_lower=lower, contact_upper=upper)


@dataclass(frozen=True)
class QPLimits:
    """Bounds of (Q3) and (Q7): τ_max (nj) [N·m], joint range (nj) [rad], θ̇_max (nj) [rad/s], h [s]."""

    tau_max: np.ndarray
    q_lo: np.ndarray
    q_hi: np.ndarray
    v_max: np.ndarray
    horizon: float

    @cached_property
    def tau_bounds(self) -> np.ndarray:
        """(2 × nj) [−τ_max; τ_max]."""
        return np.vstack([-self.tau_max, self.tau_max])

    @cached_property
    def _q_acc(self) -> np.ndarray:
        """(2 × nj) [2 q_lo / h²; 2 q_hi / h²]."""
        return (2.0 / self.horizon**2) * np.vstack([self.q_lo, self.q_hi])

    @cached_property
    def _v_acc(self) -> np.ndarray:
        """(2 × nj) [−θ̇_max / h; θ̇_max / h]."""
        return np.vstack([-self.v_max, self.v_max]) / self.horizon


# -- the problem -------------------------------------------------------------------------------
@dataclass
class QPProblem:
    """``min ½ xᵀHx + gᵀx  s.t.  A x = b,  l ≤ C x ≤ u,  lb ≤ x ≤ ub`` (± inf = no bound).

    ``tau_offset``: τ = C[torque] x + tau_offset (Q3). ``T, r, w, level``: the cost rows of
    (Q8) (H = Tᵀ diag(w) T + diag(reg), g = −Tᵀ diag(w) r), kept for priorities and tests.
    """

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    tau_offset: np.ndarray
    T: np.ndarray
    r: np.ndarray
    w: np.ndarray
    level: np.ndarray
    reg: np.ndarray
    layout: QPLayout
    kind: str = "full"

    @property
    def n(self) -> int:
        return self.H.shape[0]

    def torques(self, x: np.ndarray) -> np.ndarray:
        """Joint torques of (Q3) at x [N·m]."""
        return self.C[self.layout.torque] @ x + self.tau_offset

    def violation(self, x: np.ndarray) -> float:
        """Largest constraint violation at x (equalities, inequalities, bounds), in their units."""
        Cx = self.C @ x
        return float(max(np.max(np.abs(self.A @ x - self.b), initial=0.0),
                         np.max(np.maximum(self.l - Cx, Cx - self.u), initial=0.0),
                         np.max(np.maximum(self.lb - x, x - self.ub), initial=0.0)))

    def inequality_violation(self, x: np.ndarray) -> float:
        """Largest violation of the inequalities and bounds at x (equalities not checked)."""
        Cx = self.C @ x
        return float(max(np.max(np.maximum(self.l - Cx, Cx - self.u), initial=0.0),
                         np.max(np.maximum(self.lb - x, x - self.ub), initial=0.0)))

    def relaxed(self) -> QPProblem:
        """Fallback 1: without torque limits (Q3), CoP (Q5) and joint limits (Q7)."""
        lay = self.layout
        l, u = self.l.copy(), self.u.copy()
        for rows in (lay.torque, lay.cop):
            l[rows], u[rows] = -np.inf, np.inf
        return replace(self, l=l, u=u, lb=np.full(self.n, -np.inf), ub=np.full(self.n, np.inf),
                       kind="relaxed")

    def with_levels(self, keep) -> QPProblem:
        """The same constraints with the cost of the rows where ``keep`` (bool per row) only."""
        T, w, r = self.T[keep], self.w[keep], self.r[keep]
        WT = w[:, None] * T
        H = T.T @ WT
        H[np.diag_indices_from(H)] += self.reg
        return replace(self, H=H, g=-(WT.T @ r), T=T, r=r, w=w, level=self.level[keep])

    def hold_tasks(self, rows: np.ndarray, x1: np.ndarray, band: float) -> QPProblem:
        """Append ``|T[rows] x − T[rows] x1| ≤ band`` to the inequalities (second level of (Q9)).

        A band rather than equalities: with active inequalities the level-1 optimum x1 can be
        the only point meeting T₁x = T₁x1 exactly, and a solver at finite tolerance then calls
        the second level infeasible.
        """
        T1 = self.T[rows]
        t1 = T1 @ x1
        return replace(self, C=np.vstack([self.C, T1]), l=np.concatenate([self.l, t1 - band]),
                       u=np.concatenate([self.u, t1 + band]), kind=self.kind + "-level2")


# -- cost rows (Q8) ----------------------------------------------------------------------------
@dataclass(frozen=True)
class CostBlock:
    """Rows ``task_rows`` of ``task`` as the cost rows ``rows`` of T (Q8). ``kind``: ``"acc"``
    (dense rows J v̇ on v̇), ``"force"`` (unit rows on the hand force variables f_h) or
    ``"unit"`` (unit rows on the v̇ columns ``task.columns``: J is a selection, e.g. the posture)."""

    task: object
    rows: slice
    task_rows: slice | np.ndarray
    kind: str
    level: int


def _weighted(weight: np.ndarray, rows: np.ndarray | None = None):
    """The rows (a slice if contiguous) of ``weight`` (restricted to ``rows``) that are > 0: a row
    of weight 0 costs nothing and is left out."""
    idx = np.flatnonzero(weight > 0) if rows is None else rows[weight[rows] > 0]
    if len(idx) and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1), len(idx)
    return idx, len(idx)


def cost_blocks(tasks, layout: QPLayout) -> tuple[tuple[CostBlock, ...], int]:
    """The cost rows (Q8) of every task of priority ≥ 1 with its weights: first the dense
    acceleration rows of the tasks in the task set's order (hands, CoM, momentum, trunk, …), then
    the hand force rows (``force_weight``, on f_h), then the unit rows (posture). With ``levels =
    2`` the rows of the tasks of the largest priority form the second level (Q9), all others the
    first. Returns (blocks, number of cost rows)."""
    cost = [t for t in tasks if t.priority > 0]
    last = max(t.priority for t in cost)
    level = {t.name: 2 if t.priority == last and any(u.priority < last for u in cost) else 1 for t in cost}
    blocks, k = [], 0

    def add(task, task_rows, n, kind):
        nonlocal k
        if n:
            blocks.append(CostBlock(task, slice(k, k + n), task_rows, kind, level[task.name]))
            k += n

    for t in cost:
        if not hasattr(t, "columns"):
            add(t, *_weighted(t.weight), "acc")
    if layout.n_fa:
        hands = tasks.stacked("hand")
        add(hands.tasks[0], layout.fa_rows, layout.n_fa, "force")
    for t in cost:
        if hasattr(t, "columns"):
            add(t, *_weighted(t.weight), "unit")
    return tuple(blocks), k


class QPWorkspace:
    """Preallocated arrays of :func:`build_qp` for one (layout, config), constant entries filled
    once. A problem built into a workspace is valid until the next build into it."""

    def __init__(self, layout: QPLayout, config: QPConfig, tasks):
        lay = layout
        n = lay.n
        self.AC = np.zeros((lay.n_eq + lay.n_in, n))       # [A; C]
        self.A, self.C = self.AC[:lay.n_eq], self.AC[lay.n_eq:]
        dyn = slice(lay.base_eq.start, lay.base_eq.start + lay.nv)
        self.D = self.AC[dyn]                               # [M, −J_Fᵀ, −J_Hfᵀ] (Q1) + (Q3)
        self.b = np.zeros(lay.n_eq)
        self.lu = np.empty((2, lay.n_in))                   # [l; u], rows contiguous
        self.l, self.u = self.lu[0], self.lu[1]
        self.l[lay.contact], self.u[lay.contact] = lay.contact_lower, lay.contact_upper
        self.lu_torque = self.lu[:, lay.torque]
        self.bounds = np.vstack([np.full(n, -np.inf), np.full(n, np.inf)])
        self.lb, self.ub = self.bounds[0], self.bounds[1]
        self.joint_bounds = self.bounds[:, 6:lay.nv]
        self.Rt6 = np.zeros((lay.nf, 6, 6))
        self.hands = tasks.stacked("hand")
        self.blocks, m = cost_blocks(tasks, lay)
        self.T = np.zeros((m, n))
        self.r = np.zeros(m)
        self.w = np.zeros(m)
        self.level = np.ones(m, dtype=int)
        self.unit_cols = {}                                 # v̇ columns of each unit block
        for blk in self.blocks:
            self.level[blk.rows] = blk.level
            if blk.kind == "force":                     # the hands' force rows, f_h = f_robot
                self.w[blk.rows] = self.hands.force_weight[blk.task_rows]
                self.T[blk.rows, lay.fh] = np.eye(lay.n_fa)
                continue
            self.w[blk.rows] = blk.task.weight[blk.task_rows]
            if blk.kind == "unit":
                cols = np.arange(lay.nv)[blk.task.columns][blk.task_rows]
                self.T[blk.rows, cols] = np.eye(len(cols))
                contiguous = np.all(np.diff(cols) == 1)
                self.unit_cols[blk.task.name] = slice(cols[0], cols[-1] + 1) if contiguous else cols
        self.dense = tuple(b for b in self.blocks if b.kind == "acc")
        self.unit = tuple(b for b in self.blocks if b.kind == "unit")
        self.force = next((b for b in self.blocks if b.kind == "force"), None)
        # S D on the rows of hybrid tasks (force-axis damping as an acceleration, −S D v)
        self.damping = {b.task.name: (b.task.S * b.task.force_damping)[b.task_rows]
                        for b in self.dense if b.task.S.any()}
        k = self.dense[-1].rows.stop if self.dense else 0
        self.reg = np.full(n, config.reg_force)
        self.reg[lay.acc] = config.reg_acc
        # H = Tᵀ diag(w) T + diag(reg): the first k rows of T act on v̇ only (dense part), the
        # force and posture rows are unit rows (a constant diagonal)
        self.k_dense = k
        self.H = np.zeros((n, n))
        self.h_diag = self.reg + np.einsum("ij,i,ij->j", self.T[k:], self.w[k:], self.T[k:])
        self.H[np.diag_indices(n)] = self.h_diag
        self.h_diag_acc = self.h_diag[lay.acc].copy()
        self.H_acc = self.H[:lay.nv, :lay.nv]                 # the dense block, written by gemm
        self.H_acc_diag = self.H.reshape(-1)[:lay.nv * (n + 1):n + 1]   # its diagonal (a view)
        self.w_dense = self.w[:k, None].copy()
        self.g = np.zeros(n)


def build_qp(state, tasks, layout: QPLayout, config: QPConfig, limits: QPLimits,
             workspace: QPWorkspace | None = None) -> QPProblem:
    """The QP of one control step, (Q1)-(Q8): no solver, no controller state (without a
    workspace the arrays are fresh; with one they are its buffers)."""
    lay = layout
    ws = workspace if workspace is not None else QPWorkspace(lay, config, tasks)
    nv, nfa = lay.nv, lay.n_fa
    acc, lam, fh = lay.acc, lay.lam, lay.fh
    M, h = state.M, state.nle
    feet, hands = tasks.stacked("contact"), ws.hands
    J_F = feet.J                                                # (6 nf) × nv
    J_H = hands.J                                               # (3 nh) × nv
    f_h_ref = hands.S * hands.force_on_robot_ref                # force on the robot (eq. 1 sign)

    # (Q1) + (Q3): the nv rows of the dynamics [M, −J_Fᵀ, −J_Hfᵀ]; (Q2): [J_F, 0, 0]
    D = ws.D
    D[:, acc] = M
    D[:, lam] = -J_F.T
    if nfa:
        D[:, fh] = -J_H[lay.fa_rows].T
    ws.A[lay.foot_eq, acc] = J_F
    b = ws.b
    b[lay.foot_eq] = feet.acc_ref - feet.drift
    if not config.hand_force_variables:                         # f_h fixed at its reference
        hf = J_H.T @ f_h_ref
        b[lay.base_eq] = hf[:6] - h[:6]
        tau_offset = h[6:] - hf[6:]
    else:
        b[lay.base_eq] = -h[:6]
        tau_offset = h[6:].copy()
    np.subtract(limits.tau_bounds, tau_offset, out=ws.lu_torque)    # [−τ_max; τ_max] − τ_0

    # (Q4)-(Q6): contact rows K · blkdiag(Rᵀ, Rᵀ) per foot (world wrench → sole frame)
    Rt = np.transpose(state.foot_rot, (0, 2, 1))
    ws.Rt6[:, :3, :3] = Rt
    ws.Rt6[:, 3:, 3:] = Rt
    Q = np.matmul(lay.K, ws.Rt6)                                # (nf, n_contact, 6)
    ws.C[lay.contact, lam] = Q.transpose(1, 0, 2).reshape(lay.n_contact, -1)

    # (Q7): joint bounds (box on θ̈)
    joint_acceleration_bounds(state.theta, state.dtheta, limits, out=ws.joint_bounds)

    # (Q8): cost rows, task by task (the blocks of the workspace)
    T, r = ws.T, ws.r
    for blk in ws.dense:                                        # J v̇ = acc_ref − J̇ v
        task, rows, tr = blk.task, blk.rows, blk.task_rows
        T[rows, acc] = task.J[tr]
        D = ws.damping.get(task.name)
        if D is None:
            np.subtract(task.acc_ref[tr], task.drift[tr], out=r[rows])
        else:                                                   # S⊥ a_ref − S D v − J̇ v
            rb = np.multiply(task.S_perp[tr], task.acc_ref[tr], out=r[rows])
            rb -= D * task.velocity[tr]
            rb -= task.drift[tr]
    if ws.force is not None:
        r[ws.force.rows] = f_h_ref[lay.fa_rows]
    for blk in ws.unit:
        r[blk.rows] = blk.task.acc_ref[blk.task_rows]
    kd = ws.k_dense
    Td = T[:kd, acc]
    WTd = ws.w_dense * Td
    H, g = ws.H, ws.g
    np.matmul(Td.T, WTd, out=ws.H_acc)                          # Tᵀ diag(w) T on v̇ ...
    ws.H_acc_diag += ws.h_diag_acc                              # ... + the constant diagonal
    wr = ws.w * r                                               # unit rows: force, then posture
    g[acc] = -(WTd.T @ r[:kd])
    for blk in ws.unit:
        g[ws.unit_cols[blk.task.name]] -= wr[blk.rows]
    g[fh] = -wr[ws.force.rows] if ws.force is not None else 0.0
    return QPProblem(H=H, g=g, A=ws.A, b=b, C=ws.C, l=ws.l, u=ws.u, lb=ws.lb, ub=ws.ub,
                     tau_offset=tau_offset, T=T, r=r, w=ws.w, level=ws.level, reg=ws.reg, layout=lay)


def joint_acceleration_bounds(theta, dtheta, limits: QPLimits, out: np.ndarray | None = None):
    """(Q7): θ̈ bounds [rad/s²] from ``θ + hθ̇ + ½h²θ̈ ∈ [lo, hi]`` and ``|θ̇ + hθ̈| ≤ θ̇_max``,
    as a (2 × nj) array [lb; ub] (written into ``out`` if given).

    Position bounds P = 2(q_lim − θ − hθ̇)/h², velocity bounds V = (±θ̇_max − θ̇)/h; the result
    is V clipped into [P_lo, P_hi]: where the velocity bound contradicts the position bound (too
    fast to stop in time) the position bound wins, and always lb ≤ ub.
    """
    hz = limits.horizon
    P = limits._q_acc - ((2.0 / hz**2) * theta + (2.0 / hz) * dtheta)
    V = limits._v_acc - dtheta / hz
    return np.clip(V, P[0], P[1], out=out)


# -- solvers -----------------------------------------------------------------------------------
@dataclass
class QPResult:
    x: np.ndarray | None
    ok: bool                      # solved to tolerance (status and, for the caller, feasibility)
    status: str
    iterations: int
    solve_s: float                # wall time of the solver call (update + solve) [s]
    primal_residual: float | None = None   # the solver's own (unscaled) primal residual, if any
    y: np.ndarray | None = None   # equality multipliers
    z: np.ndarray | None = None   # inequality multipliers (C rows; >0 at u, <0 at l)
    z_box: np.ndarray | None = None


class ProxsuiteDirect:
    """proxsuite's dense ProxQP, one solver object per problem kind (``key``): ``init`` + a cold
    solve on first use, then ``update`` (dimensions and preconditioner reused) + warm start from
    the previous result. proxsuite 0.8.0 segfaults if WARM_START_WITH_PREVIOUS_RESULT is set
    before the first ``solve`` (measured with proxsuite 0.8.0): it is switched on only after a solve succeeded.
    A failed warm solve is retried once from a fresh ``init`` (a warm start far from the new
    problem can stall or report infeasibility, measured); after a failure the object is dropped,
    so the next call starts from a fresh ``init`` (no NaN or stale state carried over)."""

    name = PROXSUITE

    def __init__(self, eps_abs: float = 1e-8, max_iter: int = 200, eps_primal_inf: float = 1e-4):
        from proxsuite import proxqp

        self._proxqp = proxqp
        self._solved = proxqp.QPSolverOutput.PROXQP_SOLVED
        self.eps_abs, self.max_iter, self.eps_primal_inf = eps_abs, max_iter, eps_primal_inf
        self._qps: dict[str, tuple] = {}       # key -> (warm solver object, (n, n_eq, n_in))

    def _new(self, p: QPProblem):
        px = self._proxqp
        qp = px.dense.QP(p.n, p.A.shape[0], p.C.shape[0], True, px.dense.HessianType.Dense,
                         px.dense.DenseBackend.PrimalLDLT)
        s = qp.settings
        s.eps_abs, s.eps_rel, s.max_iter = self.eps_abs, 0.0, self.max_iter
        s.eps_primal_inf = self.eps_primal_inf
        s.verbose = False
        s.initial_guess = self._proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        qp.init(p.H, p.g, p.A, p.b, p.C, p.l, p.u, p.lb, p.ub)
        return qp

    def solve(self, p: QPProblem, key: str | None = None) -> QPResult:
        key = key or p.kind
        t0 = time.perf_counter()
        dims = (p.n, p.A.shape[0], p.C.shape[0])
        qp, known = self._qps.pop(key, (None, None))
        warm = qp is not None and known == dims
        if warm:
            qp.update(p.H, p.g, p.A, p.b, p.C, p.l, p.u, p.lb, p.ub, False)
        else:
            qp = self._new(p)
        qp.solve()
        res = qp.results
        iters = int(res.info.iter)
        if warm and res.info.status != self._solved:
            qp = self._new(p)
            qp.solve()
            res = qp.results
            iters += int(res.info.iter)
        ok = res.info.status == self._solved
        if ok:
            if not warm:     # first successful solve of this object: from now on, warm starts
                qp.settings.initial_guess = self._proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._qps[key] = (qp, dims)
        dt = time.perf_counter() - t0
        n_in = p.C.shape[0]
        z = res.z
        return QPResult(x=res.x.copy(), ok=ok, status=res.info.status.name,
                        iterations=iters, solve_s=dt,
                        primal_residual=float(res.info.pri_res), y=res.y.copy(),
                        z=z[:n_in].copy(), z_box=z[n_in:].copy())


class QpsolversBackend:
    """The same problem through ``qpsolvers.solve_problem`` (any installed back end), warm-started
    with the previous solution where the back end accepts one. Two-sided rows l ≤ Cx ≤ u and the
    finite bounds become one-sided rows Gx ≤ h; infinite ones are dropped."""

    def __init__(self, name: str, eps_abs: float = 1e-8, max_iter: int = 200):
        import qpsolvers

        if name not in qpsolvers.available_solvers:
            raise ConfigError("scenario", "controllers.qp.solver",
                              f"{PROXSUITE!r} or an installed qpsolvers back end "
                              f"({', '.join(sorted(qpsolvers.available_solvers))})", name)
        self._qpsolvers = qpsolvers
        self.name = name
        self.options: dict = {}
        if name == "proxqp":
            self.options = {"eps_abs": eps_abs, "eps_rel": 0.0, "max_iter": max_iter, "backend": "dense"}
        elif name == "daqp":
            self.options = {"primal_tol": eps_abs, "iter_limit": 10 * max_iter}
        elif name == "osqp":
            self.options = {"eps_abs": eps_abs, "eps_rel": 0.0, "max_iter": 100 * max_iter,
                            "polishing": True}
        self._prev: dict[str, np.ndarray] = {}

    @staticmethod
    def to_problem(p: QPProblem):
        """(P, q, G, h, A, b) with every finite bound of C and of x as a row of G x ≤ h."""
        C, l, u = p.C, p.l, p.u
        eye = np.eye(p.n)
        up, lo = np.isfinite(u), np.isfinite(l)
        ubx, lbx = np.isfinite(p.ub), np.isfinite(p.lb)
        G = np.vstack([C[up], -C[lo], eye[ubx], -eye[lbx]])
        h = np.concatenate([u[up], -l[lo], p.ub[ubx], -p.lb[lbx]])
        return p.H, p.g, G, h, p.A, p.b

    def solve(self, p: QPProblem, key: str | None = None) -> QPResult:
        qs = self._qpsolvers
        key = key or p.kind
        t0 = time.perf_counter()
        P, q, G, h, A, b = self.to_problem(p)
        init = self._prev.get(key)
        if init is not None and init.shape != q.shape:
            init = None
        try:
            sol = qs.solve_problem(qs.Problem(P, q, G, h, A, b), solver=self.name, initvals=init,
                                   **self.options)
        except Exception as exc:  # noqa: BLE001 - a back end error is a failed solve
            return QPResult(None, False, f"error: {type(exc).__name__}", 0, time.perf_counter() - t0)
        dt = time.perf_counter() - t0
        ok = bool(sol.found) and sol.x is not None
        if ok:
            self._prev[key] = sol.x
        it = sol.extras.get("info").iter if self.name == "proxqp" and "info" in sol.extras else 0
        return QPResult(x=None if sol.x is None else np.asarray(sol.x), ok=ok,
                        status="found" if ok else "not found", iterations=int(it), solve_s=dt,
                        y=sol.y, z=None, z_box=None)


@dataclass
class StepSolve:
    """What one control step's solve did: x (None = hold), fallback (index into FALLBACKS),
    second level missed, equality shortcut taken, solver iterations, solver time [s]."""

    x: np.ndarray | None = None
    fallback: int = 0
    level2_missed: bool = False
    shortcut: bool = False
    iterations: int = 0
    solve_s: float = 0.0

    def add(self, res: QPResult) -> QPResult:
        self.iterations += res.iterations
        self.solve_s += res.solve_s
        return res


def make_solver(config: QPConfig, level2: bool = False):
    """The configured solver. ``level2``: for the band-constrained second level of (Q9), where
    proxsuite's primal-infeasibility test (default 1e-4) fires on feasible problems (measured):
    it is tightened to 1e-9 there."""
    if config.solver == PROXSUITE:
        return ProxsuiteDirect(config.eps_abs, config.max_iter, 1e-9 if level2 else 1e-4)
    return QpsolversBackend(config.solver, config.eps_abs, config.max_iter)


_kkt_buffers: dict[tuple[int, int], np.ndarray] = {}


def solve_equality(p: QPProblem) -> np.ndarray:
    """min ½xᵀHx + gᵀx s.t. A x = b (inequalities ignored): the KKT system
    ``[[H, Aᵀ], [A, 0]] [x; ν] = [−g; b]`` by LAPACK ``sysv`` (symmetric indefinite, lower
    triangle), least squares if it is singular. Fallback 2, and the ``equality_shortcut``."""
    n, m = p.n, p.A.shape[0]
    K = _kkt_buffers.get((n, m))
    if K is None:                       # Fortran order: LAPACK factorises it in place, no copy
        K = _kkt_buffers[(n, m)] = np.zeros((n + m, n + m), order="F")
    K[:n, :n], K[n:, :n], K[n:, n:] = p.H, p.A, 0.0     # lower triangle read; upper stays 0
    rhs = np.concatenate([-p.g, p.b])
    _, _, sol, info = lapack.dsysv(K, rhs, lower=1, overwrite_a=1)
    if info != 0 or not math.isfinite(sol.sum()):
        K = np.zeros((n + m, n + m))
        K[:n, :n], K[:n, n:], K[n:, :n] = p.H, p.A.T, p.A
        sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
    return sol[:n]


# -- the controller ----------------------------------------------------------------------------
class QPController:
    name = "qp"
    version = "1"
    config_class = QPConfig

    def reset(self, robot, tasks, config) -> None:
        c = self.config = parse_config(QPConfig, config, f"controllers.{self.name}")
        self.robot, self.tasks = robot, tasks
        scenario = getattr(tasks, "scenario", None)
        period = scenario.dt * scenario.control_every if scenario is not None else 1e-3
        tau_max = (np.full(robot.nj, c.torque_limit) if c.torque_limit > 0
                   else torque_limits(robot, scenario.torque_limit if scenario is not None else None))
        lo, hi = robot.joint_limits
        self.limits = QPLimits(tau_max=tau_max, q_lo=lo, q_hi=hi,
                               v_max=np.full(robot.nj, c.max_joint_velocity),
                               horizon=max(c.limit_horizon, period))
        self.layout = make_layout(robot, tasks, c)
        self.workspace = QPWorkspace(self.layout, c, tasks)
        self.solver = make_solver(c)
        self.solver2 = make_solver(c, level2=True) if c.levels == 2 else None
        self.tau_prev = np.zeros(robot.nj)

    # -- one solve with the fallbacks ------------------------------------------------------------
    def _accept(self, p: QPProblem, res: QPResult) -> bool:
        if not (res.ok and res.x is not None and math.isfinite(res.x.sum())):   # NaN/inf anywhere
            return False
        residual = res.primal_residual if res.primal_residual is not None else p.violation(res.x)
        return residual <= self.config.feasibility_tol

    def solve(self, p: QPProblem) -> StepSolve:
        """Solve one step's QP with the fallbacks (see the module docstring).

        ``equality_shortcut`` (levels = 1): the optimum subject to the equalities alone (one
        KKT factorisation) is used when it also satisfies every inequality — it is then the
        QP's optimum (the KKT conditions hold with zero inequality multipliers); otherwise the
        solver runs. With ``levels = 2`` a failed second level keeps the first level's solution
        (the posture is not refined that step) and is counted apart.
        """
        c = self.config
        out = StepSolve()
        if c.equality_shortcut and c.levels == 1:
            t0 = time.perf_counter()
            x = solve_equality(p)
            ok = math.isfinite(x.sum()) and p.inequality_violation(x) <= c.feasibility_tol
            out.solve_s += time.perf_counter() - t0
            if ok:
                out.x, out.shortcut = x, True
                return out
        if c.levels == 2:
            level1 = p.level == 1
            r1 = out.add(self.solver.solve(p.with_levels(level1), "level1"))
            if self._accept(p, r1):
                p2 = p.hold_tasks(level1, r1.x, c.level_band).with_levels(~level1)
                r2 = out.add(self.solver2.solve(p2, "level2"))
                out.x, out.level2_missed = (r2.x, False) if self._accept(p2, r2) else (r1.x, True)
                return out
        else:
            r = out.add(self.solver.solve(p, "full"))
            if self._accept(p, r):
                out.x = r.x
                return out
        pr = p.relaxed()                                                 # fallback 1
        r = out.add(self.solver.solve(pr, "relaxed"))
        if self._accept(pr, r):
            out.x, out.fallback = r.x, 1
            return out
        t0 = time.perf_counter()
        x = solve_equality(p)                                            # fallback 2
        out.solve_s += time.perf_counter() - t0
        out.x, out.fallback = (x, 2) if math.isfinite(x.sum()) else (None, 3)   # 3: hold
        return out

    def compute(self, state, t: float) -> Command:
        t0 = time.perf_counter()
        p = build_qp(state, self.tasks, self.layout, self.config, self.limits, self.workspace)
        t_build = time.perf_counter() - t0
        step = self.solve(p)
        x, fallback = step.x, step.fallback
        lay = self.layout
        if x is None:                                     # previous torques (zero at the start)
            tau = self.tau_prev
            lam = np.zeros(6 * lay.nf)
            f_h = np.zeros(lay.nh3)
        else:
            tau = p.torques(x)
            lam = x[lay.lam]
            f_h = np.zeros(lay.nh3)
            if lay.n_fa:
                f_h[lay.fa_rows] = x[lay.fh]
            elif not self.config.hand_force_variables:
                hands = self.workspace.hands
                f_h = hands.S * hands.force_on_robot_ref
        self.tau_prev = tau
        return Command(tau=tau, diagnostics={
            "foot_wrench_ref": lam, "hand_force_ref": f_h,
            "qp_fallback": float(fallback),
            "qp_failure_count": float(fallback > 0),
            "qp_relaxed_count": float(fallback == 1),
            "qp_equality_count": float(fallback == 2),
            "qp_hold_count": float(fallback == 3),
            "qp_level2_failure_count": float(step.level2_missed),
            "qp_shortcut_count": float(step.shortcut),
            "qp_iter": float(step.iterations),
            "qp_solve_us": step.solve_s * 1e6,
            "qp_build_us": t_build * 1e6,
        })
