"""The ``qp`` controller: build the step's QP, solve it with the fallbacks, return the torques."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from wbc.controllers.qp.config import QPConfig
from wbc.controllers.qp.layout import QPLimits, make_layout
from wbc.controllers.qp.problem import QPProblem, QPWorkspace, build_qp
from wbc.controllers.qp.solvers import KKTSolver, QPResult, make_solver, solve_equality
from wbc.controller import Command, log, start_reset


DIAGNOSTIC_SCALARS = ("qp_fallback", "qp_failure_count", "qp_relaxed_count", "qp_equality_count",
                      "qp_hold_count", "qp_level2_failure_count", "qp_shortcut_count", "qp_iter",
                      "qp_solve_us", "qp_build_us")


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



class QPController:
    name = "qp"
    version = "1"
    config_class = QPConfig
    # wbc tune: its own task gains and weights ([controllers.qp.tasks], docs/tuning.md)
    tune_tasks = {"com.kp": log(20.0, 500.0), "com.kd": log(5.0, 80.0), "com.weight": log(0.1, 100.0),
                  "momentum.weight": log(0.01, 10.0), "posture.weight": log(1e-4, 1.0),
                  "hands.*.weight": log(0.1, 100.0), "hands.*.kp": log(100.0, 2000.0), "hands.*.kd": log(10.0, 150.0), "hands.*.kf": log(0.2, 5.0)}

    def reset(self, context, tasks, config) -> None:
        c = start_reset(self, context, tasks, config)
        robot = context.robot
        tau_max = np.full(robot.nj, c.torque_limit) if c.torque_limit > 0 else np.array(context.torque_limits)
        lo, hi = robot.joint_limits
        self.limits = QPLimits(tau_max=tau_max, q_lo=lo, q_hi=hi,
                               v_max=np.full(robot.nj, c.max_joint_velocity),
                               horizon=max(c.limit_horizon, context.period))
        self.robot = robot
        self.n_feet = len(tasks.of_kind("contact"))
        self.build_layout()
        self.solver = make_solver(c)
        self.solver2 = make_solver(c, level2=True) if c.levels == 2 else None
        self.kkt = KKTSolver()                       # the equality shortcut and fallback 2
        self.tau_prev = np.zeros(robot.nj)
        self.plant_tau_max = np.array(context.torque_limits)   # what the motors give (inf: unlimited)
        self.diagnostics_layout = {"foot_wrench_ref": 6 * self.n_feet, "hand_force_ref": self.layout.nh3,
                                   **dict.fromkeys(DIAGNOSTIC_SCALARS, 0)}

    def build_layout(self) -> None:
        """The layout and workspace of the tasks' current membership (``structure_version``)."""
        self.layout = make_layout(self.robot, self.tasks, self.config)
        self.workspace = QPWorkspace(self.layout, self.config, self.tasks)

    # -- one solve with the fallbacks ------------------------------------------------------------
    def _accept(self, p: QPProblem, res: QPResult) -> bool:
        if not (res.ok and res.x is not None and math.isfinite(res.x.sum())):   # NaN/inf anywhere
            return False
        residual = res.primal_residual if res.primal_residual is not None else p.violation(res.x)
        return residual <= self.config.feasibility_tol

    def _shortcut(self, p: QPProblem, out: StepSolve) -> np.ndarray | None:
        """The optimum subject to the equalities alone (one KKT factorisation) when it meets
        every inequality — then it is the QP's optimum (KKT with zero inequality multipliers)."""
        t0 = time.perf_counter()
        x = solve_equality(p, self.kkt)
        ok = math.isfinite(x.sum()) and p.inequality_violation(x) <= self.config.feasibility_tol
        out.solve_s += time.perf_counter() - t0
        out.shortcut = ok
        return x if ok else None

    def solve(self, p: QPProblem) -> StepSolve:
        """Solve one step's QP with the fallbacks (see the module docstring).

        ``equality_shortcut``: :meth:`_shortcut` first (with ``levels = 2``, for the first
        level); otherwise the solver runs. With ``levels = 2`` a failed second level keeps the
        first level's solution (the posture is not refined that step) and is counted apart.
        """
        c = self.config
        out = StepSolve()
        if c.equality_shortcut and c.levels == 1:
            x = self._shortcut(p, out)
            if x is not None:
                out.x = x
                return out
        if c.levels == 2:
            level1 = p.level == 1
            p1 = p.with_levels(level1)
            x1 = self._shortcut(p1, out) if c.equality_shortcut else None
            r1 = (QPResult(x1, True, "shortcut", 0, 0.0) if x1 is not None
                  else out.add(self.solver.solve(p1, "level1")))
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
        x = solve_equality(p, self.kkt)                                  # fallback 2
        out.solve_s += time.perf_counter() - t0
        out.x, out.fallback = (x, 2) if math.isfinite(x.sum()) else (None, 3)   # 3: hold
        return out

    def compute(self, state, t: float) -> Command:
        t0 = time.perf_counter()
        if self.tasks.structure_version != self.layout.version:      # a contact or swing task came or went
            self.build_layout()
        p = build_qp(state, self.tasks, self.layout, self.config, self.limits, self.workspace)
        t_build = time.perf_counter() - t0
        step = self.solve(p)
        x, fallback = step.x, step.fallback
        lay = self.layout
        if x is None:                                     # previous torques (zero at the start)
            tau = self.tau_prev
            lam = np.zeros(6 * self.n_feet)
            f_h = np.zeros(lay.nh3)
        else:
            tau = p.torques(x)
            if fallback in (1, 2):        # solved without (Q3): the plant's bounds kept by clipping
                tau = np.clip(tau, -self.plant_tau_max, self.plant_tau_max)
            lam = x[lay.lam]
            if lay.nf != self.n_feet:                     # inactive soles: exactly 0
                full = np.zeros((self.n_feet, 6))
                full[lay.feet] = lam.reshape(-1, 6)
                lam = full.reshape(-1)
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
