"""Contacts that change during a run, at the controller level (no simulation): every registered
controller follows a lifted foot — the lifted sole's wrench exactly 0, the weight carried by the
other — after the task set's membership changed under it; the QP's layout, its normal-force
bound ramped by ``load`` and its dynamics with one sole."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import context_of, scenario_tasks, scenario_variant, shipped_controllers
from wbc import controller as registry
from wbc.errors import PluginLoadError
from wbc.model import Robot
from wbc.sim.runner import frozen

PHASES = [{"kind": "unload", "start": 0.05, "end": 0.1},
          {"kind": "swing", "start": 0.1, "end": 0.5, "target": [0.0, 0.0, 0.0], "apex": 0.01},
          {"kind": "load", "start": 0.5, "end": 0.6}]


def _lift_right(raw, force_max=None):
    raw["duration"] = 1.0
    raw["feet"]["mode"] = "contact"
    raw["contacts"] = {"right_foot": {"phases": PHASES}}
    if force_max is not None:
        raw["contacts"]["force_max"] = force_max


@pytest.fixture(scope="module")
def hoap2():
    return Robot("hoap2")


def _reset(name, robot, sc):
    try:
        ctrl = registry.create(name)
    except PluginLoadError as exc:
        pytest.skip(f"{name} is not installed here: {exc}")
    sc, q0, tasks = scenario_tasks(robot, sc)
    ctrl.reset(context_of(robot, tasks), tasks, frozen(sc.controller_config(name)))
    return ctrl, tasks, robot.update(q0, np.zeros(robot.nv), 0.0)


@pytest.mark.parametrize("name", shipped_controllers())
def test_every_controller_follows_a_lifted_foot(hoap2, name):
    """Reset with both feet down, then the right foot unloads and swings: in swing its wrench is
    exactly 0 and the left sole carries the weight (Σ f_z within 15 % of m g at rest); back in
    stance both carry it again."""
    sc = scenario_variant("stand", _lift_right)
    ctrl, tasks, state = _reset(name, hoap2, sc)
    weight = hoap2.mass * 9.81
    versions = []
    for t, lifted in ((0.0, False), (0.07, False), (0.2, True), (0.3, True), (0.7, False)):
        tasks.update(t, state)
        versions.append(tasks.structure_version)
        cmd = ctrl.compute(state, t)
        assert np.isfinite(cmd.tau).all()
        lam = np.asarray(cmd.diagnostics["foot_wrench_ref"], dtype=float).reshape(-1, 6)
        assert lam.shape == (2, 6)
        if lifted:
            assert not lam[0].any(), lam[0]
            assert lam[1, 2] == pytest.approx(weight, rel=0.15)
        else:
            assert lam[:, 2].sum() == pytest.approx(weight, rel=0.15)
    assert versions[0] == versions[1] < versions[2] == versions[3] < versions[4]


def test_qp_one_sole_dynamics_and_the_ramped_normal_bound(hoap2):
    """qp in swing: one sole's wrench variables only, and its solution meets the base rows of
    the dynamics M v̇ + h = J_Lᵀ λ_L (the lifted sole contributes nothing); during the unload the
    right sole's normal force is held under load · force_max (force_max 40 N < the weight)."""
    sc = scenario_variant("stand", lambda raw: _lift_right(raw, force_max=40.0))
    ctrl, tasks, state = _reset("qp", hoap2, sc)
    tasks.update(0.3, state)
    ctrl.compute(state, 0.3)
    lay, p = ctrl.layout, ctrl.workspace.problem
    assert lay.nf == 1 and list(lay.feet) == [1] and lay.n == hoap2.nv + 6
    x = ctrl.solve(p).x
    vdot, lam = x[lay.acc], x[lay.lam]
    base = state.M[:6] @ vdot + state.nle[:6] - state.foot_jac[1][:, :6].T @ lam
    hands = tasks.stacked("hand")
    base -= (hands.J.T @ (hands.S * hands.force_on_robot_ref))[:6]
    np.testing.assert_allclose(base, 0.0, atol=1e-6)
    right = tasks["right_foot"]
    for t in (0.0625, 0.075, 0.0875):
        tasks.update(t, state)
        cmd = ctrl.compute(state, t)
        fz = cmd.diagnostics["foot_wrench_ref"][2]
        assert right.load == pytest.approx(1.0 - (t - 0.05) / 0.05)
        assert fz <= right.load * 40.0 + 1e-6, (t, fz)
    assert fz == pytest.approx(right.load * 40.0, abs=1e-5)      # it binds: in stance each sole carries ~31 N
