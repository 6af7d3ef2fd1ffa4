"""The set of tasks of one scenario, built from the initial state, updated once per step."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wbc.tasks.com import CentroidalTask
from wbc.tasks.foot import FootContactTask
from wbc.tasks.hand import HandTask
from wbc.tasks.posture import PostureTask

if TYPE_CHECKING:
    from wbc.scenario import Scenario


class TaskSet:
    """CoM/momentum task, one hybrid task per hand, one contact task per foot, a posture task.

    Stacked views for controllers (hands in robot-description order, 3 rows each):
    ``S_H`` (3nh, 1 = force axis), ``hand_acc_ref``, ``hand_force_ref`` (force on the
    environment), ``hand_jacobian`` (3nh×nv), ``hand_drift``; feet: ``foot_jacobian``
    (6nf×nv), ``foot_drift``, ``foot_acc_ref``. ``switch_time`` is the scenario's controller
    switch time (None = never).
    """

    def __init__(self, scenario: Scenario, robot, state0):
        self.scenario = scenario
        self.switch_time = scenario.switch_time
        self.com = CentroidalTask(scenario.com, state0.com, robot.mass)
        nh = len(robot.hand_names)
        self._hand_acc_ref, self._hand_force_ref = np.zeros(3 * nh), np.zeros(3 * nh)
        rows = [slice(3 * i, 3 * i + 3) for i in range(nh)]
        self.hands = tuple(HandTask(scenario.hands[name], i, state0.hand_pos[i],
                                    self._hand_acc_ref[rows[i]], self._hand_force_ref[rows[i]])
                           for i, name in enumerate(robot.hand_names))
        desc_feet = robot.description.feet
        self.feet = tuple(FootContactTask(f.name, i, scenario.foot, scenario.feet, f.sole,
                                          state0.foot_pos[i], state0.foot_rot[i])
                          for i, f in enumerate(desc_feet))
        self.posture = PostureTask(scenario.posture, state0.theta, robot.nv)
        self.S_H = np.concatenate([h.S for h in self.hands])
        self.S_H_perp = 1.0 - self.S_H
        self.hand_force_damping = np.repeat([h.force_damping for h in self.hands], 3)
        self._stacked_of = None

    def hand(self, name: str) -> HandTask:
        for h in self.hands:
            if h.name == name:
                return h
        raise KeyError(name)

    def set_measured_forces(self, forces_on_env: np.ndarray) -> None:
        """Measured hand forces on the environment, (nh, 3) [N]."""
        for h, f in zip(self.hands, forces_on_env):
            h.set_measured_force(f)

    def update(self, t: float, state) -> None:
        self.t = t
        self.com.update(t, state)
        for task in self.hands:
            task.update(t, state)
        for task in self.feet:
            task.update(t, state)
        self.posture.update(t, state)
        self.hand_acc_ref = self._hand_acc_ref          # the hands wrote their rows in place
        self.hand_force_ref = self._hand_force_ref
        if state is not self._stacked_of:                # views of the state's buffers, made once
            self._stacked_of = state
            self._stacked = (state.hand_jac.reshape(-1, state.hand_jac.shape[-1]),
                             state.hand_drift.reshape(-1), state.hand_vel.reshape(-1),
                             state.foot_jac.reshape(-1, state.foot_jac.shape[-1]),
                             state.foot_drift.reshape(-1))
        (self.hand_jacobian, self.hand_drift, self.hand_velocity,
         self.foot_jacobian, self.foot_drift) = self._stacked
        self.foot_acc_ref = np.concatenate([f.acc_ref for f in self.feet])

    @property
    def switched(self) -> bool:
        """True once the scenario's switch time has been reached (paper eq. 13)."""
        return self.switch_time is not None and self.t >= self.switch_time
