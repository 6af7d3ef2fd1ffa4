"""The cost rows (Q8) of the QP, generic over the tasks: which task rows become cost rows, their
weights and levels (Q9), written into the workspace once, and their values at each step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.controllers.qp.layout import QPLayout


@dataclass(frozen=True)
class CostBlock:
    """Rows ``task_rows`` of ``task`` as the cost rows ``rows`` of T (Q8). ``kind``: ``"acc"``
    (dense rows J v̇ on v̇), ``"force"`` (unit rows on the hand force variables f_h) or
    ``"unit"`` (unit rows on the v̇ columns ``task.columns``: J is a selection, e.g. the posture).
    ``task`` is a task, or the :class:`~wbc.tasks.Stack` of consecutive tasks of one kind and
    priority whose rows all count (the hands: one block, written in one go); ``name`` names it."""

    task: object
    rows: slice
    task_rows: slice | np.ndarray
    kind: str
    level: int
    name: str


def _weighted(weight: np.ndarray):
    """The rows (a slice if contiguous) of ``weight`` that are > 0, and their number: a row of
    weight 0 costs nothing and is left out."""
    idx = np.flatnonzero(weight > 0)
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
    split = any(t.priority < last for t in cost)
    blocks, k = [], 0

    def add(task, task_rows, n, kind, priority, name):
        nonlocal k
        if n:
            level = 2 if split and priority == last else 1
            blocks.append(CostBlock(task, slice(k, k + n), task_rows, kind, level, name))
            k += n

    dense = [t for t in cost if not hasattr(t, "columns")]
    i = 0
    while i < len(dense):                         # runs of one kind and priority, every row weighted
        t = dense[i]
        j = i + 1
        if np.all(t.weight > 0):
            while j < len(dense) and dense[j].kind == t.kind and dense[j].priority == t.priority \
                    and np.all(dense[j].weight > 0):
                j += 1
        if j - i > 1:
            stack = tasks.stacked(dense[i:j])
            add(stack, slice(0, stack.dim), stack.dim, "acc", t.priority, "+".join(stack.rows))
        else:
            add(t, *_weighted(t.weight), "acc", t.priority, t.name)
        i = j
    if layout.n_fa:
        hands = tasks.stacked("hand")
        add(hands, layout.fa_rows, layout.n_fa, "force", hands.tasks[0].priority, "hand force")
    for t in cost:
        if hasattr(t, "columns"):
            add(t, *_weighted(t.weight), "unit", t.priority, t.name)
    return tuple(blocks), k


class CostRows:
    """T (m × n), r, w and level of the cost rows of one (layout, tasks), the constant entries
    (unit rows, weights) filled once; :meth:`write` fills the step's dense rows and r."""

    def __init__(self, layout: QPLayout, tasks):
        lay = layout
        self.hands = tasks.stacked("hand")
        self.blocks, m = cost_blocks(tasks, lay)
        self.T = np.zeros((m, lay.n))
        self.r = np.zeros(m)
        self.w = np.zeros(m)
        self.level = np.ones(m, dtype=int)
        self.unit_cols = {}                                 # v̇ columns of each unit block
        for blk in self.blocks:
            self.level[blk.rows] = blk.level
            if blk.kind == "force":                         # the hands' force rows, f_h = f_robot
                self.w[blk.rows] = self.hands.force_weight[blk.task_rows]
                self.T[blk.rows, lay.fh] = np.eye(lay.n_fa)
                continue
            self.w[blk.rows] = blk.task.weight[blk.task_rows]
            if blk.kind == "unit":
                cols = np.arange(lay.nv)[blk.task.columns][blk.task_rows]
                self.T[blk.rows, cols] = np.eye(len(cols))
                contiguous = bool(np.all(np.diff(cols) == 1))
                self.unit_cols[blk.name] = slice(int(cols[0]), int(cols[-1]) + 1) if contiguous else cols
        self.dense = tuple(b for b in self.blocks if b.kind == "acc")
        self.unit = tuple(b for b in self.blocks if b.kind == "unit")
        self.force = next((b for b in self.blocks if b.kind == "force"), None)
        self.k_dense = self.dense[-1].rows.stop if self.dense else 0   # the dense rows come first
        # S D on the rows of hybrid tasks: the force-axis damping as an acceleration, −S D v
        self.damping = {b.name: (b.task.S * b.task.force_damping)[b.task_rows]
                        for b in self.dense if b.task.S.any()}
        whole = lambda b: isinstance(b.task_rows, slice) and b.task_rows == slice(0, b.task.dim)  # noqa: E731
        self._dense = tuple((b.task, b.rows, None if whole(b) else b.task_rows, self.damping.get(b.name))
                            for b in self.dense)

    def write(self, f_h_ref: np.ndarray, layout: QPLayout) -> None:
        """The step's rows (Q8), task by task: dense ``T = J``, ``r = acc_ref − J̇ v`` (hybrid
        tasks: ``S⊥ a_ref − S D v − J̇ v``); force rows ``r = f_h,ref``; unit rows ``r = acc_ref``."""
        T, r, acc = self.T, self.r, layout.acc
        for task, rows, tr, D in self._dense:
            if tr is None:                                  # every row of the task
                J, a, drift = task.J, task.acc_ref, task.drift
            else:
                J, a, drift = task.J[tr], task.acc_ref[tr], task.drift[tr]
            T[rows, acc] = J
            if D is None:
                np.subtract(a, drift, out=r[rows])
            else:
                v = task.velocity if tr is None else task.velocity[tr]
                rb = np.multiply(task.S_perp if tr is None else task.S_perp[tr], a, out=r[rows])
                rb -= D * v
                rb -= drift
        if self.force is not None:
            r[self.force.rows] = f_h_ref[layout.fa_rows]
        for blk in self.unit:
            r[blk.rows] = blk.task.acc_ref[blk.task_rows]

    def gradient(self, g: np.ndarray, WTd: np.ndarray, layout: QPLayout) -> None:
        """g = −Tᵀ diag(w) r: the dense part from ``WTd`` = diag(w) T (dense rows, v̇ columns), the
        unit rows as scatters."""
        r, kd = self.r, self.k_dense
        wr = self.w * r
        g[layout.acc] = -(WTd.T @ r[:kd])
        for blk in self.unit:
            g[self.unit_cols[blk.name]] -= wr[blk.rows]
        g[layout.fh] = -wr[self.force.rows] if self.force is not None else 0.0
