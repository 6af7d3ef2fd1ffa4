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
  (Q2) foot accelerations: ``J_F v̇ + J̇_F v = a_F,ref`` (the contact tasks' ``acc_ref``; 0 for fixed feet)
  (Q3) torques from the link rows, ``τ = M_l· v̇ + h_l − J_F,lᵀλ − J_Hf,lᵀ f_h``, with ``|τ| ≤ τ_max``
  (Q4)-(Q6) each sole's wrench rows ``C w ≤ d`` on ``w = [Rᵀf; Rᵀm]`` (sole frame), from its
       contact task (:mod:`wbc.tasks.contact_wrench`, rows in newtons):
  (Q4) friction pyramid, ``n`` facets inscribed in the Coulomb cone, facet normals on the axes:
       ``(cos φ_k f_x + sin φ_k f_y) / (μ cos(π/n)) ≤ f_z``, ``φ_k = 2πk/n``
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
Fallbacks 1 and 2 solve without the torque bounds (Q3): their torques are clipped to the plant's
limits (the context's ``torque_limits``: the scenario's or the MJCF ctrlrange × gear; a tighter
``torque_limit`` setting of the controller binds only in the QP), so no step commands more than
the motors give (such steps are counted, as ``qp_relaxed_count`` and ``qp_equality_count``). The active-set polish and the equality shortcut are accepted only when
every constraint (equalities included) holds to ``feasibility_tol``; a polish that misses keeps
the solver's own answer, so these paths never fail a step the plain solve would pass. With ``levels = 2`` a failed second level keeps the level-1 solution and is
counted as ``qp_level2_failure_count``. Diagnostics also give ``qp_iter`` (solver iterations of
the step), ``qp_solve_us`` (solver calls incl. fallbacks, shortcut and polish) and
``qp_build_us`` [µs].

Speed and reproducibility (the defaults; measurements in results/README.md, "`qp` step"):

* ``equality_shortcut = true`` first solves the QP with its equalities only (one LAPACK ``sysv``
  of the KKT system, 57 × 57 for HOAP-2) and keeps that x when it satisfies every inequality —
  it is then the optimum, the KKT conditions holding with zero inequality multipliers;
  otherwise the solver runs as above (with ``levels = 2``: for the first level). Counted as
  ``qp_shortcut_count``.
* ``polish = true``: a proxsuite solution is replaced by the exact optimum on its active set
  (:func:`~wbc.controllers.qp.solvers.polish`: held rows as equalities, held bounds fixed, one
  ``sysv``) whenever that is a KKT point.
* Why: proxsuite is not bit-reproducible — the same problem gives last-bit differences from one
  solver object to the next (the alignment of its buffers picks the SIMD summation order), and
  the closed loop amplifies them. Both paths above depend on the problem only (LAPACK,
  single-threaded, a KKT buffer per solver object): the same run twice gives identical
  summaries. A step that keeps an unpolished proxsuite x (an active set that is not a KKT point
  at ``feasibility_tol``) is reproducible only to the solver's last bits.
* With ``levels = 2`` the first level alone (no posture, curvature ε_a = 1e-6 in the
  self-motion) can reach proxsuite's ``max_iter``; its equality shortcut removes those steps.
* Against ``equality_shortcut = polish = false`` the numbers change within proxsuite's
  tolerance (``eps_abs``): the shortcut and the polish are the optimum the solver approximates;
  qpsolvers back ends take the shortcut too.

Weights (the tasks' defaults, measured on paper-wipe; docs/tasks.md): the smallest singular
value of the stacked task Jacobian on the contact null space is ≈ 5e-3, so task weights of 1e4
against ε_a = 1e-6 and a posture weight of 1e-2 keep the regularisation and the posture from
pulling the tasks; ε_f = 1e-4 fixes the internal foot forces well enough that back ends agree
to ~1e-6 (with 1e-6 they differed by 1e-3 N at solver tolerance 1e-9); the angular-momentum weight
1e2 lets the posture restore the configuration that a zero angular momentum alone does not hold;
the hand force weight 1e6 because 1 N on the hand is worth ~10 m/s²
of hand acceleration (hand inertia ~0.1 kg). The QP keeps its posture task after the task ends
and does not use the eq. (13) switch of ``rns``.

Modules: :mod:`~wbc.controllers.qp.config` (settings), :mod:`~wbc.controllers.qp.layout` (sizes, index
maps, contact rows (Q4)-(Q6), bounds (Q3)/(Q7)), :mod:`~wbc.controllers.qp.problem` (the pure build
(Q1)-(Q8) and the fallback/priority variants), :mod:`~wbc.controllers.qp.cost` (the cost rows (Q8)
from the tasks), :mod:`~wbc.controllers.qp.solvers` (back ends, the proxsuite warm-start wrapper
shared with ``rns-ns``, the KKT solves) and
:mod:`~wbc.controllers.qp.controller` (the fallback chain and the torques).
"""

from __future__ import annotations

from wbc.controllers.qp.config import FALLBACKS, PROXSUITE, QPConfig
from wbc.controllers.qp.controller import QPController, StepSolve
from wbc.controllers.qp.layout import QPLayout, QPLimits, make_layout
from wbc.controllers.qp.problem import QPProblem, QPWorkspace, build_qp, joint_acceleration_bounds
from wbc.controllers.qp.solvers import (
    KKTSolver,
    ProxsuiteDirect,
    QPResult,
    QpsolversBackend,
    WarmProxsuite,
    make_solver,
    solve_equality,
)

__all__ = ["FALLBACKS", "KKTSolver", "PROXSUITE", "ProxsuiteDirect", "QPConfig", "QPController", "QPLayout", "QPLimits",
           "QPProblem", "QPResult", "QPWorkspace", "QpsolversBackend", "StepSolve", "WarmProxsuite", "build_qp",
           "joint_acceleration_bounds", "make_layout", "make_solver", "solve_equality"]
