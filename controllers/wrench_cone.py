"""The contact wrench cone of a rectangular sole (used by ``rns-ns``'s foot-force QP)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

__all__ = ["contact_wrench_cone"]


def contact_wrench_cone(mu: float, half_size, faces: int, margin: float, f_min: float):
    """Rows C₀ (k, 6) on a sole-frame wrench w' = [f'; m'] (moment about the sole centre) and
    bounds d, C₀ w' ≤ d [N]: the contact wrench cone of the sole rectangle shrunk by ``margin``.

    The cone is spanned by the four corner point contacts (±X, ±Y, 0), X = h_x − δ, Y = h_y − δ,
    each with a friction pyramid of ``faces`` edges inscribed in its Coulomb cone, edges
    (μ cos φ_j, μ sin φ_j, 1), φ_j = 2πj/faces (faces = 4: |f_x| + |f_y| ≤ μ f_z, MuJoCo's own
    pyramidal cone). Its face representation — the friction pyramid of the resultant, the CoP
    inside the shrunk rectangle (|m'_y| ≤ X f'_z, |m'_x| ≤ Y f'_z) and the yaw-moment bounds that
    couple m'_z with f' and m' (Caron, Pham, Nakamura, ICRA 2015) — is computed once with qhull
    from the 4·faces generators at f'_z = 1; rows are scaled to −1 on f'_z, i.e. to newtons.
    A last row asks f'_z ≥ f_min.
    """
    X, Y = half_size[0] - margin, half_size[1] - margin
    phi = 2.0 * np.pi * np.arange(faces) / faces
    edges = np.stack([mu * np.cos(phi), mu * np.sin(phi), np.ones(faces)], axis=1)
    points = []
    for p in ((X, Y, 0.0), (X, -Y, 0.0), (-X, Y, 0.0), (-X, -Y, 0.0)):
        moments = np.cross(np.array(p), edges)                      # corner moments about the centre
        points.append(np.column_stack([edges[:, :2], moments]))     # (f_x, f_y, m_x, m_y, m_z) at f_z = 1
    eq = ConvexHull(np.vstack(points)).equations                    # a·y + b ≤ 0, b < 0 (centre inside)
    rows = np.column_stack([eq[:, 0], eq[:, 1], eq[:, 5], eq[:, 2], eq[:, 3], eq[:, 4]]) / -eq[:, 5:6]
    rows = np.unique(np.round(rows, 12), axis=0)                    # qhull splits facets into simplices
    rows = np.vstack([rows, [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]])
    d = np.zeros(len(rows))
    d[-1] = -f_min
    return rows, d
