"""Solver back ends of the QP: proxsuite's dense solver called directly (warm-started), any
qpsolvers back end, and the equality-constrained KKT solve."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from controllers.qp.config import PROXSUITE, QPConfig
from controllers.qp.problem import QPProblem
from wbc.errors import ConfigError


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

