"""The sole wrench rows C w ≤ d (wbc.tasks.contact_wrench) against their definition: the vertices
and LP extremes of {w : C w ≤ d} at f_z = 1 are those of the friction pyramid × the CoP rectangle,
the yaw faces are the corner-contact cone (LP on its generators), and the vectorised metrics."""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog
from scipy.spatial import HalfspaceIntersection

from wbc.tasks.contact_wrench import (
    columns_to_sole,
    cop_margin,
    friction_ratio,
    rows_to_world,
    sole_wrench_rows,
    wrench_to_sole,
)

HALF = np.array([0.049, 0.0315])


def _slice(rows, fz=1.0):
    """{(f_x, f_y, m_x, m_y) : C w ≤ d} at f_z = fz, m_z = 0 as (A y ≤ c)."""
    C = rows.C
    A, c = C[:, [0, 1, 3, 4]], rows.d - fz * C[:, 2]
    keep = np.any(A != 0, axis=1)                       # the normal row is a bound on f_z alone
    assert np.all(c[~keep] >= 0)                        # ... that this slice satisfies
    return A[keep], c[keep]


def _lp_max(rows, c4, fz=1.0):
    A, c = _slice(rows, fz)
    lp = linprog(-np.asarray(c4, float), A_ub=A, b_ub=c, bounds=[(None, None)] * 4, method="highs")
    assert lp.status == 0
    return -lp.fun


@pytest.mark.parametrize("facets,phase", [(4, 0.0), (4, np.pi / 4), (6, 0.0), (8, np.pi / 8), (5, 0.3)])
def test_rows_are_the_pyramid_times_the_cop_rectangle(facets, phase):
    """At f_z = 1: the vertices of the rows' polytope in (f_x, f_y, m_x, m_y) are exactly the
    products of the pyramid polygon's vertices (on the circle of radius μ, at the facet corners
    ψ_k ± π/n) and the shrunk rectangle's corners (m_x = ±Y, m_y = ±X); LP maxima of f_x, f_y,
    m_x, m_y are μ cos(min angle to a vertex), Y, X."""
    mu, margin = 0.6, 0.004
    X, Y = HALF - margin
    rows = sole_wrench_rows(mu, HALF, facets, phase, margin, f_min=0.5)
    assert rows.kind.count("friction") == facets and rows.kind.count("cop") == 4
    poly = [mu * np.array([np.cos(a), np.sin(a)])
            for a in phase + np.pi / facets + 2 * np.pi * np.arange(facets) / facets]
    want = np.array([[*f, mx, my] for f in poly for mx in (-Y, Y) for my in (-X, X)])
    A, c = _slice(rows)
    got = HalfspaceIntersection(np.column_stack([A, -c]), np.zeros(4)).intersections
    got = np.unique(np.round(got, 10), axis=0)
    assert len(got) == len(want)
    for v in want:
        assert np.min(np.abs(got - v).max(axis=1)) < 1e-10
    vert_angles = phase + np.pi / facets + 2 * np.pi * np.arange(facets) / facets
    for k, direction in enumerate(((1, 0), (0, 1))):
        ang = np.arctan2(direction[1], direction[0])
        assert _lp_max(rows, [*direction, 0, 0]) == pytest.approx(mu * np.max(np.cos(vert_angles - ang)), abs=1e-12)
    assert _lp_max(rows, [0, 0, 1, 0]) == pytest.approx(Y, abs=1e-12)
    assert _lp_max(rows, [0, 0, 0, -1]) == pytest.approx(X, abs=1e-12)
    # the normal-force row: f_z = f_min is the least feasible, scaling the slice (a cone)
    assert np.all(rows.residual(np.array([0, 0, 0.5, 0, 0, 0])) <= 1e-12)
    assert rows.residual(np.array([0, 0, 0.49, 0, 0, 0])).max() > 0
    assert _lp_max(rows, [0, 0, 1, 0], fz=7.0) == pytest.approx(7.0 * Y, abs=1e-12)


def test_phase_turns_the_four_facet_pyramid():
    """n = 4: phase 0 is |f_x|, |f_y| ≤ μ/√2 f_z (facets on the axes); phase π/4 is
    |f_x| + |f_y| ≤ μ f_z (edges on the axes, MuJoCo's pyramidal cone) — one pyramid turned."""
    mu = 0.8
    axes = sole_wrench_rows(mu, HALF, 4, 0.0)
    diamond = sole_wrench_rows(mu, HALF, 4, np.pi / 4)
    f = axes.rows("friction")
    np.testing.assert_allclose(np.abs(axes.C[f, :2]).max(axis=1), np.sqrt(2) / mu, rtol=1e-15)
    np.testing.assert_allclose(np.abs(diamond.C[f, :2]), 1.0 / mu, rtol=1e-15)
    assert _lp_max(axes, [1, 0, 0, 0]) == pytest.approx(mu / np.sqrt(2), abs=1e-12)
    assert _lp_max(diamond, [1, 0, 0, 0]) == pytest.approx(mu, abs=1e-12)


def _generators(mu, half_size, margin, facets=4):
    """Columns: wrenches [f; m] (sole axes) of the corner contacts' pyramid edges (on the axes)."""
    X, Y = half_size[0] - margin, half_size[1] - margin
    cols = []
    for p in ((X, Y, 0.0), (X, -Y, 0.0), (-X, Y, 0.0), (-X, -Y, 0.0)):
        for a in 2 * np.pi * np.arange(facets) / facets:
            f = np.array([mu * np.cos(a), mu * np.sin(a), 1.0])
            cols.append(np.concatenate([f, np.cross(p, f)]))
    return np.array(cols).T


def test_yaw_rows_are_the_corner_contact_cone():
    """yaw = True: a wrench satisfies the rows iff four corner forces inside their pyramids produce
    it (LP on the generators); its non-yaw faces are exactly the rows without yaw."""
    mu, margin = 0.3, 0.005
    rows = sole_wrench_rows(mu, HALF, 4, np.pi / 4, margin, 0.0, yaw=True)
    G = _generators(mu, HALF, margin)
    assert np.max(rows.C @ G - rows.d[:, None]) < 1e-12                   # every generator inside
    rng = np.random.default_rng(15)
    agree = {True: 0, False: 0}
    for _ in range(400):
        w = np.concatenate([rng.normal(scale=[3, 3, 1]) + [0, 0, 20], rng.normal(scale=[0.5, 0.5, 0.3])])
        worst = rows.residual(w).max()
        if abs(worst) < 1e-6:
            continue
        lp = linprog(np.zeros(G.shape[1]), A_eq=G, b_eq=w, bounds=(0, None), method="highs")
        assert (worst < 0) == (lp.status == 0)
        agree[worst < 0] += 1
    assert agree[True] > 20 and agree[False] > 20
    plain = sole_wrench_rows(mu, HALF, 4, np.pi / 4, margin, 0.0)
    no_yaw = np.array([k != "yaw" for k in rows.kind])
    assert rows.kind.count("yaw") > 0
    a, b = np.unique(np.round(rows.C[no_yaw], 9), axis=0), np.unique(np.round(plain.C, 9), axis=0)
    np.testing.assert_array_equal(a, b)


def test_rotations_and_metrics_over_a_log():
    """World-axes wrenches of a tilted sole: rows on the world wrench = rows on the sole wrench;
    CoP margin and friction ratio over an (N, 6) log equal their per-row definitions; NaN when
    the sole carries less than the load threshold."""
    rng = np.random.default_rng(4)
    rows = sole_wrench_rows(0.7, HALF, 6, 0.0, 0.0, 1.0)
    R = np.stack([pin.rpy.rpyToMatrix(*rng.normal(scale=0.3, size=3)) for _ in range(2)])
    w_sole = np.column_stack([rng.normal(size=(50, 2)) * 5, rng.uniform(-2, 30, 50), rng.normal(size=(50, 3))])
    w_sole[0, 2] = 0.05
    for i in range(2):
        w_world = np.column_stack([w_sole[:, :3] @ R[i].T, w_sole[:, 3:] @ R[i].T])
        np.testing.assert_allclose(wrench_to_sole(w_world, R[i]), w_sole, atol=1e-12)
        np.testing.assert_allclose(w_world @ rows.world_rows(R[i]).T, w_sole @ rows.C.T, atol=1e-12)
    both = rows_to_world(np.stack([rows.C, rows.C]), R)
    np.testing.assert_allclose(both[1], rows.world_rows(R[1]), atol=0)
    Z = rng.normal(size=(12, 3))
    Zs = columns_to_sole(Z, R)
    for i, c in itertools.product(range(2), range(3)):
        np.testing.assert_allclose(Zs[i, :, c], wrench_to_sole(Z[6 * i:6 * i + 6, c], R[i]), atol=1e-14)
    margin, ratio = cop_margin(w_sole, HALF), friction_ratio(w_sole)
    for w, m, r in zip(w_sole, margin, ratio):
        if w[2] > 0.1:
            cop = np.array([-w[4] / w[2], w[3] / w[2]])
            assert m == pytest.approx(np.min(HALF - np.abs(cop)), rel=1e-14)
            assert r == pytest.approx(np.hypot(w[0], w[1]) / w[2], rel=1e-14)
        else:
            assert np.isnan(m) and np.isnan(r)
    assert np.isnan(margin[0]) and np.isfinite(margin).sum() > 30
