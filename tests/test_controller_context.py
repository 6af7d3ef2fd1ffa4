"""The controller context: built once from the scenario (period, the plant's torque limits,
gravity, q0, the compiled MJCF), and all a controller needs besides its tasks — the shipped
controllers reset and step with a task set that no longer carries its scenario."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from tests.conftest import scenario_tasks
from wbc import controller as registry
from wbc.controller import ControllerContext
from wbc.model.actuators import torque_limits
from wbc.scenario import load_scenario


def test_context_is_the_scenario_and_the_plant(robot):
    sc = load_scenario("torque-limits")
    q0 = robot.configuration(sc.initial.joints)
    ctx = ControllerContext.of(sc, robot, q0)
    assert ctx.period == pytest.approx(sc.dt * sc.control_every)
    assert sc.torque_limit == 1.3
    np.testing.assert_array_equal(ctx.torque_limits, torque_limits(robot, 1.3))
    np.testing.assert_array_equal(ctx.gravity, [0.0, 0.0, -9.81])
    np.testing.assert_array_equal(ctx.q0, q0)
    assert isinstance(ctx.mj_model, mujoco.MjModel) and ctx.mj_model.nu == robot.nj
    assert ctx.source == sc.source
    with pytest.raises(ValueError):
        ctx.torque_limits[0] = 0.0                      # read-only: shared with the controller
    plain = ControllerContext.of(load_scenario("paper-wipe"), robot, q0)
    assert np.all(plain.torque_limits > 1.3)           # the MJCF ctrlrange × gear otherwise


@pytest.mark.parametrize("name", ["pd-hold", "rns", "rns-ns", "osc", "qp"])
def test_controllers_need_only_the_context(robot, name):
    """No controller reads the scenario through its tasks: with ``tasks.scenario`` gone they reset
    and compute; qp's torque and joint-limit horizon come from the context."""
    sc, q0, tasks = scenario_tasks(robot, "torque-limits")
    del tasks.scenario
    ctx = dataclasses.replace(ControllerContext.of(sc, robot, q0), period=0.08)
    ctrl = registry.create(name)
    ctrl.reset(ctx, tasks, {})
    state = robot.update(q0, np.zeros(robot.nv), 0.0)
    tasks.update(0.0, state)
    cmd = ctrl.compute(state, 0.0)
    assert cmd.tau.shape == (robot.nj,) and np.all(np.isfinite(cmd.tau))
    if name == "qp":
        np.testing.assert_array_equal(ctrl.limits.tau_max, ctx.torque_limits)
        assert ctrl.limits.horizon == 0.08                # max(limit_horizon 0.05, period)
        assert np.all(np.abs(cmd.tau) <= ctx.torque_limits * (1 + 1e-9))
    if name == "rns-ns":                                  # composes rns; neither config type is swapped
        from wbc.controllers.rns import RNSConfig, RNSController
        from wbc.controllers.rns_ns import RNSNSConfig

        np.testing.assert_array_equal(ctrl.tau_max, ctx.torque_limits)
        assert not isinstance(ctrl, RNSController) and isinstance(ctrl.rns, RNSController)
        assert type(ctrl.config) is RNSNSConfig and type(ctrl.rns.config) is RNSConfig
        assert ctrl.rns.config.use_switch is False
