"""Actuator limits of the plant, in the controller's joint order.

The plant is the MJCF compiled by MuJoCo; a scenario's ``torque_limit`` replaces every motor's
``ctrlrange`` (as :class:`wbc.plant.Plant` does). Controllers, metrics and saturation counts read
the limits from here, never from a parse of their own.
"""

from __future__ import annotations

import mujoco
import numpy as np

from wbc.model.bridge import Bridge


def torque_limits(robot, scenario_limit: float | None = None, model: mujoco.MjModel | None = None) -> np.ndarray:
    """|τ| bound of every joint [N·m] (Pinocchio joint order) as the plant applies it.

    ``scenario_limit`` (the scenario's ``torque_limit`` on every ctrlrange) when given, else the
    MJCF ``ctrlrange``; both times the actuator gear. ``inf`` where a motor is not ctrl-limited.
    ``model``: the robot's MJCF compiled by MuJoCo, if the caller has it (else compiled here).
    """
    m = model if model is not None else mujoco.MjModel.from_xml_path(str(robot.description.mjcf))
    bridge = Bridge(m, robot.model, robot.description.free_joint, robot.description.source)
    idx, gear = bridge.ctrl_idx, np.abs(bridge.gear)
    if scenario_limit is not None:
        return np.full(robot.nj, float(scenario_limit)) * gear
    lo, hi = m.actuator_ctrlrange[idx, 0], m.actuator_ctrlrange[idx, 1]
    limited = m.actuator_ctrllimited[idx].astype(bool)
    bound = np.minimum(np.abs(lo), np.abs(hi)) * gear
    return np.where(limited, bound, np.inf)
