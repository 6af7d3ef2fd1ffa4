"""Actuator limits of the plant, in the controller's joint order.

The plant is the MJCF compiled by MuJoCo; a scenario's ``torque_limit`` replaces every motor's
``ctrlrange`` (as :class:`wbc.sim.plant.Plant` does). Controllers, metrics and saturation counts read
the limits from here, never from a parse of their own.
"""

from __future__ import annotations

import numpy as np


def torque_limits(robot, scenario_limit: float | None = None) -> np.ndarray:
    """|τ| bound of every joint [N·m] (Pinocchio joint order) as the plant applies it.

    ``scenario_limit`` (the scenario's ``torque_limit`` on every ctrlrange) when given, else the
    MJCF ``ctrlrange``; both times the actuator gear. ``inf`` where a motor is not ctrl-limited.
    Read from the robot's compiled MJCF and bridge (:class:`wbc.model.Robot`), not compiled again.
    """
    m, bridge = robot.mj_model, robot.bridge
    idx, gear = bridge.ctrl_idx, np.abs(bridge.gear)
    if scenario_limit is not None:
        return np.full(robot.nj, float(scenario_limit)) * gear
    lo, hi = m.actuator_ctrlrange[idx, 0], m.actuator_ctrlrange[idx, 1]
    limited = m.actuator_ctrllimited[idx].astype(bool)
    bound = np.minimum(np.abs(lo), np.abs(hi)) * gear
    return np.where(limited, bound, np.inf)
