"""Foot contact task: the sole stays where it started (zero spatial acceleration)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wbc.tasks.base import Task, constant
from wbc.tasks.contact_wrench import SoleWrenchRows, sole_wrench_rows


@dataclass(frozen=True)
class FootSpec:
    """One sole's contact: the ``[tasks.feet]`` gains and the scenario's ``[feet]`` friction and mode."""

    name: str                         # the foot of the robot description
    kp: float                         # pose correction of the contact acceleration [1/s²]
    kd: float
    friction: float                   # Coulomb μ of the contact (the scenario's feet.friction)
    mode: str                         # "weld" or "contact" (the scenario's feet.mode)
    kind: str = "contact"


class FootContactTask(Task):
    """Surface contact of one sole; 6-D, [linear; angular], world axes at the sole centre.

    ``acc_ref = K_p e − K_d V`` with ``e`` the pose error to the initial sole pose (position,
    and ``log3(R0 Rᵀ)`` for orientation) — zero gains give the pure constraint J a + J̇ v = 0.
    A contact is a constraint (``priority`` 0; ``weight`` is 0: it has no cost rows). Friction
    ``mu`` and the sole rectangle ``half_size`` (x, y) [m] bound the contact wrench:
    :meth:`wrench_constraints` gives its rows.

    Its place in the contact schedule (:mod:`wbc.tasks.schedule`), set by the task set at each
    update: ``phase`` (``"stance"``, ``"unload"``, ``"swing"``, ``"load"``), ``active`` (the
    wrench may be non-zero: stance, unload, load) and ``load`` in [0, 1] (the normal force is
    bounded by ``load · tasks.contact_force_max``). ``pos0``, ``rot0`` are the planned sole pose
    of the current phase (the initial pose, then each planned touch-down).
    """

    kind = "contact"

    def __init__(self, name: str, index: int, spec: FootSpec, sole: tuple[float, float],
                 pos0: np.ndarray, rot0: np.ndarray):
        super().__init__(name, 6, 0.0, 0)
        self.index, self.spec = index, spec
        self.mu, self.mode = spec.friction, spec.mode        # mode: "weld" or "contact"
        self.half_size = constant(np.array(sole) / 2.0)
        self.pos0, self.rot0 = constant(pos0), constant(rot0)
        self._state = None
        self._phase, self._active, self._load = "stance", True, 1.0

    @property
    def phase(self) -> str:
        return self._phase

    @property
    def active(self) -> bool:
        return self._active

    @property
    def load(self) -> float:
        return self._load

    def _schedule(self, interval, t: float) -> bool:
        """Take the phase of ``interval`` (a :class:`wbc.tasks.schedule.Interval`) at ``t``; True
        if ``active`` changed."""
        was = self._active
        if interval.kind != self._phase:
            self._phase, self._active = interval.kind, interval.active
            if interval.pos is not self.pos0:
                self.pos0, self.rot0 = interval.pos, interval.rot
        self._load = interval.load(t)
        return was != self._active

    @classmethod
    def from_spec(cls, spec: FootSpec, robot, state0, tasks) -> FootContactTask:
        i = robot.foot_names.index(spec.name)
        f = robot.description.feet[i]
        return cls(f.name, i, spec, f.sole, state0.foot_pos[i], state0.foot_rot[i])

    def wrench_constraints(self, facets: int = 4, phase: float = 0.0, margin: float = 0.0,
                           f_min: float = 0.0, yaw: bool = False) -> SoleWrenchRows:
        """``C w ≤ d`` on this sole's sole-frame wrench [f; m]: friction pyramid, CoP rectangle
        shrunk by ``margin`` [m], ``f_z ≥ f_min`` [N] (and the yaw faces): see
        :func:`wbc.tasks.contact_wrench.sole_wrench_rows`."""
        return sole_wrench_rows(self.mu, self.half_size, facets, phase, margin, f_min, yaw)

    @property
    def error(self) -> np.ndarray:
        """Pose error (6) [pos0 − p; log3(R0 Rᵀ)] at the last update, computed when read (read-only)."""
        i, s = self.index, self._state
        e = np.concatenate([self.pos0 - s.foot_pos[i], pin.log3(self.rot0 @ s.foot_rot[i].T)])
        e.flags.writeable = False
        return e

    def update(self, t: float, state) -> None:
        i, sp, acc_ref = self.index, self.spec, self._w.acc_ref
        if state is not self._state:
            self._state = state
            self.velocity = state.foot_vel[i]
            self.J, self.drift = state.foot_jac[i], state.foot_drift[i]
        if sp.kp:
            a = np.multiply(sp.kp, self.error, out=acc_ref)
            a -= sp.kd * self.velocity
        elif sp.kd:                               # K_p e = 0: the pose error is not needed
            np.multiply(-sp.kd, self.velocity, out=acc_ref)
        # zero gains: acc_ref stays 0, the pure constraint J a + J̇ v = 0
