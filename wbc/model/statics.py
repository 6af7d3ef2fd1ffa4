"""Static equilibrium on the feet: the torques that hold a posture still under gravity."""

from __future__ import annotations

import numpy as np


def static_foot_split(state, J_F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(τ, λ) with g = Uᵀτ + J_Fᵀλ at rest: base rows g_B = J_F,Bᵀλ give the minimum-norm foot
    wrenches λ carrying the weight, link rows give τ = g_l − J_F,lᵀλ. ``J_F`` is the stacked
    (6 nf × nv) sole Jacobian, world-aligned; λ are wrenches on the robot."""
    lam = np.linalg.lstsq(J_F[:, :6].T, state.g[:6], rcond=None)[0]
    return state.g[6:] - J_F[:, 6:].T @ lam, lam
