"""wbc.linalg: the LAPACK shortcuts give numpy.linalg's results bit for bit, and its errors."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from wbc import linalg


def _systems(n: int, seed: int):
    """Well- and badly-conditioned Gram matrices (6 × 6, as in eqs. 5, 10, 11) and general ones."""
    rng = np.random.default_rng(seed)
    for i in range(n):
        A = rng.normal(size=(6, 6 + 3 * (i % 7)))
        if i % 5 == 0:
            A[5] = A[4] + 1e-5 * rng.normal(size=A.shape[1])          # ill-conditioned
        G = A @ A.T if i % 3 else rng.normal(size=(6, 6))
        yield G, rng.normal(size=6), rng.normal(size=(6, 12))


def test_solve_and_inv_equal_numpy_bit_for_bit():
    for G, b, B in _systems(300, seed=1):
        for g in (G, np.asfortranarray(G)):
            assert np.array_equal(linalg.solve(g, b), np.linalg.solve(g, b))
            assert np.array_equal(linalg.solve(g, B), np.linalg.solve(g, B))
            assert np.array_equal(linalg.solve(g, B.T.copy().T), np.linalg.solve(g, B.T.copy().T))
            assert np.array_equal(linalg.inv(g), np.linalg.inv(g))
            x = linalg.solve(g, B)
            assert x.flags.c_contiguous == np.linalg.solve(g, B).flags.c_contiguous


def test_singular_raises_and_nan_propagates_as_in_numpy():
    """numpy.linalg's LinAlgError, and no warning printed before it."""
    S = np.ones((4, 4))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(np.linalg.LinAlgError):
            linalg.solve(S, np.ones(4))
        with pytest.raises(np.linalg.LinAlgError):
            linalg.solve(S, np.ones((4, 2)))
        with pytest.raises(np.linalg.LinAlgError):
            linalg.inv(S)
    A = np.eye(3)
    A[0, 1] = np.nan
    np.testing.assert_array_equal(linalg.solve(A, np.ones(3)), np.linalg.solve(A, np.ones(3)))


def _literal_psd_pinv(A, rcond):
    """The truncated pseudo-inverse written out with numpy.linalg (boolean mask, copies)."""
    sigma, V = np.linalg.eigh(A)
    keep = sigma > rcond * max(sigma[-1], 0.0)
    Vk = V[:, keep]
    return (Vk / sigma[keep]) @ Vk.T, int(keep.sum())


def _literal_anorm(A):
    return np.abs(A).sum(axis=0).max()


def _psd(n: int, rank: int, seed: int):
    """Symmetric PSD matrices of rank ``rank`` (n × n) as a gemm leaves them (not exactly
    symmetric), and views of a larger buffer (a block of X, as Φ* is)."""
    rng = np.random.default_rng(seed)
    for i in range(50):
        B = rng.normal(size=(n, rank)) * 10.0 ** rng.uniform(-3, 3)
        A = B @ (B.T * (1.0 + 1e-15 * rng.normal(size=B.T.shape)))
        big = np.zeros((n + 6, n + 6))
        big[6:, 6:] = A
        yield A, big[6:, 6:], np.asfortranarray(A)


def test_eigh_and_psd_pinv_equal_numpy_bit_for_bit():
    for n, rank in ((20, 14), (20, 20), (6, 3), (3, 0)):
        for mats in _psd(n, rank, seed=n + rank):
            for A in mats:
                w, V = linalg.eigh(A)
                w0, V0 = np.linalg.eigh(A)
                assert np.array_equal(w, w0) and np.array_equal(V, V0)
                P, r = linalg.psd_pinv(A, 1e-9)
                P0, r0 = _literal_psd_pinv(A, 1e-9)
                assert r == r0 and np.array_equal(P, P0)
    assert linalg.psd_pinv(np.zeros((4, 4)))[1] == 0


def test_eigh_failure_raises_as_in_numpy():
    A = np.full((3, 3), np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(np.linalg.LinAlgError):
            linalg.eigh(A)


def _literal_damped(A, rcond=1e-8, damping=1e-4):
    """The damped inverse written out: pocon's estimate decides, then potri or eigh."""
    from scipy.linalg import lapack

    n = A.shape[0]
    c, info = lapack.dpotrf(A, lower=1, clean=0)
    if info == 0:
        rc, info = lapack.dpocon(c, _literal_anorm(A), uplo="L")
        if info == 0 and rc >= rcond:
            inv, _ = lapack.dpotri(c, lower=1)
            iu = np.triu_indices(n, 1)
            inv[iu] = inv.T[iu]
            return inv, n, False
    sigma, V = np.linalg.eigh(A)
    top = max(sigma[-1], 0.0)
    rank = int((sigma > rcond * top).sum())
    if rank == n and top > 0.0:
        return (V / sigma) @ V.T, rank, False
    s = np.clip(sigma, 0.0, None)
    return (V * (s / (s * s + (damping * top) ** 2))) @ V.T, rank, True


def _conditioned(n: int, count: int, seed: int):
    """Symmetric PD matrices with condition numbers 10^5-10^10 (around the 1e-8 bound), scaled."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        sigma = np.logspace(0, -rng.uniform(5, 10), n) * 10.0 ** rng.uniform(-3, 3)
        yield (Q * sigma) @ Q.T


def test_damped_psd_inverse_equals_the_literal_form():
    """Exact (Cholesky) and damped (eigh) branches, and the decision between them near the bound,
    against the same algebra written with numpy and pocon on every call."""
    branches = set()
    cases = [A for n, rank in ((6, 6), (6, 3), (12, 12), (3, 3)) for A, _, _ in _psd(n, rank, seed=10 * n + rank)]
    cases += list(_conditioned(6, 150, seed=1)) + list(_conditioned(12, 150, seed=2))
    for A in cases:
        got, r, damped = linalg.damped_psd_inverse(A, 1e-8, 1e-4)
        expected, r0, damped0 = _literal_damped(A)
        assert (r, damped) == (r0, damped0) and np.array_equal(got, expected)
        branches.add((damped, r == A.shape[0]))
    assert branches == {(False, True), (True, False)}


def test_symmetrize_lower_in_every_layout():
    rng = np.random.default_rng(2)
    for n in (1, 3, 6, 26):
        A = rng.normal(size=(n, n))
        expected = np.tril(A) + np.tril(A, -1).T
        for B in (A.copy(), np.asfortranarray(A), np.pad(A, 1)[1:-1, 1:-1]):
            out = linalg.symmetrize_lower(B)
            assert out is B and np.array_equal(B, expected)
