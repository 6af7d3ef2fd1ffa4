"""The wrench a rectangular sole can exert: its constraint rows ``C w ≤ d`` and its support metrics.

``w = [f; m]`` is the wrench **on the robot** at the sole centre in the **sole frame** (moment
about the centre, z the sole normal); world-axes wrenches are rotated once by
:func:`wrench_to_sole` (vectors) or :func:`columns_to_sole` (maps), or the rows are rotated
instead by :meth:`SoleWrenchRows.world_rows`. The model (docs/conventions.md, "contact wrench"):

* friction pyramid of ``n`` facets inscribed in the Coulomb cone ``|f_t| ≤ μ f_z``, facet normals
  at ``ψ_k = phase + 2πk/n``::

      (cos ψ_k f_x + sin ψ_k f_y) / (μ cos(π/n)) − f_z ≤ 0            (W1)

  (phase 0: facets on the axes, ``|f_x|, |f_y| ≤ μ/√2 f_z`` for n = 4; phase π/n: edges on the
  axes, ``|f_x| + |f_y| ≤ μ f_z`` for n = 4, MuJoCo's pyramidal cone);
* centre of pressure ``(−m_y/f_z, m_x/f_z)`` inside the sole rectangle shrunk by the margin δ,
  ``X = h_x − δ``, ``Y = h_y − δ``::

      ± m_y / X − f_z ≤ 0,   ± m_x / Y − f_z ≤ 0                       (W2)

* normal force ``−f_z ≤ −f_min``                                          (W3)
* optionally (``yaw = True``) the yaw-moment faces that couple ``m_z`` with f and m: (W1)-(W3)
  and these are then the face representation of the contact wrench cone of four corner point
  contacts ``(±X, ±Y, 0)`` each in its pyramid (Caron, Pham, Nakamura, ICRA 2015), computed once
  with qhull from the ``4 n`` generators at ``f_z = 1``                        (W4)

Every row is scaled to −1 on ``f_z`` (rows in newtons). Without (W4) the rows are the exact
product "pyramid × CoP rectangle" (the projection of the cone of (W4) on ``(f, m_x, m_y)``: a
sole that satisfies them can still spin about its normal once ``m_z`` exceeds what the corners'
friction holds).

Metrics over a log (vectorised, (N, 6) arrays): :func:`cop_margin` [m] and
:func:`friction_ratio` ``|f_t| / f_z`` (the Coulomb cone, not the pyramid), NaN where the sole is
pressed by less than ``min_load``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from wbc.tasks.base import constant

KINDS = ("friction", "cop", "normal", "yaw")
MIN_SOLE_LOAD = 0.1         # [N] a sole pressed by less carries no load: no CoP, no friction ratio


@dataclass(frozen=True)
class SoleWrenchRows:
    """Rows ``C`` (k × 6) and bounds ``d`` (k) of ``C w ≤ d`` on the sole-frame wrench [f; m]
    [N], and the kind of every row (one of :data:`KINDS`)."""

    C: np.ndarray
    d: np.ndarray
    kind: tuple[str, ...]

    def rows(self, kind: str) -> np.ndarray:
        """Indices of the rows of one kind."""
        return np.array([i for i, k in enumerate(self.kind) if k == kind], dtype=int)

    def world_rows(self, R: np.ndarray) -> np.ndarray:
        """The rows on the world-axes wrench, ``C · blkdiag(Rᵀ, Rᵀ)`` (R: sole orientation, 3×3,
        or a stack (nf, 3, 3) giving (nf, k, 6))."""
        return rows_to_world(self.C, R)

    def residual(self, w_sole: np.ndarray) -> np.ndarray:
        """``C w − d`` [N] of sole-frame wrenches (…, 6) → (…, k); ≤ 0: admissible."""
        return w_sole @ self.C.T - self.d


def friction_normals(facets: int, phase: float) -> np.ndarray:
    """(n × 2) facet normals ``(cos ψ_k, sin ψ_k)``, ψ_k = phase + 2πk/n (exact zeros kept)."""
    psi = phase + 2.0 * np.pi * np.arange(facets) / facets
    n = np.column_stack([np.cos(psi), np.sin(psi)])
    n[np.abs(n) < 1e-15] = 0.0
    return n


def _corner_cone_faces(mu, X, Y, facets, phase):
    """The faces (W1)-(W2)-(W4) of the corner-contact cone, by qhull, rows scaled to −1 on f_z
    and unique to 12 decimals (qhull splits facets into simplices); sorted (np.unique)."""
    phi = phase - math.pi / facets + 2.0 * np.pi * np.arange(facets) / facets   # pyramid edges
    edges = np.stack([mu * np.cos(phi), mu * np.sin(phi), np.ones(facets)], axis=1)
    points = []
    for p in ((X, Y, 0.0), (X, -Y, 0.0), (-X, Y, 0.0), (-X, -Y, 0.0)):
        moments = np.cross(np.array(p), edges)                      # corner moments about the centre
        points.append(np.column_stack([edges[:, :2], moments]))     # (f_x, f_y, m_x, m_y, m_z) at f_z = 1
    eq = ConvexHull(np.vstack(points)).equations                    # a·y + b ≤ 0, b < 0 (centre inside)
    rows = np.column_stack([eq[:, 0], eq[:, 1], eq[:, 5], eq[:, 2], eq[:, 3], eq[:, 4]]) / -eq[:, 5:6]
    return np.unique(np.round(rows, 12), axis=0)


def _kind_of(row: np.ndarray) -> str:
    if row[5] != 0.0:
        return "yaw"
    if row[3] != 0.0 or row[4] != 0.0:
        return "cop"
    return "friction"


def sole_wrench_rows(mu: float, half_size, facets: int = 4, phase: float = 0.0, margin: float = 0.0,
                     f_min: float = 0.0, yaw: bool = False) -> SoleWrenchRows:
    """The rows of (W1)-(W3) (``yaw``: and (W4)) of a sole of half sizes ``half_size`` (x, y) [m]
    with friction ``mu``, ``facets`` pyramid facets at ``phase`` [rad], the CoP ``margin`` δ [m]
    and the least normal force ``f_min`` [N].

    Order without ``yaw``: n friction rows (k = 0 … n−1), four CoP rows (+m_y, −m_y, +m_x, −m_x),
    the normal row; with ``yaw``: the cone's faces as qhull gives them (sorted), the normal row.
    """
    X, Y = float(half_size[0]) - margin, float(half_size[1]) - margin
    if yaw:
        C = _corner_cone_faces(mu, X, Y, facets, phase)
        kind = [_kind_of(r) for r in C]
    else:
        C = np.zeros((facets + 4, 6))
        C[:facets, :2] = friction_normals(facets, phase) / (mu * math.cos(math.pi / facets))
        C[:, 2] = -1.0
        C[facets, 4], C[facets + 1, 4] = 1.0 / X, -1.0 / X           # ±m_y / X − f_z ≤ 0
        C[facets + 2, 3], C[facets + 3, 3] = 1.0 / Y, -1.0 / Y       # ±m_x / Y − f_z ≤ 0
        kind = ["friction"] * facets + ["cop"] * 4
    C = np.vstack([C, [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]])              # −f_z ≤ −f_min
    d = np.zeros(len(C))
    d[-1] = -f_min
    return SoleWrenchRows(C=constant(C), d=constant(d), kind=(*kind, "normal"))


# -- the sole rotation ------------------------------------------------------------------------------
def rows_to_world(C: np.ndarray, R: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Rows on sole-frame wrenches → rows on world-axes wrenches, ``C · blkdiag(Rᵀ, Rᵀ)``:
    C (k, 6) or per foot (nf, k, 6), R (3, 3) or (nf, 3, 3) → (…, k, 6) (into ``out`` if given,
    C-contiguous). The force and moment halves of every row are rotated in one product."""
    C = np.ascontiguousarray(C)
    if out is None:
        out = np.empty(np.broadcast_shapes(C.shape[:-2], R.shape[:-2]) + C.shape[-2:])
    k = C.shape[-2]
    np.matmul(C.reshape(*C.shape[:-2], 2 * k, 3), np.swapaxes(R, -1, -2),
              out=out.reshape(*out.shape[:-2], 2 * k, 3))
    return out


def wrench_to_sole(F: np.ndarray, R: np.ndarray) -> np.ndarray:
    """World-axes wrenches [f; m] → sole frame [Rᵀf; Rᵀm]: F (…, 6), R (…, 3, 3) → (…, 6)."""
    return (F.reshape(*F.shape[:-1], 2, 3) @ R).reshape(F.shape)


def columns_to_sole(Z: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Maps to per-foot world wrenches → maps to sole-frame wrenches: Z (nf·6, k) or (nf, 6, k),
    R (nf, 3, 3) → (nf, 6, k) = blkdiag(Rᵀ, Rᵀ) Z per foot."""
    nf, k = R.shape[0], Z.shape[-1]
    return (np.swapaxes(R, 1, 2)[:, None] @ Z.reshape(nf, 2, 3, k)).reshape(nf, 6, k)


# -- metrics over a log ----------------------------------------------------------------------------
def _loaded(w_sole: np.ndarray, min_load: float) -> np.ndarray:
    return w_sole[..., 2] > min_load


def cop_margin(w_sole: np.ndarray, half_size, min_load: float = MIN_SOLE_LOAD) -> np.ndarray:
    """Distance of the CoP ``(−m_y/f_z, m_x/f_z)`` to the nearest sole edge [m] (negative: outside)
    of sole-frame wrenches (…, 6); NaN where ``f_z ≤ min_load``."""
    w = np.asarray(w_sole, dtype=float)
    loaded = _loaded(w, min_load)
    fz = np.where(loaded, w[..., 2], 1.0)
    cop = np.stack([-w[..., 4] / fz, w[..., 3] / fz], axis=-1)
    margin = np.min(np.asarray(half_size, dtype=float) - np.abs(cop), axis=-1)
    return np.where(loaded, margin, np.nan)


def friction_ratio(w_sole: np.ndarray, min_load: float = MIN_SOLE_LOAD) -> np.ndarray:
    """``|f_t| / f_z`` of sole-frame wrenches (…, 6) (≤ μ: inside the Coulomb cone); NaN where
    ``f_z ≤ min_load``."""
    w = np.asarray(w_sole, dtype=float)
    loaded = _loaded(w, min_load)
    fz = np.where(loaded, w[..., 2], 1.0)
    return np.where(loaded, np.hypot(w[..., 0], w[..., 1]) / fz, np.nan)


def foot_support(wrench: np.ndarray, R: np.ndarray, half_size: np.ndarray, min_load: float = MIN_SOLE_LOAD):
    """CoP margin to the sole edge [m] (negative = CoP outside) and |f_t|/f_n of one foot, for one
    step (floats) or vectorised over a log (``wrench`` (N, 6), ``R`` (N, 3, 3) → two (N) arrays).

    ``wrench`` = [force; moment about the sole centre] on the robot, world axes; ``R`` the sole
    orientation. CoP in the sole frame: (−m_y/f_z, m_x/f_z). A sole pressed by less than
    ``min_load`` [N] has neither: both are NaN (the summary counts such steps, see
    ``sole_unloaded_frac``), never a made-up number. Computed by
    :func:`cop_margin` and :func:`friction_ratio`.
    """
    w = wrench_to_sole(np.asarray(wrench, dtype=float), np.asarray(R, dtype=float))
    margin = cop_margin(w, half_size, min_load)
    ratio = friction_ratio(w, min_load)
    if w.ndim == 1:
        return float(margin), float(ratio)
    return margin, ratio
