"""Settings of the ``qp`` controller (``[controllers.qp]``) and the names of its solver paths."""

from __future__ import annotations

from dataclasses import dataclass

from wbc.controller import log, setting

PROXSUITE = "proxsuite"
FALLBACKS = ("none", "relaxed", "equality", "hold")    # diag qp_fallback = index in this tuple


@dataclass(frozen=True)
class QPConfig:
    """Controller settings (``[controllers.qp]`` of a scenario). Task gains, weights and
    priorities live in the tasks (``[tasks.*]``)."""

    solver: str = setting(PROXSUITE)   # "proxsuite" (direct, warm-started) or a qpsolvers back end name
    levels: int = setting(1, choices=(1, 2))  # 1 = weighted, 2 = strict priorities (Q9)
    level_band: float = setting(1e-4, gt=0.0)  # levels = 2: level-1 task rows held within ± this [task units]
    reg_acc: float = setting(1e-6, gt=0.0, tune=log(1e-8, 1e-4))  # ε_a on ‖v̇‖²
    reg_force: float = setting(1e-4, gt=0.0, tune=log(1e-6, 1e-2))  # ε_f on ‖[λ; f_h]‖² (sets the internal foot forces)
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
    equality_shortcut: bool = setting(True)  # levels = 1: try the equality-constrained optimum first
    polish: bool = setting(True)  # proxsuite: replace x by the exact (LAPACK) optimum on its active set

