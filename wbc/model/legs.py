"""The legs' geometry a walking plan is checked against, from the Pinocchio model: per foot the
hip (the first joint below the free joint on the chain to the sole), the leg's length (the sum of
the distances between successive joint origins from the hip to the sole centre: its length when
straight, the most it reaches), the hip height over the sole in a configuration, and the hip
spacing (docs/walking.md, "What the robot can take")."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin


@dataclass(frozen=True)
class LegGeometry:
    """[m]: ``leg_length`` (shortest leg), ``hip_height`` (highest hip over its sole),
    ``hip_width`` (horizontal distance between the two hips), ``sole_width`` (narrowest sole);
    ``soles``: per foot (x, y, z, yaw) of the sole centre; ``hands``: per hand its point (3,);
    ``com``: the CoM (3,)."""

    leg_length: float
    hip_height: float
    hip_width: float
    sole_width: float
    soles: dict[str, tuple[float, float, float, float]]
    hands: dict[str, tuple[float, float, float]]
    com: tuple[float, float, float]


def _chain(model: pin.Model, joint: int) -> list[int]:
    """Joints from ``joint`` up to (not including) the free joint, sole side first."""
    out = []
    while joint > 1:
        out.append(joint)
        joint = model.parents[joint]
    return out


def leg_geometry(robot, q: np.ndarray) -> LegGeometry:
    """The geometry of ``robot`` (a :class:`wbc.model.Robot`) in configuration ``q``."""
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    com = pin.centerOfMass(model, data, q)
    hips, lengths, heights, soles = [], [], [], {}
    for name, fid in zip(robot.foot_names, robot.foot_fids):
        chain = _chain(model, model.frames[fid].parentJoint)
        sole = data.oMf[fid]
        points = [sole.translation] + [data.oMi[j].translation for j in chain]
        lengths.append(sum(float(np.linalg.norm(a - b)) for a, b in zip(points, points[1:])))
        hip = data.oMi[chain[-1]].translation
        hips.append(hip)
        heights.append(float(hip[2] - sole.translation[2]))
        R = sole.rotation
        soles[name] = (*map(float, sole.translation), math.atan2(R[1, 0], R[0, 0]))
    width = float(np.linalg.norm((hips[0] - hips[-1])[:2])) if len(hips) > 1 else 0.0
    return LegGeometry(leg_length=min(lengths), hip_height=max(heights), hip_width=width,
                       sole_width=min(f.sole[1] for f in robot.description.feet),
                       soles=soles, com=tuple(map(float, com)),
                       hands={h: tuple(map(float, data.oMf[fid].translation))
                              for h, fid in zip(robot.hand_names, robot.hand_fids)})
