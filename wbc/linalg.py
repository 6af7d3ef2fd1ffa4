"""Small symmetric-matrix inverses and solves shared by the controllers (task-space inertias,
projectors, Gram matrices), through LAPACK directly where numpy's wrappers would dominate.

The inverses take a symmetric positive semi-definite matrix ``A`` (an inverse inertia such as
``J M⁻¹ Jᵀ``) and use one ``eigh``: eigenvalues σᵢ, eigenvectors V, ``A = V diag(σ) Vᵀ``.

- :func:`psd_pinv`: Moore-Penrose inverse, eigenvalues below ``rcond·σ_max`` treated as zero —
  for structurally rank-deficient matrices (e.g. Φ* of a constrained robot, rank 14 of 20).
- :func:`damped_psd_inverse`: the exact inverse (Cholesky, ``potrf``/``potri``) while LAPACK's
  reciprocal condition estimate (``pocon``) is ≥ ``rcond``; otherwise, by ``eigh``, the damped
  inverse ``V diag(σ / (σ² + δ²)) Vᵀ`` with ``δ = damping·σ_max`` (damped least squares,
  Nakamura & Hanafusa 1986), which stays bounded at a singularity. The caller records it.
- :func:`solve`, :func:`inv`: ``numpy.linalg.solve`` / ``inv`` bit for bit (numpy's own LAPACK,
  not scipy's, whose OpenBLAS build rounds differently), without their per-call overhead.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import lapack

try:                                                   # numpy.linalg's own LAPACK gufuncs (private:
    from numpy.linalg import _umath_linalg as _gufuncs  # without them, numpy.linalg itself is used)
except ImportError:                                    # pragma: no cover - depends on the numpy release
    _gufuncs = None

_upper_cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def symmetrize_lower(A: np.ndarray) -> np.ndarray:
    """Copy the strict lower triangle onto the upper one, in place (LAPACK leaves it stale)."""
    n = A.shape[0]
    iu = _upper_cache.get(n)
    if iu is None:
        iu = _upper_cache[n] = np.triu_indices(n, 1)
    A[iu] = A.T[iu]
    return A


def cholesky_inverse(c: np.ndarray) -> np.ndarray:
    """A⁻¹ from the lower Cholesky factor ``c`` of A (``potri``), symmetric."""
    inv, info = lapack.dpotri(c, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"potri info {info}")
    return symmetrize_lower(inv)


def psd_pinv(A: np.ndarray, rcond: float = 1e-9) -> tuple[np.ndarray, int]:
    """(A⁺, rank) of a symmetric PSD matrix by truncated eigen-decomposition."""
    sigma, V = np.linalg.eigh(A)
    keep = sigma > rcond * max(sigma[-1], 0.0)
    Vk = V[:, keep]
    return (Vk / sigma[keep]) @ Vk.T, int(keep.sum())


def damped_psd_inverse(A: np.ndarray, rcond: float = 1e-8,
                       damping: float = 1e-4) -> tuple[np.ndarray, int, bool]:
    """(A⁻¹ or its damped inverse, numerical rank, damped?) of a symmetric PSD matrix."""
    c, info = lapack.dpotrf(A, lower=1, clean=0)
    if info == 0:
        anorm = np.abs(A).sum(axis=0).max()
        rc, info = lapack.dpocon(c, anorm, uplo="L")
        if info == 0 and rc >= rcond:
            return cholesky_inverse(c), A.shape[0], False
    sigma, V = np.linalg.eigh(A)
    top = max(sigma[-1], 0.0)
    rank = int((sigma > rcond * top).sum())
    if rank == len(sigma) and top > 0.0:
        return (V / sigma) @ V.T, rank, False
    delta2 = (damping * top) ** 2 if top > 0.0 else damping ** 2
    s = np.clip(sigma, 0.0, None)
    return (V * (s / (s * s + delta2))) @ V.T, rank, True


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.linalg.solve(a, b)`` for float64 ``a`` (n × n) and ``b`` (n, or n × k), bit for bit:
    numpy's own LAPACK ``gesv`` gufunc, without the wrapper's conversions, type dispatch and
    error-state switch (≈ 1 µs instead of ≈ 4 µs on a 6 × 6 system). Where LAPACK fails (a singular
    ``a``) the gufunc fills the result with NaN (and numpy warns of the invalid value): then
    ``numpy.linalg.solve`` itself is called, which raises ``LinAlgError`` as before."""
    if _gufuncs is None:
        return np.linalg.solve(a, b)
    x = (_gufuncs.solve1 if b.ndim == 1 else _gufuncs.solve)(a, b)
    if math.isnan(x.item(0)):            # failed (all NaN), or NaN input: numpy decides
        return np.linalg.solve(a, b)
    return x


def inv(a: np.ndarray) -> np.ndarray:
    """``numpy.linalg.inv(a)`` for a float64 ``a`` (n × n), bit for bit (as :func:`solve`)."""
    if _gufuncs is None:
        return np.linalg.inv(a)
    x = _gufuncs.inv(a)
    if math.isnan(x.item(0)):
        return np.linalg.inv(a)
    return x
