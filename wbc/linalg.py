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
- :func:`solve`, :func:`inv`, :func:`eigh`: ``numpy.linalg.solve`` / ``inv`` / ``eigh`` bit for
  bit (numpy's own LAPACK, not scipy's, whose OpenBLAS build rounds differently), without their
  per-call overhead.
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
_CERTAIN = 10.0       # margin of the exact condition number over which pocon's estimate is not needed


def _flat_upper(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat C-order indices (i n + j, j n + i) of the strict upper triangle (i < j) and its mirror."""
    idx = _upper_cache.get(n)
    if idx is None:
        i, j = np.triu_indices(n, 1)
        idx = _upper_cache[n] = (i * n + j, j * n + i)
    return idx


def symmetrize_lower(A: np.ndarray) -> np.ndarray:
    """Copy the strict lower triangle onto the upper one, in place (LAPACK leaves it stale)."""
    idx = _upper_cache.get(A.shape[0])
    upper, lower = idx if idx is not None else _flat_upper(A.shape[0])
    if A.flags.c_contiguous:
        flat = A.reshape(-1)
    elif A.flags.f_contiguous:                 # LAPACK's output: A.T is C-ordered, its triangles swapped
        flat, upper, lower = A.T.reshape(-1), lower, upper
    else:
        iu = np.unravel_index(upper, A.shape)
        A[iu] = A.T[iu]
        return A
    flat[upper] = flat[lower]
    return A


def cholesky_inverse(c: np.ndarray) -> np.ndarray:
    """A⁻¹ from the lower Cholesky factor ``c`` of A (``potri``), symmetric."""
    inv, info = lapack.dpotri(c, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"potri info {info}")
    return symmetrize_lower(inv)


def psd_pinv(A: np.ndarray, rcond: float = 1e-9) -> tuple[np.ndarray, int]:
    """(A⁺, rank) of a symmetric PSD matrix by truncated eigen-decomposition: A⁺ = V_k diag(1/σ_k)
    V_kᵀ over the eigenvalues σ_k > ``rcond``·σ_max (LAPACK sorts them ascending: the last ``rank``)."""
    sigma, V = eigh(A)
    keep = sigma > rcond * max(sigma[-1], 0.0)
    rank = int(np.count_nonzero(keep))
    lo = len(sigma) - rank
    if not keep[lo:].all():                    # not a suffix (NaN eigenvalues)
        Vk = V[:, keep]
        return (Vk / sigma[keep]) @ Vk.T, rank
    Vk = V[:, lo:]
    return (Vk / sigma[lo:]).dot(Vk.T), rank


def damped_psd_inverse(A: np.ndarray, rcond: float = 1e-8,
                       damping: float = 1e-4) -> tuple[np.ndarray, int, bool]:
    """(A⁻¹ or its damped inverse, numerical rank, damped?) of a symmetric PSD matrix.

    The exact inverse is taken while ``pocon``'s reciprocal condition estimate is ≥ ``rcond``.
    That estimate divides by a lower bound of ‖A⁻¹‖₁ (Hager-Higham: ‖A⁻¹x‖₁ at unit vectors x),
    so it is never below the exact 1/(‖A‖₁‖A⁻¹‖₁) of the computed inverse, up to rounding of
    relative size n·ε·cond ≪ 1: where that exact value is ≥ ``_CERTAIN``·``rcond`` the estimate
    is too, and ``pocon`` is skipped (the same decision, the same inverse)."""
    c, info = lapack.dpotrf(A, lower=1, clean=0)
    if info == 0:
        # ‖A‖₁ = max column sum of |A|: the row sums of Aᵀ (its F-ordered view, no copy), summed
        # in the order of np.abs(A).sum(axis=0).max()
        anorm = lapack.dlange("I", A.T)
        inv, info_inv = lapack.dpotri(c, lower=1)
        if info_inv == 0:
            symmetrize_lower(inv)
            if anorm * lapack.dlange("1", inv) * (_CERTAIN * rcond) <= 1.0:
                return inv, A.shape[0], False
        rc, info = lapack.dpocon(c, anorm, uplo="L")
        if info == 0 and rc >= rcond:
            if info_inv != 0:
                raise np.linalg.LinAlgError(f"potri info {info_inv}")
            return inv, A.shape[0], False
    sigma, V = eigh(A)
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
    error-state handler (about half the time of ``numpy.linalg.solve`` on a 6 × 6 system). Where
    LAPACK fails (a singular ``a``) the gufunc fills the result with NaN, its invalid-value warning
    switched off: then ``numpy.linalg.solve`` itself is called, which raises ``LinAlgError``, and
    nothing is printed first."""
    if _gufuncs is None:
        return np.linalg.solve(a, b)
    with np.errstate(invalid="ignore"):  # a failed LAPACK call is numpy.linalg's to report
        x = (_gufuncs.solve1 if b.ndim == 1 else _gufuncs.solve)(a, b)
    if math.isnan(x.item(0)):            # failed (all NaN), or NaN input: numpy decides
        return np.linalg.solve(a, b)
    return x


def inv(a: np.ndarray) -> np.ndarray:
    """``numpy.linalg.inv(a)`` for a float64 ``a`` (n × n), bit for bit (as :func:`solve`)."""
    if _gufuncs is None:
        return np.linalg.inv(a)
    with np.errstate(invalid="ignore"):
        x = _gufuncs.inv(a)
    if math.isnan(x.item(0)):
        return np.linalg.inv(a)
    return x


def eigh(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``numpy.linalg.eigh(a)`` (lower triangle) for a float64 ``a`` (n × n), bit for bit (as
    :func:`solve`: numpy's ``syevd`` gufunc; where LAPACK fails, numpy.linalg raises)."""
    if _gufuncs is None:
        return np.linalg.eigh(a)
    with np.errstate(invalid="ignore"):
        w, v = _gufuncs.eigh_lo(a)
    if math.isnan(w.item(0)):
        return np.linalg.eigh(a)
    return w, v
