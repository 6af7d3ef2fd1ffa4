"""RobotState: one cache of the robot's kinematics and dynamics per control step.

Computed by :meth:`wbc.model.robot.Robot.update` with, in this order, Pinocchio's
``computeAllTerms`` (M, nle, joint Jacobians, CoM and its Jacobian, centroidal map A_G and
momentum h_G, zero-acceleration kinematics for the drifts), ``updateFramePlacement`` +
``getFrameJacobian`` + ``getFrameClassicalAcceleration`` for every hand and foot frame, and
``dccrba`` (Ȧ_G). Nothing is recomputed by tasks or controllers.

Conventions: Pinocchio coordinates (v = [v_base_local(3), ω_base_local(3), θ̇(20)]);
Jacobians in LOCAL_WORLD_ALIGNED (frame origin, world axes), 6-D ones ordered [linear; angular];
centroidal quantities about the CoM, world axes, ordered [linear p; angular l_c].
All arrays are read-only. Units: m, s, kg, N, N·m.
"""

from __future__ import annotations

from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from scipy.linalg import lapack

from wbc.linalg import cholesky_inverse

if TYPE_CHECKING:
    from wbc.model.robot import Robot


def _ro(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class RobotState:
    """Read-only snapshot of everything a controller needs at time ``t``.

    Attributes (shapes for HOAP-2: nv = 26, nj = 20, two hands, two feet):
    q (27), v (26), M (26×26) joint-space inertia, nle (26) = C v + g, g (26) gravity,
    mass [kg], com (3), com_vel (3), J_com (3×26), com_drift (3) = J̇_com v,
    A_G (6×26), dA_G (6×26), h_G (6) = A_G v = [p; l_c],
    p_base (3), R_base (3×3),
    hand_pos (nh×3), hand_vel (nh×3), hand_jac (nh×3×26), hand_drift (nh×3) = J̇ v,
    foot_pos (nf×3), foot_rot (nf×3×3), foot_vel (nf×6), foot_jac (nf×6×26), foot_drift (nf×6).
    """

    def __init__(self, *, robot: Robot, t: float, q, v, M, nle, com, com_vel, J_com, A_G, dA_G, h_G,
                 p_base, R_base, hand_pos, hand_jac, hand_drift, foot_pos, foot_rot, foot_jac,
                 foot_drift):
        self.robot = robot
        self.t = float(t)
        self.q, self.v, self.M, self.nle = _ro(q), _ro(v), _ro(M), _ro(nle)
        self.mass = robot.mass
        self.com, self.com_vel, self.J_com = _ro(com), _ro(com_vel), _ro(J_com)
        self.A_G, self.dA_G, self.h_G = _ro(A_G), _ro(dA_G), _ro(h_G)
        self.p_base, self.R_base = _ro(p_base), _ro(R_base)
        self.hand_pos, self.hand_jac, self.hand_drift = _ro(hand_pos), _ro(hand_jac), _ro(hand_drift)
        self.foot_pos, self.foot_rot = _ro(foot_pos), _ro(foot_rot)
        self.foot_jac, self.foot_drift = _ro(foot_jac), _ro(foot_drift)
        self.hand_vel = _ro(hand_jac @ v)
        self.foot_vel = _ro(foot_jac @ v)
        # Generalized gravity from the CoM Jacobian: g = -m J_comᵀ g_vec (exact, no extra RNEA).
        self.g = _ro(-self.mass * (J_com.T @ robot.gravity))
        # J̇_com v is the linear rows of Ȧ_G v divided by the mass (A_G linear rows = m J_com).
        self.com_drift = _ro(dA_G[:3] @ v / self.mass)

    @property
    def dtheta(self) -> np.ndarray:
        """Joint velocities θ̇ (nj) [rad/s]."""
        return self.v[6:]

    @property
    def theta(self) -> np.ndarray:
        """Joint angles θ (nj) [rad]."""
        return self.q[7:]

    @cached_property
    def M_cho(self) -> np.ndarray:
        """Lower Cholesky factor of M (LAPACK ``potrf``), computed on first use in this step."""
        return _cholesky(self.M)

    def solve_M(self, b: np.ndarray) -> np.ndarray:
        """M⁻¹ b by the cached Cholesky factor (no explicit inverse)."""
        return _cho_solve(self.M_cho, b)

    @cached_property
    def M_inv(self) -> np.ndarray:
        """M⁻¹ from the cached Cholesky factor (LAPACK ``potri``), once per step, read-only.

        For controllers that need the whole inverse inertia (operational-space projections);
        prefer :meth:`solve_M` for a few right-hand sides."""
        return _ro(cholesky_inverse(self.M_cho))

    @cached_property
    def Ml_cho(self) -> np.ndarray:
        """Lower Cholesky factor of the link block M_l = M[6:, 6:]."""
        return _cholesky(self.M[6:, 6:])

    def solve_Ml(self, b: np.ndarray) -> np.ndarray:
        """M_l⁻¹ b by the cached Cholesky factor of the link block."""
        return _cho_solve(self.Ml_cho, b)


def _cholesky(A: np.ndarray) -> np.ndarray:
    c, info = lapack.dpotrf(A, lower=1, clean=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"mass matrix not positive definite (potrf info {info})")
    return c


def _cho_solve(c: np.ndarray, b: np.ndarray) -> np.ndarray:
    x, info = lapack.dpotrs(c, b, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"potrs info {info}")
    return x
