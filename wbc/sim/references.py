"""What the log and the metrics know of a run, owned by the run: the scenario's references
(:class:`References`) and the plant's robot facts (:class:`PlantFacts`).

The desired CoM ``r_des(t) = r_c(0) + x_com(t)``, hand points ``p_des(t) = p(0) + x_hand(t)`` and
hand forces ``f_des(t) = S ∘ x_force(t)`` (the force the hand applies to the environment, on its
force-controlled axes S) are evaluated here from the scenario's own task specs, on trajectories
copied from them, with the initial values taken before any controller exists. The task objects a
controller reads compute the same values for themselves (:class:`wbc.tasks.ComTask`,
:class:`wbc.tasks.HandTask`); nothing a controller can reach is read back into the log, so a
controller cannot move its own targets or score.

:class:`PlantFacts` are the names, sizes, limbs and actuators the log and the summary are laid
out by, taken before the controller exists, with the actuator limits read from the plant's own
compiled model (a controller that writes its ``mj_model`` changes its own copy only).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from wbc.tasks.base import AxisTrajectories, constant
from wbc.tasks.trajectory import Trajectory


def _copied(trajectories) -> AxisTrajectories:
    """Per-axis trajectories on new :class:`Trajectory` objects over the specs' (frozen) segments."""
    return AxisTrajectories(tuple(Trajectory(tuple(tr.segments)) for tr in trajectories))


class References:
    """``com_des`` (3), ``hand_pos_des`` (nh, 3), ``hand_force_des`` (nh, 3) of the scenario at
    the time of the last :meth:`update`, and the hands' force selections ``hand_S`` (nh, 3);
    hands in the order of the scenario's hand tasks (the robot description's)."""

    def __init__(self, scenario, com0: np.ndarray, hand_pos0: np.ndarray):
        hands = scenario.specs("hand")
        self.com0 = constant(com0)
        self.hand_pos0 = constant(np.reshape(hand_pos0, (len(hands), 3)))
        self.hand_S = constant(np.array([np.asarray(h.force_axes, dtype=float) for h in hands]).reshape(-1, 3))
        # a walk's references (wbc.gait.references) are pure functions of time: shared, not copied
        com = scenario.com
        self._com = com.reference if com.reference is not None else _copied(com.trajectory)
        self._pos = [h.reference if h.reference is not None else _copied(h.position) for h in hands]
        self._force = [_copied(h.force) for h in hands]
        self._com_traj = np.zeros((3, 3))
        self._pos_traj = [np.zeros((3, 3)) for _ in hands]      # rows x, ẋ, ẍ per hand
        self._force_traj = [np.zeros((3, 3)) for _ in hands]
        self.com_des = self.com0 + self._com_traj[0]
        self.hand_pos_des = self.hand_pos0 + np.zeros((len(hands), 3))
        self.hand_force_des = self.hand_S * np.zeros((len(hands), 3))

    @classmethod
    def of(cls, scenario, robot, state0) -> References:
        """The references of ``scenario`` for the controller's model ``robot`` at its initial
        state ``state0`` (the CoM and hand points the tasks start from)."""
        hands = [robot.hand_names.index(h.name) for h in scenario.specs("hand")]
        return cls(scenario, state0.com, state0.hand_pos[hands])

    def update(self, t: float) -> None:
        """Evaluate every reference at time ``t`` [s] (the same operations as the tasks)."""
        if self._com.active:
            np.add(self.com0, self._com.into(t, self._com_traj)[0], out=self.com_des)
        for i, (pos, force) in enumerate(zip(self._pos, self._force)):
            if pos.active:
                np.add(self.hand_pos0[i], pos.into(t, self._pos_traj[i])[0], out=self.hand_pos_des[i])
            if force.active:
                np.multiply(self.hand_S[i], force.into(t, self._force_traj[i])[0], out=self.hand_force_des[i])


@dataclass(frozen=True)
class PlantFacts:
    """The robot as the log (:class:`wbc.sim.recorder.Recorder`) and the summary
    (:func:`wbc.sim.metrics.summarize`) read it: the attributes of :class:`wbc.model.Robot` they use,
    with ``mj_model`` and ``bridge`` the plant's (:class:`wbc.sim.plant.Plant`), so
    :func:`wbc.model.actuators.torque_limits` gives the limits the plant applies."""

    description: Any
    hand_names: tuple[str, ...]
    foot_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    limbs: Any                      # read-only mapping limb -> joint indices (read-only arrays)
    nq: int
    nv: int
    nj: int
    mj_model: Any
    bridge: Any
    sole_pos0: Any = None           # (nf, 3) the plant's sole sites at t = 0 [m], read-only
    sole_rot0: Any = None           # (nf, 3, 3)

    @classmethod
    def of(cls, robot, plant) -> PlantFacts:
        for idx in robot.limbs.values():
            idx.flags.writeable = False
        d = plant.data
        return cls(robot.description, tuple(robot.hand_names), tuple(robot.foot_names), tuple(robot.joint_names),
                   MappingProxyType(dict(robot.limbs)), robot.nq, robot.nv, robot.nj, plant.model, plant.bridge,
                   constant(d.site_xpos[plant.foot_sites]),
                   constant(d.site_xmat[plant.foot_sites].reshape(-1, 3, 3)))

    def schedule(self, scenario):
        """The scenario's contact schedule resolved on the plant's initial soles, or None
        without one (:class:`wbc.tasks.schedule.ContactSchedule`)."""
        if not scenario.contacts:
            return None
        from wbc.tasks.schedule import ContactSchedule

        return ContactSchedule(self.foot_names, scenario.contacts, self.sole_pos0, self.sole_rot0)
