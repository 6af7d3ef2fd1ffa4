"""Solver back ends of the QP: proxsuite's dense solver called directly (warm-started), any
qpsolvers back end, and the equality-constrained KKT solve."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from wbc.controllers.qp.config import PROXSUITE, QPConfig
from wbc.controllers.qp.problem import QPProblem
from wbc.errors import ConfigError


@dataclass
class QPResult:
    x: np.ndarray | None
    ok: bool                      # solved to tolerance (status and, for the caller, feasibility)
    status: str
    iterations: int
    solve_s: float                # wall time of the solver call (update + solve) [s]
    primal_residual: float | None = None   # the solver's own (unscaled) primal residual, if any


class WarmProxsuite:
    """proxsuite's dense ProxQP, one solver object per problem ``key``, warm-started.

    ``min ½xᵀHx + gᵀx  s.t.  A x = b,  l ≤ C x ≤ u  (,  lb ≤ x ≤ ub with ``box``)``. First use of a
    key: a fresh object, ``init`` + a cold solve (equality-constrained initial guess); after a
    solve succeeded, ``update`` (dimensions and preconditioner reused) + warm start from the
    previous result. proxsuite 0.8.0 segfaults if WARM_START_WITH_PREVIOUS_RESULT is set before
    the first ``solve`` (measured): it is switched on only after a successful solve. A failed
    solve drops the object (the next call starts from a fresh ``init``: no NaN or stale state
    carried over); with ``retry_cold`` a failed warm solve is retried once from a fresh ``init``
    in the same call (a warm start far from the new problem can stall or report
    infeasibility, measured). ``cold = True``: a fresh object for this call only.
    Used by ``qp`` (:class:`ProxsuiteDirect`) and by ``rns-ns``'s foot-force QPs.
    """

    def __init__(self, eps_abs: float, max_iter: int, *, box: bool = False, primal_ldlt: bool = False,
                 eps_primal_inf: float | None = None, retry_cold: bool = False):
        from proxsuite import proxqp

        self._px = proxqp
        self._solved = proxqp.QPSolverOutput.PROXQP_SOLVED
        self.eps_abs, self.max_iter, self.eps_primal_inf = eps_abs, max_iter, eps_primal_inf
        self.box, self.primal_ldlt, self.retry_cold = box, primal_ldlt, retry_cold
        self._qps: dict[str, tuple] = {}        # key -> (warm solver object, (n, n_eq, n_in))

    def _new(self, dims, H, g, A, b, C, l, u, lb, ub, eps_primal_inf):
        dense = self._px.dense
        if self.primal_ldlt:
            qp = dense.QP(*dims, self.box, dense.HessianType.Dense, dense.DenseBackend.PrimalLDLT)
        else:
            qp = dense.QP(*dims, self.box) if self.box else dense.QP(*dims)
        s = qp.settings
        s.eps_abs, s.eps_rel, s.max_iter, s.verbose = self.eps_abs, 0.0, self.max_iter, False
        if eps_primal_inf is not None:
            s.eps_primal_inf = eps_primal_inf
        if self.box:
            qp.init(H, g, A, b, C, l, u, lb, ub)
        else:
            qp.init(H, g, A, b, C, l, u)
        qp.solve()
        return qp

    def solve(self, key: str, H, g, A=None, b=None, C=None, l=None, u=None, lb=None, ub=None, *,
              cold: bool = False, eps_primal_inf: float | None = None) -> QPResult:
        """Solve the problem under ``key``; x is a copy (None unless solved and finite)."""
        t0 = time.perf_counter()
        eps_inf = self.eps_primal_inf if eps_primal_inf is None else eps_primal_inf
        dims = (len(g), 0 if A is None else A.shape[0], 0 if C is None else C.shape[0])
        qp, known = self._qps.pop(key, (None, None))
        args = (H, g, A, b, C, l, u, lb, ub, eps_inf)
        warm = qp is not None and known == dims and not cold
        if warm:
            if self.box:
                qp.update(H, g, A, b, C, l, u, lb, ub, False)
            else:
                qp.update(H, g, A, b, C, l, u)
            qp.solve()
        else:
            qp = self._new(dims, *args)
        iters = int(qp.results.info.iter)
        if warm and self.retry_cold and qp.results.info.status != self._solved:
            qp = self._new(dims, *args)
            iters += int(qp.results.info.iter)
        res = qp.results
        x = np.array(res.x)
        ok = res.info.status == self._solved and math.isfinite(x.sum())
        if ok:
            qp.settings.initial_guess = self._px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            if not cold:
                self._qps[key] = (qp, dims)
        return QPResult(x=x if ok else None, ok=ok, status=res.info.status.name, iterations=iters,
                        solve_s=time.perf_counter() - t0, primal_residual=float(res.info.pri_res))

    def forget(self, key: str) -> None:
        """Drop the object of ``key``: its next solve starts cold."""
        self._qps.pop(key, None)

    def multipliers(self, key: str):
        """(y, z, z_box) of the last successful solve of ``key`` (equality, C-row and bound
        multipliers; z > 0 at u, < 0 at l), read from the kept object, for KKT checks."""
        qp, dims = self._qps[key]
        z = np.array(qp.results.z)
        return np.array(qp.results.y), z[:dims[2]], z[dims[2]:]


class ProxsuiteDirect:
    """The QP of :mod:`wbc.controllers.qp.problem` through :class:`WarmProxsuite` (box bounds, the
    primal LDLT back end, a cold retry of a failed warm solve), one object per problem kind;
    with ``polish_tol`` its solution is replaced by the exact optimum on its active set
    (:func:`polish`) whenever that is a KKT point (``polished`` / ``unpolished`` count them)."""

    name = PROXSUITE

    def __init__(self, eps_abs: float = 1e-8, max_iter: int = 200, eps_primal_inf: float = 1e-4,
                 polish_tol: float | None = None):
        self.qps = WarmProxsuite(eps_abs, max_iter, box=True, primal_ldlt=True,
                                 eps_primal_inf=eps_primal_inf, retry_cold=True)
        self.polish_tol = polish_tol
        self.polished = self.unpolished = 0
        self.kkt = KKTSolver()

    def solve(self, p: QPProblem, key: str | None = None) -> QPResult:
        key = key or p.kind
        r = self.qps.solve(key, p.H, p.g, p.A, p.b, p.C, p.l, p.u, p.lb, p.ub)
        if r.ok and self.polish_tol is not None:
            t0 = time.perf_counter()
            _, z, z_box = self.qps.multipliers(key)
            x = polish(p, r.x, z, z_box, self.polish_tol, self.kkt)
            if x is None:
                self.unpolished += 1
            else:
                self.polished += 1
                r.x, r.primal_residual = x, None            # the caller checks x itself
            r.solve_s += time.perf_counter() - t0
        return r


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
                        status="found" if ok else "not found", iterations=int(it), solve_s=dt)


def make_solver(config: QPConfig, level2: bool = False):
    """The configured solver. ``level2``: for the band-constrained second level of (Q9), where
    proxsuite's primal-infeasibility test (default 1e-4) fires on feasible problems (measured):
    it is tightened to 1e-9 there."""
    if config.solver == PROXSUITE:
        return ProxsuiteDirect(config.eps_abs, config.max_iter, 1e-9 if level2 else 1e-4,
                               config.feasibility_tol if config.polish else None)
    return QpsolversBackend(config.solver, config.eps_abs, config.max_iter)


class KKTSolver:
    """``[[H, Eᵀ], [E, 0]] [x; ν] = [−g; e]`` by LAPACK ``sysv`` (symmetric indefinite, lower
    triangle read), in a buffer per size (Fortran order: factorised in place) that belongs to this
    object: one per solver, so two QPs solved at once never share it."""

    def __init__(self):
        self._buffers: dict[tuple[int, int], np.ndarray] = {}

    def solve(self, H, g, E, e) -> tuple[np.ndarray, bool]:
        """(solution (n + rows), ok)."""
        n, m = H.shape[0], E.shape[0]
        K = self._buffers.get((n, m))
        if K is None:
            K = self._buffers[(n, m)] = np.zeros((n + m, n + m), order="F")
        K[:n, :n], K[n:, :n], K[n:, n:] = H, E, 0.0               # the upper triangle is never read
        _, _, sol, info = lapack.dsysv(K, np.concatenate([-g, e]), lower=1, overwrite_a=1)
        return sol, info == 0 and math.isfinite(sol.sum())


def solve_equality(p: QPProblem, kkt: KKTSolver | None = None) -> np.ndarray:
    """min ½xᵀHx + gᵀx s.t. A x = b (inequalities ignored): the KKT system
    ``[[H, Aᵀ], [A, 0]] [x; ν] = [−g; b]`` by LAPACK ``sysv`` (``kkt``: the caller's
    :class:`KKTSolver`, else a new one), least squares if it is singular. Fallback 2, and the
    ``equality_shortcut``."""
    n, m = p.n, p.A.shape[0]
    sol, ok = (kkt or KKTSolver()).solve(p.H, p.g, p.A, p.b)
    if not ok:
        K = np.zeros((n + m, n + m))
        K[:n, :n], K[:n, n:], K[n:, :n] = p.H, p.A.T, p.A
        sol = np.linalg.lstsq(K, np.concatenate([-p.g, p.b]), rcond=None)[0]
    return sol[:n]


def polish(p: QPProblem, x: np.ndarray, z: np.ndarray, z_box: np.ndarray, tol: float,
           kkt: KKTSolver | None = None) -> np.ndarray | None:
    """The exact optimum on the active set of an approximate solution (x, multipliers z of the C
    rows, z_box of the bounds): the rows and bounds with a multiplier (|z| > 1e-9 max|z|) or a
    slack below ``tol`` are held at their bound — z > 0 (or nearer) at u, else at l. Held
    variables are fixed, and the equality-constrained QP in the others (A and the held rows of C
    as equalities) is solved by LAPACK (``kkt``, a :class:`KKTSolver`). Returned when it is a KKT point: every
    constraint (equalities, inequalities and bounds: :meth:`QPProblem.violation`) met to ``tol``
    and every held row's and bound's multiplier of the sign of its bound (≥ −tol·(1 + max|ν|));
    else None (the caller keeps the solver's x: the polish never turns an accepted solve into a
    failed one). The result depends on the
    problem and the active set only, not on the solver's last bits."""
    Cx = p.C @ x
    zs = 1e-9 * max(float(np.abs(z).max(initial=0.0)), float(np.abs(z_box).max(initial=0.0)), 1e-300)
    su, sl = p.u - Cx, Cx - p.l
    act = (np.abs(z) > zs) | (np.minimum(su, sl) < tol)
    upper = np.where(z != 0, z > 0, su < sl)[act]
    bu, bl = p.ub - x, x - p.lb
    held = (np.abs(z_box) > zs) | (np.minimum(bu, bl) < tol)
    upper_b = np.where(z_box != 0, z_box > 0, bu < bl)[held]
    free = ~held
    E = np.vstack([p.A, p.C[act]])
    if E.shape[0] > free.sum():
        return None                                  # more held rows than free variables: degenerate
    xp = np.where(held, np.where(z_box > 0, p.ub, p.lb), 0.0)
    xp[held] = np.where(upper_b, p.ub[held], p.lb[held])
    xb = xp[held]
    e = np.concatenate([p.b, np.where(upper, p.u[act], p.l[act])]) - E[:, held] @ xb
    Hf = p.H[np.ix_(free, free)]
    sol, ok = (kkt or KKTSolver()).solve(Hf, p.g[free] + p.H[np.ix_(free, held)] @ xb, E[:, free], e)
    if not ok:
        return None
    nf = Hf.shape[0]
    xp[free] = sol[:nf]
    nu = sol[nf + p.A.shape[0]:]                     # multipliers of the held C rows
    nu_b = -(p.H[held] @ xp + p.g[held] + E[:, held].T @ sol[nf:])   # ... and of the held bounds
    dual = np.concatenate([np.where(upper, nu, -nu), np.where(upper_b, nu_b, -nu_b)])
    scale = 1.0 + float(np.abs(sol[nf:]).max(initial=0.0))
    if dual.min(initial=0.0) < -tol * scale or p.violation(xp) > tol:
        return None
    return xp
