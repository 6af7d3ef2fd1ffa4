"""Sizes and index maps of the QP (x, equality rows A, inequality rows C, cost rows), the contact
rows (Q4)-(Q6) of the soles (from their tasks) and the bounds of (Q3) and (Q7)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from wbc.controllers.qp.config import QPConfig


@dataclass(frozen=True)
class QPLayout:
    """Sizes and index maps of x, of the equality rows A and of the inequality rows C.

    A = [foot rows (Q2) (6 nf); base rows (Q1) (6)], C = [torque rows (Q3) (nj); contact rows
    (Q4)-(Q6)], so that the base rows and the torque rows — together the nv rows of the
    dynamics ``[M, −J_Fᵀ, −J_Hfᵀ]`` — are one contiguous block of the stacked ``[A; C]``.
    """

    nv: int
    nj: int
    nf: int                        # active contacts (tasks.active_contacts), not the robot's feet
    nh3: int                       # stacked hand rows (3 nh)
    n_fa: int                      # hand force variables (0 if hand_force_variables is false)
    fa_rows: np.ndarray            # rows of the stacked hand block (3 nh) that are force axes
    n_facets: int
    K: np.ndarray                  # (nf, n_contact, 6): contact rows on each sole-frame wrench [f; m]
    contact_lower: np.ndarray      # (n_contact): l of the contact rows (−∞: the rows are C w ≤ d)
    contact_upper: np.ndarray      # (n_contact): u = d of the contact rows (0, or −f_min) [N]
    feet: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))   # (nf) robot foot index per active contact
    version: int = 0               # the tasks' structure_version this layout is built for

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

    # rows of the cost


def make_layout(robot, tasks, config: QPConfig) -> QPLayout:
    """Sizes and maps of the QP over the **active** contacts (``tasks.active_contacts``: an
    inactive sole has no wrench variables, its wrench is exactly 0); the contact rows (Q4)-(Q6)
    are each active sole's :meth:`~wbc.tasks.foot.FootContactTask.wrench_constraints` (facets on
    the axes, phase 0), grouped by kind over the feet: friction (nf·n), normal (nf), CoP (nf·4)."""
    active = tasks.active_contacts
    nv, nj, nf = robot.nv, robot.nj, len(active)
    S_H = tasks.stacked("hand").S
    fa_rows = np.nonzero(S_H)[0] if config.hand_force_variables else np.zeros(0, dtype=int)
    nfac = config.friction_facets
    rows = [f.wrench_constraints(nfac, 0.0, config.cop_margin, config.min_normal_force) for f in active]
    order = [(i, k) for kind in ("friction", "normal", "cop") for i in range(nf) for k in rows[i].rows(kind)]
    K = np.zeros((nf, len(order), 6))
    upper = np.empty(len(order))
    for row, (i, k) in enumerate(order):
        K[i, row] = rows[i].C[k]
        upper[row] = rows[i].d[k]
    return QPLayout(nv=nv, nj=nj, nf=nf, nh3=len(S_H), n_fa=len(fa_rows), fa_rows=fa_rows,
                    n_facets=nfac, K=K, contact_lower=np.full(len(order), -np.inf), contact_upper=upper,
                    feet=np.array([f.index for f in active], dtype=int), version=tasks.structure_version)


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
    def q_acc_bounds(self) -> np.ndarray:
        """(2 × nj) [2 q_lo / h²; 2 q_hi / h²]."""
        return (2.0 / self.horizon**2) * np.vstack([self.q_lo, self.q_hi])

    @cached_property
    def v_acc_bounds(self) -> np.ndarray:
        """(2 × nj) [−θ̇_max / h; θ̇_max / h]."""
        return np.vstack([-self.v_max, self.v_max]) / self.horizon

