"""QP inverse-dynamics controller: the problem (no solver), its solutions at random states, the
back ends, the fallbacks, and closed-loop runs that force infeasibility."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc.controllers.qp import (
    FALLBACKS,
    ProxsuiteDirect,
    QPController,
    QPLimits,
    QpsolversBackend,
    build_qp,
    joint_acceleration_bounds,
)
from tests.conftest import context_of, random_states, scenario_tasks, scenario_variant, tasks_at
from wbc.errors import ConfigError
from wbc.tasks.contact_wrench import foot_support
from wbc.sim.runner import Run

TOL = 1e-6          # constraint tolerance of a solved problem (solver eps_abs = 1e-9 here)


@pytest.fixture(scope="module")
def setup(robot):
    sc, q0, tasks = scenario_tasks(robot, "paper-wipe")
    ctrl = QPController()
    ctrl.reset(context_of(robot, tasks), tasks, {})
    return sc, q0, tasks, ctrl


def operating_states(robot, q0, n, seed):
    """Random states of the operating region: the conftest's random (q, v) drawn 20 % of the way
    from the paper-wipe posture (pin.interpolate), velocities scaled alike and made consistent
    with the welded feet (J_F v = 0). Far from it (robot on its side, joints at their limits,
    feet moving at 1 m/s) the contact constraints can be infeasible — a different test."""
    for q, v in random_states(robot, n, seed=seed):
        q = pin.interpolate(robot.model, q0, q, 0.2)
        J = np.vstack(robot.update(q, v).foot_jac)
        v = 0.2 * (v - np.linalg.pinv(J) @ (J @ v))
        yield q, v


def _problem(robot, tasks, ctrl, q, v, rng, t=1.3, config=None):
    state = robot.update(q, v, t)
    tasks.set_measured_forces(np.array([[rng.uniform(0, 3), 0, 0], [0, 0, 0]]))
    tasks.update(t, state)
    return state, build_qp(state, tasks, ctrl.layout, config or ctrl.config, ctrl.limits)


def _cases(robot, setup, n=20, seed=11):
    _, q0, tasks, ctrl = setup
    rng = np.random.default_rng(seed)
    for q, v in operating_states(robot, q0, n, seed):
        state, p = _problem(robot, tasks, ctrl, q, v, rng)
        yield q, v, state, p


def _tight():
    return ProxsuiteDirect(eps_abs=1e-9, max_iter=2000)


def _solve(p, solver=None):
    res = (solver or _tight()).solve(p, "test")
    assert res.ok, res.status
    return res


# -- the problem, without a solver ---------------------------------------------------------------
def test_dynamics_rows_are_the_equations_of_motion(robot, setup):
    """For any x: A[base] x − b[base] = base rows of M v̇ + h − J_Fᵀλ − J_Hfᵀf_h (Pinocchio RNEA),
    τ(x) = link rows of the same, A[foot] x − b[foot] = J_F v̇ + J̇_F v − a_ref (frame accelerations)."""
    _, _, tasks, ctrl = setup
    lay = ctrl.layout
    data = robot.model.createData()
    rng = np.random.default_rng(1)
    for q, v, state, p in _cases(robot, setup, n=10, seed=1):
        x = rng.normal(size=p.n)
        vdot, lam = x[lay.acc], x[lay.lam]
        f_h = np.zeros(lay.nh3)
        f_h[lay.fa_rows] = x[lay.fh]
        gen = pin.rnea(robot.model, data, q, v, vdot) - tasks.stacked("contact").J.T @ lam \
            - tasks.stacked("hand").J.T @ f_h
        np.testing.assert_allclose(p.A[lay.base_eq] @ x - p.b[lay.base_eq], gen[:6], atol=1e-9)
        np.testing.assert_allclose(p.torques(x), gen[6:], atol=1e-9)
        pin.forwardKinematics(robot.model, data, q, v, vdot)
        acc = np.concatenate([pin.getFrameClassicalAcceleration(
            robot.model, data, f, pin.LOCAL_WORLD_ALIGNED).vector
            for f in robot.foot_fids])
        np.testing.assert_allclose(p.A[lay.foot_eq] @ x - p.b[lay.foot_eq], acc - tasks.stacked("contact").acc_ref,
                                   atol=1e-9)


def test_cost_is_the_weighted_task_rows(robot, setup):
    """The structured H, g of build_qp (into a reused workspace, as in closed loop) equal
    Tᵀ diag(w) T + diag(reg) and −Tᵀ diag(w) r, and the task rows are the Jacobians of (Q8)."""
    _, _, tasks, ctrl = setup
    lay = ctrl.layout
    rng = np.random.default_rng(19)
    for q, v, state, _ in _cases(robot, setup, n=5, seed=19):
        p = build_qp(state, tasks, lay, ctrl.config, ctrl.limits, ctrl.workspace)
        WT = p.w[:, None] * p.T
        np.testing.assert_allclose(p.H, p.T.T @ WT + np.diag(p.reg), atol=1e-9, rtol=1e-12)
        np.testing.assert_allclose(p.g, -(WT.T @ p.r), atol=1e-9, rtol=1e-12)
        x = rng.normal(size=p.n)
        vdot = x[lay.acc]
        e = p.T @ x - p.r
        hand = tasks.stacked("hand").J @ vdot + tasks.stacked("hand").drift
        S = tasks.stacked("hand").S
        want = S * (-tasks.stacked("hand").force_damping * tasks.stacked("hand").velocity) + (1 - S) * tasks.stacked("hand").acc_ref
        np.testing.assert_allclose(e[:6], hand - want, atol=1e-9)
        np.testing.assert_allclose(e[6:9], state.J_com @ vdot + state.com_drift - tasks["com"].acc_ref,
                                   atol=1e-9)
        ldot = state.A_G[3:] @ vdot + (state.dA_G @ state.v)[3:]
        np.testing.assert_allclose(e[9:12], ldot - tasks["momentum"].acc_ref[3:], atol=1e-9)
        np.testing.assert_allclose(e[12], x[lay.fh][0] + tasks.stacked("hand").force_ref[0], atol=1e-9)
        np.testing.assert_allclose(e[13:], vdot[6:] - tasks["posture"].acc_ref, atol=1e-9)


def test_contact_rows_are_the_cone_the_sole_and_the_normal_force(robot, setup):
    """The QP's contact rows on random world wrenches of a tilted sole hold exactly when |f_t| is
    inside the inscribed polygon (facets on the axes), the CoP inside the sole
    (wbc.tasks.contact_wrench.foot_support margin ≥ 0) and f_z ≥ f_min."""
    tasks = setup[2]
    foot = tasks.of_kind("contact")[0]
    n_fac = 6
    K = foot.wrench_constraints(n_fac, 0.0, 0.0, 2.0)
    rng = np.random.default_rng(2)
    R = pin.rpy.rpyToMatrix(*rng.normal(scale=0.3, size=3))          # a tilted sole
    apothem = foot.mu * np.cos(np.pi / n_fac)
    phi = 2 * np.pi * np.arange(n_fac) / n_fac
    seen = set()
    for _ in range(2000):
        w_loc = np.concatenate([rng.normal(size=2) * 10, [rng.uniform(-5, 40)], rng.normal(size=3)])
        w_world = np.concatenate([R @ w_loc[:3], R @ w_loc[3:]])
        ok = bool(np.all(K.world_rows(R) @ w_world <= K.d + 1e-12))
        f = w_loc[:3]
        in_cone = np.all(np.cos(phi) * f[0] + np.sin(phi) * f[1] <= apothem * f[2])
        margin, _ = foot_support(w_world, R, foot.half_size)
        assert ok == bool(in_cone and f[2] >= 2.0 and margin >= 0)
        seen.add(ok)
    assert seen == {True, False}


def test_joint_bounds_look_one_step_ahead():
    lo, hi = np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0])
    lim = QPLimits(tau_max=np.ones(3), q_lo=lo, q_hi=hi, v_max=np.full(3, 2.0), horizon=0.05)
    rng = np.random.default_rng(3)
    for _ in range(500):
        th, dth = rng.uniform(-1, 1, 3), rng.normal(scale=3.0, size=3)
        lb, ub = joint_acceleration_bounds(th, dth, lim)
        out = np.empty((2, 3))
        joint_acceleration_bounds(th, dth, lim, out=out)
        np.testing.assert_array_equal(out, [lb, ub])
        assert np.all(lb <= ub)
        h = lim.horizon
        for a in (lb, ub):
            nxt = th + h * dth + 0.5 * h * h * a
            fast = np.abs(dth) > lim.v_max          # already too fast: only the position is bound
            stop_pos = (nxt <= hi + 1e-12) & (nxt >= lo - 1e-12)
            assert np.all(stop_pos)
            ok_vel = np.abs(dth + h * a) <= lim.v_max + 1e-9
            assert np.all(ok_vel | fast | (np.abs(th + h * dth) > 0.5))


def test_relaxed_problem_drops_torque_cop_and_joint_limits_only(robot, setup):
    _, _, p = next(iter(_cases(robot, setup, n=1)))[1:]
    lay = p.layout
    pr = p.relaxed()
    assert np.all(np.isinf(pr.l[lay.torque])) and np.all(np.isinf(pr.u[lay.torque]))
    assert np.all(np.isinf(pr.u[lay.cop]))
    assert np.all(np.isinf(pr.lb)) and np.all(np.isinf(pr.ub))
    for rows in (lay.friction, lay.normal):
        np.testing.assert_array_equal(pr.l[rows], p.l[rows])
        np.testing.assert_array_equal(pr.u[rows], p.u[rows])
    np.testing.assert_array_equal(pr.A, p.A)


# -- solutions at random states -----------------------------------------------------------------
def test_solution_satisfies_every_constraint_and_kkt(robot, setup):
    _, _, tasks, ctrl = setup
    lay = ctrl.layout
    for q, v, state, p in _cases(robot, setup):
        solver = _tight()
        res = _solve(p, solver)
        x = res.x
        y, z, z_box = solver.qps.multipliers("test")
        assert p.violation(x) < TOL
        # dynamics base rows and foot accelerations
        assert np.abs(p.A @ x - p.b).max() < TOL
        # friction cone (inscribed pyramid ⊂ cone), CoP and normal force, per foot
        for i, foot in enumerate(tasks.of_kind("contact")):
            w = x[lay.lam][6 * i:6 * i + 6]
            R = state.foot_rot[i]
            f = R.T @ w[:3]
            assert f[2] >= ctrl.config.min_normal_force - TOL
            assert np.hypot(f[0], f[1]) <= foot.mu * f[2] + TOL
            margin, _ = foot_support(w, R, foot.half_size)
            assert margin >= -TOL
        tau = p.torques(x)
        assert np.all(np.abs(tau) <= ctrl.limits.tau_max + TOL)
        # KKT: H x + g + Aᵀy + Cᵀz + z_box = 0; z > 0 only at an upper bound, z < 0 only at a lower
        stat = p.H @ x + p.g + p.A.T @ y + p.C.T @ z + z_box
        scale = 1.0 + np.abs(p.g).max()
        assert np.abs(stat).max() < 1e-6 * scale
        Cx = p.C @ x
        act = np.abs(z) > 1e-7
        at_u = np.abs(Cx - p.u) < 1e-6
        at_l = np.abs(Cx - p.l) < 1e-6
        assert np.all(~act | np.where(z > 0, at_u, at_l))
        act = np.abs(z_box) > 1e-7
        assert np.all(~act | np.where(z_box > 0, np.abs(x - p.ub) < 1e-6, np.abs(x - p.lb) < 1e-6))


def test_torques_reproduce_the_accelerations_in_forward_dynamics(robot, setup):
    """pin.forwardDynamics with the feet constrained (J_F v̇ = a_ref − J̇_F v), the QP torques and
    the hand force as a generalized force gives back the QP's v̇ and foot wrenches (1e-6)."""
    _, _, tasks, ctrl = setup
    lay = ctrl.layout
    data = robot.model.createData()
    for q, v, state, p in _cases(robot, setup, seed=12):
        x = _solve(p).x
        f_h = np.zeros(lay.nh3)
        f_h[lay.fa_rows] = x[lay.fh]
        tau_gen = np.concatenate([np.zeros(6), p.torques(x)]) + tasks.stacked("hand").J.T @ f_h
        gamma = tasks.stacked("contact").drift - tasks.stacked("contact").acc_ref
        vdot = pin.forwardDynamics(robot.model, data, q, v, tau_gen, tasks.stacked("contact").J, gamma, 0.0)
        np.testing.assert_allclose(vdot, x[lay.acc], atol=1e-6)
        np.testing.assert_allclose(data.lambda_c, x[lay.lam], atol=1e-6)


@pytest.mark.parametrize("other", ["proxqp", "daqp", "quadprog"])
def test_back_ends_agree(robot, setup, other):
    """proxsuite direct, qpsolvers' proxqp and another back end: one solution (strictly convex
    cost: ε_a, ε_f > 0) to 1e-5."""
    for _, _, _, p in _cases(robot, setup, n=8, seed=13):
        x_direct = _solve(p).x
        res = QpsolversBackend(other, eps_abs=1e-9, max_iter=2000).solve(p)
        assert res.ok, res.status
        np.testing.assert_allclose(res.x, x_direct, atol=1e-5, rtol=0)


def test_warm_started_updates_match_a_cold_solve(robot, setup):
    """The direct solver reuses one proxsuite object (update + warm start) along a trajectory of
    nearby states; each warm solution equals a fresh cold solve."""
    _, q0, tasks, ctrl = setup
    rng = np.random.default_rng(14)
    warm = ProxsuiteDirect(eps_abs=1e-9, max_iter=2000)
    q, v = next(operating_states(robot, q0, 1, 14))
    objects = set()
    for k in range(5):
        _, p = _problem(robot, tasks, ctrl, q, v, rng, t=1.0 + 0.001 * k)
        r_warm = warm.solve(p, "seq")
        assert r_warm.ok
        objects.add(id(warm.qps._qps["seq"][0]))
        np.testing.assert_allclose(r_warm.x, _solve(p).x, atol=1e-6)
        q = pin.integrate(robot.model, q, 1e-3 * v)
    assert len(objects) == 1                       # initialised once, then updated


def test_two_levels_are_strict(robot, setup):
    """levels = 2: the level-1 task cost equals its optimum alone; posture only refines it."""
    tasks = setup[2]
    c2 = QPController()
    c2.reset(context_of(robot, tasks), tasks, {"levels": 2, "eps_abs": 1e-9, "max_iter": 2000})
    for _, _, _, p in _cases(robot, setup, n=6, seed=15):
        level1 = p.level == 1
        x1 = _solve(p.with_levels(level1)).x
        step = c2.solve(p)
        x = step.x
        assert step.fallback == 0 and not step.level2_missed

        def cost(x, rows, p=p):
            e = p.T[rows] @ x - p.r[rows]
            return float(np.sum(p.w[rows] * e * e))
        band = c2.config.level_band
        assert np.abs(p.T[level1] @ (x - x1)).max() <= band + 1e-8      # level 1 held
        e1 = np.abs(p.T[level1] @ x1 - p.r[level1])
        slack = float(np.sum(p.w[level1] * (2 * e1 * band + band**2)))  # what the band can cost
        assert cost(x, level1) <= cost(x1, level1) + slack
        assert cost(x, ~level1) <= cost(x1, ~level1) + 1e-9                # posture only improves
        x_weighted = _solve(p).x                                           # levels = 1
        assert cost(x, level1) <= cost(x_weighted, level1) + slack


def test_equality_shortcut_is_the_qp_optimum_or_steps_aside(robot, setup):
    """equality_shortcut: where the equality-constrained optimum meets every inequality (near
    the posture) it is the QP solution (1e-5 of proxsuite's); where it does not (the operating
    states: friction, CoP, joint bounds bind), the solver runs and the result is feasible."""
    _, q0, tasks, _ = setup
    used = {True: 0, False: 0}
    near = [(pin.interpolate(robot.model, q0, q, 0.01), 0.01 * v) for q, v in random_states(robot, 3, 20)]
    states = [(q0, np.zeros(robot.nv)), *near, *operating_states(robot, q0, 4, 20)]
    for q, v in states:
        ctrl = QPController()
        ctrl.reset(context_of(robot, tasks), tasks, {"equality_shortcut": True, "eps_abs": 1e-9, "max_iter": 2000})
        rng = np.random.default_rng(20)
        _, p = _problem(robot, tasks, ctrl, q, v, rng, config=ctrl.config)
        step = ctrl.solve(p)
        assert step.fallback == 0
        used[step.shortcut] += 1
        # the reference: an exact active-set solve (proxsuite at 1e-9 leaves the internal
        # foot forces, whose curvature is only reg_force, loose by ~1e-3 N)
        ref = QpsolversBackend("quadprog").solve(p).x
        np.testing.assert_allclose(step.x, ref, atol=1e-5)
        assert p.violation(step.x) < 1e-5

        def f(x, p=p):
            return 0.5 * x @ p.H @ x + p.g @ x
        assert f(step.x) <= f(_solve(p).x) + 1e-9 * (1 + abs(f(ref)))
        if step.shortcut:
            assert step.iterations == 0
    assert used[True] > 0 and used[False] > 0


def test_polished_solutions_are_exact_and_reproducible(robot):
    """Operating states of torque-limits (torque, friction, CoP and joint bounds bind): the
    polished proxsuite solution (solver tolerance 1e-6) is the exact optimum — daqp's, an
    active-set solver, and proxsuite's at 1e-9 to 1e-8 — and bit-identical from two solver
    objects warm-started along different histories."""
    sc, q0, tasks = scenario_tasks(robot, "torque-limits")
    ctrl = QPController()
    ctrl.reset(context_of(robot, tasks), tasks, {})
    a, b = (ProxsuiteDirect(1e-6, 200, polish_tol=1e-5) for _ in range(2))
    rng = np.random.default_rng(21)
    active = 0
    for k, (q, v) in enumerate(operating_states(robot, q0, 8, 21)):
        _, p = _problem(robot, tasks, ctrl, q, v, rng)
        if k % 2:
            b.solve(p, "full")                                # b's warm start differs from a's
        xa, xb = a.solve(p, "full").x, b.solve(p, "full").x
        np.testing.assert_array_equal(xa, xb)
        np.testing.assert_allclose(xa, QpsolversBackend("daqp", eps_abs=1e-12).solve(p).x, atol=1e-8, rtol=0)
        np.testing.assert_allclose(xa, _solve(p).x, atol=1e-8, rtol=0)
        assert p.violation(xa) < 1e-9
        Cx = p.C @ xa
        active += int(np.sum(np.minimum(p.u - Cx, Cx - p.l) < 1e-9))
    assert a.polished == 8 and a.unpolished == 0 and active > 8


# -- failures ------------------------------------------------------------------------------------
def test_infeasible_problem_is_detected_and_falls_back(robot, setup):
    """Torque limits of 0.01 N·m cannot hold the robot up: the full QP fails, the relaxed one
    (no torque limits) is used and reported, its torques clipped to the plant's limits (9 N·m),
    not to the controller's tighter setting."""
    _, _, tasks, _ = setup
    ctrl = QPController()
    ctrl.reset(context_of(robot, tasks), tasks, {"torque_limit": 0.01})
    rng = np.random.default_rng(16)
    for q, v in operating_states(robot, setup[1], 3, 16):
        state, p = _problem(robot, tasks, ctrl, q, v, rng)
        assert not ctrl._accept(p, ctrl.solver.solve(p, "probe"))
        cmd = ctrl.compute(state, 1.3)
        d = cmd.diagnostics
        assert FALLBACKS[int(d["qp_fallback"])] == "relaxed"
        assert d["qp_failure_count"] == 1 and d["qp_relaxed_count"] == 1
        assert np.all(np.isfinite(cmd.tau)) and np.abs(cmd.tau).max() > 0.01
        assert np.all(np.abs(cmd.tau) <= ctrl.plant_tau_max) and ctrl.plant_tau_max.max() == 9.0


@pytest.mark.slow
def test_non_finite_input_ends_in_held_torques(robot, setup):
    """A NaN in the state: no solver result is finite, the previous torques are applied."""
    _, q0, tasks, _ = setup
    ctrl = QPController()
    ctrl.reset(context_of(robot, tasks), tasks, {})
    rng = np.random.default_rng(17)
    q, v = next(operating_states(robot, q0, 1, 17))
    state, _ = _problem(robot, tasks, ctrl, q, v, rng)
    tau_ok = ctrl.compute(state, 1.3).tau
    v_bad = v.copy()
    v_bad[7] = np.nan                               # a non-finite measured joint velocity
    bad = tasks_at(robot, tasks, q, v_bad, rng)
    assert not np.isfinite(tasks.stacked("hand").acc_ref).all()
    cmd = ctrl.compute(bad, 1.3)
    assert FALLBACKS[int(cmd.diagnostics["qp_fallback"])] == "hold"
    np.testing.assert_array_equal(cmd.tau, tau_ok)
    state, _ = _problem(robot, tasks, ctrl, q, v, np.random.default_rng(17))   # clean again: recovers
    cmd = ctrl.compute(state, 1.3)
    assert FALLBACKS[int(cmd.diagnostics["qp_fallback"])] == "none"
    np.testing.assert_allclose(cmd.tau, tau_ok, atol=1e-5)


def test_forced_infeasibility_is_survived_for_a_whole_run():
    """The controller's torque limit near zero (the plant keeps its 9 N·m): every step's QP is
    infeasible; the run completes on the relaxed problem and the summary counts every failure."""
    def mutate(raw):
        raw["duration"] = 0.3
        raw["controllers"] = {"qp": {"torque_limit": 0.01, "max_iter": 30}}
    r = Run(scenario_variant("stand", mutate), "qp").execute()
    assert r.status == "ok" and r.t_end == pytest.approx(0.3)
    n_steps = len(r.log)
    assert r.summary["qp_failure_count"] == n_steps
    assert r.summary["qp_relaxed_count"] == n_steps
    assert r.summary["qp_hold_count"] == 0
    assert r.summary["com_err_max"] < 1e-3


@pytest.mark.slow
def test_forced_infeasibility_paper_wipe_completes():
    """The whole paper-wipe with the QP's torque limit at 0.01 N·m: every step fails, the relaxed
    problem carries the run, which still tracks (the relaxed QP is the nominal one without limits)."""
    def mutate(raw):
        raw["controllers"] = {"qp": {"torque_limit": 0.01, "max_iter": 10}}
    r = Run(scenario_variant("paper-wipe", mutate), "qp").execute()
    assert r.status == "ok"
    assert r.summary["qp_failure_count"] == len(r.log)
    assert r.summary["qp_hold_count"] == 0
    assert r.summary["right_hand.force_err_rms_task"] < 0.3


def test_config_errors_name_the_key(robot, setup):
    _, _, tasks, _ = setup
    for cfg, key in (({"solver": "nope"}, "solver"), ({"levels": 3}, "levels"),
                     ({"friction_facets": 3}, "friction_facets"), ({"w_com": -1.0}, "w_com"),
                     ({"reg_acc": 0.0}, "reg_acc"), ({"unknown": 1}, "unknown")):
        with pytest.raises(ConfigError, match=key):
            QPController().reset(context_of(robot, tasks), tasks, cfg)
    with pytest.raises(ConfigError, match="daqp"):            # the message lists the back ends
        QPController().reset(context_of(robot, tasks), tasks, {"solver": "nope"})


def test_hand_force_fixed_or_tracked(robot, setup):
    """hand_force_variables = false: f_h sits at its reference inside the dynamics rows (RNEA
    check). As variables, f_h approaches that reference as w_force grows, and so do the torques."""
    _, q0, tasks, _ = setup
    data = robot.model.createData()
    c_fixed = QPController()
    c_fixed.reset(context_of(robot, tasks), tasks, {"hand_force_variables": False})
    weights = (1e2, 1e4, 1e6)
    c_var, t_var = {}, {}
    for w in weights:
        mutate = lambda raw, w=w: raw["tasks"]["hands"]["right_hand"].update(force_weight=w)  # noqa: E731
        t_var[w] = scenario_tasks(robot, scenario_variant("paper-wipe", mutate))[2]
        c_var[w] = QPController()
        c_var[w].reset(context_of(robot, t_var[w]), t_var[w], {})
    rng = np.random.default_rng(18)
    for q, v in operating_states(robot, q0, 4, 18):
        state, p_f = _problem(robot, tasks, c_fixed, q, v, rng)
        lay = p_f.layout
        assert lay.n_fa == 0 and p_f.n == robot.nv + 12
        x = rng.normal(size=p_f.n)
        f_ref = tasks.stacked("hand").force_on_robot_ref
        gen = pin.rnea(robot.model, data, q, v, x[lay.acc]) - tasks.stacked("contact").J.T @ x[lay.lam] \
            - tasks.stacked("hand").J.T @ f_ref
        np.testing.assert_allclose(p_f.A[lay.base_eq] @ x - p_f.b[lay.base_eq], gen[:6], atol=1e-9)
        np.testing.assert_allclose(p_f.torques(x), gen[6:], atol=1e-9)
        tau_f = p_f.torques(_solve(p_f).x)
        dev, dtau = [], []
        for w in weights:
            t_var[w].set_measured_forces([h.force_measured for h in tasks.of_kind("hand")])
            t_var[w].update(1.3, state)
            p_v = build_qp(state, t_var[w], c_var[w].layout, c_var[w].config, c_var[w].limits)
            x_v = _solve(p_v).x
            dev.append(np.abs(x_v[p_v.layout.fh] - f_ref[p_v.layout.fa_rows]).max())
            dtau.append(np.abs(p_v.torques(x_v) - tau_f).max())
        assert dev[0] >= dev[1] >= dev[2] and dtau[0] >= dtau[2]
        assert dev[2] < 0.1 * max(dev[0], 1e-3) + 1e-6


def test_trunk_task_adds_its_weighted_rows(robot):
    """A scenario's trunk task enters the cost (Q8) after the momentum rows with its weight, with no
    change to the controller; levels = 2 keeps it in level 1 (priority 2 < the posture's 3)."""
    def mutate(raw):
        raw["tasks"]["trunk"] = {"offset": [0.0, 0.03, 0.0], "weight": [1.0, 2.0, 3.0]}
    sc, q0, tasks = scenario_tasks(robot, scenario_variant("paper-wipe", mutate))
    ctrl = QPController()
    ctrl.reset(context_of(robot, tasks), tasks, {"levels": 2})
    rows = slice(12, 15)                           # hands 6, CoM 3, angular momentum 3, then the trunk
    assert [b.name for b in ctrl.workspace.cost.blocks][:4] == ["right_hand+left_hand", "com", "momentum", "trunk"]
    rng = np.random.default_rng(25)
    for q, v in operating_states(robot, q0, 3, 25):
        state, p = _problem(robot, tasks, ctrl, q, v, rng)
        x = rng.normal(size=p.n)
        e = p.T @ x - p.r
        trunk = tasks["trunk"]
        np.testing.assert_allclose(e[rows], state.R_base @ x[3:6] - trunk.acc_ref, atol=1e-12)
        np.testing.assert_array_equal(p.w[rows], [1.0, 2.0, 3.0])
        assert np.all(p.level[rows] == 1) and np.all(p.level[-robot.nj:] == 2)
        assert len(p.r) == 6 + 3 + 3 + 3 + 1 + robot.nj
        assert ctrl.compute(state, 1.3).diagnostics["qp_fallback"] == 0


def test_zero_weight_rows_are_left_out(robot):
    """A task row of weight 0 costs nothing: it is not a cost row; the others keep their values."""
    def mutate(raw):
        raw["tasks"]["hands"]["left_hand"]["weight"] = [1e4, 0.0, 2e4]
    sc, q0, tasks = scenario_tasks(robot, scenario_variant("paper-wipe", mutate))
    ctrl = QPController()
    ctrl.reset(context_of(robot, tasks), tasks, {})
    assert [b.name for b in ctrl.workspace.cost.blocks][:2] == ["right_hand", "left_hand"]
    rng = np.random.default_rng(26)
    for q, v in operating_states(robot, q0, 3, 26):
        state, p = _problem(robot, tasks, ctrl, q, v, rng)
        assert len(p.r) == 5 + 3 + 3 + 1 + robot.nj
        x = rng.normal(size=p.n)
        e = p.T @ x - p.r
        left = tasks["left_hand"]
        np.testing.assert_allclose(e[3:5], (left.J @ x[:robot.nv] + left.drift - left.acc_ref)[[0, 2]], atol=1e-9)
        np.testing.assert_array_equal(p.w[3:5], [1e4, 2e4])


def test_equality_solves_in_two_threads_equal_one_thread_alone(robot, setup):
    """The KKT solves (fallback 2, the equality shortcut, the polish) keep their LAPACK buffer per
    solver, not per process: two threads solving problems of one size at once get, bit for bit,
    what each gets alone."""
    import sys
    import threading

    from wbc.controllers.qp.solvers import solve_equality

    problems = [p for *_, p in _cases(robot, setup, n=4, seed=31)]
    alone = [solve_equality(p) for p in problems]
    got: dict[int, list] = {0: [], 1: []}

    def work(k):
        for _ in range(150):
            got[k].append([solve_equality(p) for p in problems[k::2]])

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)                  # switch threads between the buffer fill and the solve
    try:
        threads = [threading.Thread(target=work, args=(k,)) for k in (0, 1)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
    finally:
        sys.setswitchinterval(interval)
    for k in (0, 1):
        for xs in got[k]:
            for x, ref in zip(xs, alone[k::2]):
                np.testing.assert_array_equal(x, ref)
