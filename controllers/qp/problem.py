"""One control step's QP, (Q1)-(Q8), built by the pure function :func:`build_qp` from the state
and the tasks (no solver, no controller state); the problem variants of the fallbacks and of (Q9)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from wbc.controllers.qp.config import QPConfig
from wbc.controllers.qp.cost import CostRows
from wbc.controllers.qp.layout import QPLayout, QPLimits
from wbc.tasks.contact_wrench import rows_to_world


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
        v = [0.0]
        if len(Cx):
            v += [(self.l - Cx).max(), (Cx - self.u).max()]
        if len(x):
            v += [(self.lb - x).max(), (x - self.ub).max()]
        return float(max(v))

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
        self.Q = np.empty(lay.K.shape)                      # contact rows in world axes
        self.feet = tasks.stacked(tasks.active_contacts)    # the active soles' rows (Q2)
        nfeet = len(tasks.of_kind("contact"))
        self.all_feet = lay.nf == nfeet and bool(np.all(lay.feet == np.arange(nfeet)))
        # the normal-force bound load · contact_force_max, imposed when the schedule changes contacts
        self.ramp = bool(tasks.schedule.changes)
        self.force_max = tasks.contact_force_max
        self.cost = CostRows(lay, tasks)                    # (Q8): T, r, w, level
        self.T, self.r, self.w, self.level = self.cost.T, self.cost.r, self.cost.w, self.cost.level
        self.hands = self.cost.hands
        k = self.cost.k_dense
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
        self.problem = QPProblem(H=self.H, g=self.g, A=self.A, b=self.b, C=self.C, l=self.l, u=self.u,
                                 lb=self.lb, ub=self.ub, tau_offset=np.zeros(lay.nj), T=self.T, r=self.r,
                                 w=self.w, level=self.level, reg=self.reg, layout=lay)


def build_qp(state, tasks, layout: QPLayout, config: QPConfig, limits: QPLimits,
             workspace: QPWorkspace | None = None) -> QPProblem:
    """The QP of one control step, (Q1)-(Q8): no solver, no controller state (without a
    workspace the arrays are fresh; with one they are its buffers)."""
    lay = layout
    ws = workspace if workspace is not None else QPWorkspace(lay, config, tasks)
    nfa = lay.n_fa
    acc, lam, fh = lay.acc, lay.lam, lay.fh
    M, h = state.M, state.nle
    feet, hands = ws.feet, ws.hands
    J_F = feet.J                                                # (6 nf) × nv
    J_H = hands.J                                               # (3 nh) × nv
    f_h_ref = hands.S * hands.force_on_robot_ref                # force on the robot (eq. 1 sign)

    # (Q1) + (Q3): the nv rows of the dynamics [M, −J_Fᵀ, −J_Hfᵀ]; (Q2): [J_F, 0, 0]
    D = ws.D
    D[:, acc] = M
    np.negative(J_F.T, out=D[:, lam])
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
    R = state.foot_rot if ws.all_feet else state.foot_rot[lay.feet]
    Q = rows_to_world(lay.K, R, out=ws.Q)                       # (nf, n_contact, 6)
    if ws.ramp:                 # (Q6) upper side: f_z ≤ max(load · f_max, f_min) while contacts change
        ws.l[lay.normal] = [-max(f.load * ws.force_max, config.min_normal_force) for f in ws.feet.tasks]
    ws.C[lay.contact, lam] = Q.transpose(1, 0, 2).reshape(lay.n_contact, -1)

    # (Q7): joint bounds (box on θ̈)
    joint_acceleration_bounds(state.theta, state.dtheta, limits, out=ws.joint_bounds)

    # (Q8): cost rows, task by task; H = Tᵀ diag(w) T + diag(reg), g = −Tᵀ diag(w) r
    ws.cost.write(f_h_ref, lay)
    T, r = ws.T, ws.r
    kd = ws.k_dense
    Td = T[:kd, acc]
    WTd = ws.w_dense * Td
    g = ws.g
    np.matmul(Td.T, WTd, out=ws.H_acc)                          # Tᵀ diag(w) T on v̇ ...
    ws.H_acc_diag += ws.h_diag_acc                              # ... + the constant diagonal
    ws.cost.gradient(g, WTd, lay)
    p = ws.problem
    p.tau_offset = tau_offset
    return p


def joint_acceleration_bounds(theta, dtheta, limits: QPLimits, out: np.ndarray | None = None):
    """(Q7): θ̈ bounds [rad/s²] from ``θ + hθ̇ + ½h²θ̈ ∈ [lo, hi]`` and ``|θ̇ + hθ̈| ≤ θ̇_max``,
    as a (2 × nj) array [lb; ub] (written into ``out`` if given).

    Position bounds P = 2(q_lim − θ − hθ̇)/h², velocity bounds V = (±θ̇_max − θ̇)/h; the result
    is V clipped into [P_lo, P_hi]: where the velocity bound contradicts the position bound (too
    fast to stop in time) the position bound wins, and always lb ≤ ub.
    """
    hz = limits.horizon
    P = limits.q_acc_bounds - ((2.0 / hz**2) * theta + (2.0 / hz) * dtheta)
    V = limits.v_acc_bounds - dtheta / hz
    if out is None:
        out = np.empty_like(V)
    np.maximum(V, P[0], out=out)                    # = np.clip(V, P[0], P[1]): P[0] ≤ P[1]
    return np.minimum(out, P[1], out=out)

