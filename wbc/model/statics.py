"""Static equilibrium on the feet: the torques that hold a posture still under gravity."""

from __future__ import annotations

import functools

import numpy as np
from scipy.linalg import lapack


@functools.cache
def _gelsd_workspace(m: int, n: int) -> tuple[int, int]:
    """LAPACK ``gelsd`` workspace sizes (work, iwork) for an m×n system, queried once per shape."""
    work, iwork, info = lapack.dgelsd_lwork(m, n, 1)
    if info != 0:
        raise np.linalg.LinAlgError(f"gelsd workspace query failed (info {info})")
    return int(work), int(iwork)


def min_norm_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Minimum-norm least-squares x of A x = b (A m×n): LAPACK ``gelsd`` (SVD) with the cut-off
    of ``numpy.linalg.lstsq(rcond=None)`` (eps·max(m, n)) — the same routine and the same
    numbers, without the workspace query and wrapper of each numpy call."""
    m, n = A.shape
    lwork, liwork = _gelsd_workspace(m, n)
    rhs = np.zeros(max(m, n))
    rhs[:m] = b
    x, _, _, info = lapack.dgelsd(A, rhs, lwork, liwork, cond=np.finfo(float).eps * max(m, n))
    if info != 0:
        raise np.linalg.LinAlgError(f"gelsd did not converge (info {info})")
    return x[:n]


def static_foot_split(state, J_F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(τ, λ) with g = Uᵀτ + J_Fᵀλ at rest: base rows g_B = J_F,Bᵀλ give the minimum-norm foot
    wrenches λ carrying the weight, link rows give τ = g_l − J_F,lᵀλ. ``J_F`` is the stacked
    (6 nf × nv) sole Jacobian, world-aligned; λ are wrenches on the robot."""
    lam = min_norm_solve(J_F[:, :6].T, state.g[:6])
    return state.g[6:] - J_F[:, 6:].T @ lam, lam
