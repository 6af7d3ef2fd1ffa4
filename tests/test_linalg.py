"""wbc.linalg: the LAPACK shortcuts give numpy.linalg's results bit for bit, and its errors."""

from __future__ import annotations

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
    S = np.ones((4, 4))
    with pytest.raises(np.linalg.LinAlgError), pytest.warns(RuntimeWarning):
        linalg.solve(S, np.ones(4))
    with pytest.raises(np.linalg.LinAlgError), pytest.warns(RuntimeWarning):
        linalg.inv(S)
    A = np.eye(3)
    A[0, 1] = np.nan
    np.testing.assert_array_equal(linalg.solve(A, np.ones(3)), np.linalg.solve(A, np.ones(3)))
