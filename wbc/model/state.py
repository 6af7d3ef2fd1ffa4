"""RobotState: one cache of the robot's kinematics and dynamics per control step.

Computed by :meth:`wbc.model.robot.Robot.update` with, in this order, Pinocchio's
``computeAllTerms`` (M, both triangles; nle, joint Jacobians, CoM and its Jacobian, centroidal
map A_G and momentum h_G, zero-acceleration kinematics for the drifts), ``updateFramePlacements``
+ ``getFrameJacobian`` + ``getFrameClassicalAcceleration`` for every hand and foot frame, and
``dccrba`` (Ȧ_G). Nothing is recomputed by tasks or controllers.

Conventions: Pinocchio coordinates (v = [v_base_local(3), ω_base_local(3), θ̇(20)]);
Jacobians in LOCAL_WORLD_ALIGNED (frame origin, world axes), 6-D ones ordered [linear; angular];
centroidal quantities about the CoM, world axes, ordered [linear p; angular l_c].
All arrays are read-only views, made once, of buffers that each update overwrites: M, nle, com and
p_base are views of the robot's Pinocchio ``Data`` itself (no copy; any Pinocchio call on
``robot.data`` overwrites them too), the others C-order buffers allocated once per robot (:meth:`RobotState.copy` keeps a snapshot). Units: m, s, kg, N, N·m.
"""

from __future__ import annotations

from functools import cached_property
from typing import Protocol

import numpy as np
from scipy.linalg import lapack

from wbc.linalg import cholesky_inverse


class RobotShape(Protocol):
    """What a state needs of its robot (:class:`wbc.model.robot.Robot` is one)."""

    nq: int
    nv: int
    mass: float
    gravity: np.ndarray
    hand_names: tuple[str, ...]
    foot_names: tuple[str, ...]


def _shapes(nq: int, nv: int, nh: int, nf: int) -> dict[str, tuple[int, ...]]:
    """Name → shape of every buffer (nh hands, nf feet)."""
    return {
        "q": (nq,), "v": (nv,), "M": (nv, nv), "nle": (nv,), "g": (nv,),
        "com": (3,), "com_vel": (3,), "J_com": (3, nv), "com_drift": (3,),
        "A_G": (6, nv), "dA_G": (6, nv), "h_G": (6,), "p_base": (3,), "R_base": (3, 3),
        "hand_pos": (nh, 3), "hand_vel": (nh, 3), "hand_jac": (nh, 3, nv), "hand_drift": (nh, 3),
        "foot_pos": (nf, 3), "foot_rot": (nf, 3, 3), "foot_vel": (nf, 6), "foot_jac": (nf, 6, nv),
        "foot_drift": (nf, 6),
    }


PINOCCHIO_VIEWS = ("M", "nle", "com", "p_base")
_CACHED = ("M_cho", "M_inv", "Ml_cho", "g")
# The rows that multiply v in :meth:`RobotState.derive`, in this order, are views of one C-order
# block, and their products (J v, Ȧ_G v) views of one vector: the lean path forms them all with
# one matrix-vector product (:meth:`RobotState.derive_lean`).
_V_ROWS = (("hand_jac", "hand_vel"), ("foot_jac", "foot_vel"), ("dA_G", "com_drift"))


def _fused(shapes: dict[str, tuple[int, ...]], nv: int) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The block of :data:`_V_ROWS` (rows × nv), its product vector and the name → view of each;
    ``com_drift`` views the linear three of the Ȧ_G v rows (the angular three are scratch)."""
    n = {rows: int(np.prod(shapes[rows][:-1])) for rows, _ in _V_ROWS}
    block, product, views, start = np.zeros((sum(n.values()), nv)), np.zeros(sum(n.values())), {}, 0
    for rows, out in _V_ROWS:
        views[rows] = block[start:start + n[rows]].reshape(shapes[rows])
        views[out] = product[start:start + int(np.prod(shapes[out]))].reshape(shapes[out])
        start += n[rows]
    return block, product, views


class RobotState:
    """Everything a controller needs at time ``t``, as read-only arrays.

    Attributes (shapes for HOAP-2: nv = 26, nj = 20, two hands, two feet):
    q (27), v (26), M (26×26) joint-space inertia, nle (26) = C v + g, g (26) gravity,
    mass [kg], com (3), com_vel (3), J_com (3×26), com_drift (3) = J̇_com v,
    A_G (6×26), dA_G (6×26), h_G (6) = A_G v = [p; l_c],
    p_base (3), R_base (3×3),
    hand_pos (nh×3), hand_vel (nh×3), hand_jac (nh×3×26), hand_drift (nh×3) = J̇ v,
    foot_pos (nf×3), foot_rot (nf×3×3), foot_vel (nf×6), foot_jac (nf×6×26), foot_drift (nf×6).

    One object per :class:`~wbc.model.robot.Robot`, its arrays allocated once: every
    ``Robot.update`` overwrites them in place (as Pinocchio overwrites its ``Data``), so a
    state read after the next update shows the new step. :meth:`copy` keeps a snapshot.
    """

    def __init__(self, robot: RobotShape, pinocchio: dict[str, np.ndarray] | None = None):
        """``pinocchio``: name → array of the robot's Pinocchio ``Data`` to view instead of an own
        buffer (the names of :data:`PINOCCHIO_VIEWS`); None: own buffers for everything (a snapshot)."""
        self.robot = robot
        self.t = 0.0
        self.mass = robot.mass
        nh, nf = len(robot.hand_names), len(robot.foot_names)
        shapes = _shapes(robot.nq, robot.nv, nh, nf)
        pinocchio = pinocchio or {}
        self._v_rows, self._v_product, fused = _fused(shapes, robot.nv)
        self._com_drift_at = self._v_product.size - 6          # where Ȧ_G v starts in the product
        # writable buffers (filled by Robot.update, or Pinocchio's own) and the read-only views handed out
        self.buffers: dict[str, np.ndarray] = {
            k: pinocchio[k] if k in pinocchio else fused[k] if k in fused else np.zeros(shape)
            for k, shape in shapes.items()}
        self._views = {}
        for name, buf in self.buffers.items():
            if buf.shape != shapes[name]:
                raise ValueError(f"RobotState.{name}: Pinocchio gives shape {buf.shape}, expected {shapes[name]}")
            view = buf.view()
            view.flags.writeable = False
            self._views[name] = view
            if name not in _CACHED:                 # g is filled on first use (cached_property)
                setattr(self, name, view)

    def derive(self, t: float) -> None:
        """Called by the robot once the Pinocchio results are in :attr:`buffers`: sets t, the
        derived arrays (hand and foot velocities J v, J̇_com v) and drops the last step's caches.

        The reference form: one product per array, as the equations read."""
        w = self.buffers
        self.t = float(t)
        cache = self.__dict__
        for name in _CACHED:
            if name in cache:
                del cache[name]
        np.matmul(w["hand_jac"], w["v"], out=w["hand_vel"])
        np.matmul(w["foot_jac"], w["v"], out=w["foot_vel"])
        # J̇_com v is the linear rows of Ȧ_G v divided by the mass (A_G linear rows = m J_com).
        cd = np.matmul(w["dA_G"][:3], w["v"], out=w["com_drift"])
        np.divide(cd, self.mass, out=cd)

    def derive_lean(self, t: float) -> None:
        """:meth:`derive` with one product: [hand J; foot J; Ȧ_G] v into the one vector the
        velocities and J̇_com v view, then the Ȧ_G v linear rows divided by the mass in place
        (the same values; the last bits may differ from :meth:`derive`'s separate products)."""
        self.t = float(t)
        cache = self.__dict__
        for name in _CACHED:
            cache.pop(name, None)
        product = np.dot(self._v_rows, self.buffers["v"], out=self._v_product)
        k = self._com_drift_at
        np.divide(product[k:k + 3], self.mass, out=product[k:k + 3])

    def copy(self) -> RobotState:
        """A snapshot (own buffers) that later updates of the robot leave unchanged."""
        new = RobotState(self.robot)
        self.g                                      # noqa: B018 - fill the lazy buffer first
        for name, buf in self.buffers.items():
            np.copyto(new.buffers[name], buf)
        new.t = self.t
        return new

    @cached_property
    def g(self) -> np.ndarray:
        """Generalized gravity (nv) from the CoM Jacobian: g = −m J_comᵀ g_vec (exact, no extra
        RNEA), computed on first use in this step, read-only."""
        g = np.matmul(self.buffers["J_com"].T, self.robot.gravity, out=self.buffers["g"])
        np.multiply(g, -self.mass, out=g)
        return self._views["g"]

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
        inv = cholesky_inverse(self.M_cho)
        inv.flags.writeable = False
        return inv

    @cached_property
    def Ml_cho(self) -> np.ndarray:
        """Lower Cholesky factor of the link block M_l = M[6:, 6:]."""
        return _cholesky(self.M[6:, 6:])

    def solve_Ml(self, b: np.ndarray) -> np.ndarray:
        """M_l⁻¹ b by the cached Cholesky factor of the link block."""
        return _cho_solve(self.Ml_cho, b)


def _cholesky(A: np.ndarray) -> np.ndarray:
    """The lower Cholesky factor of A, read-only (a controller reads it, never writes it)."""
    c, info = lapack.dpotrf(A, lower=1, clean=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"mass matrix not positive definite (potrf info {info})")
    c.flags.writeable = False
    return c


def _cho_solve(c: np.ndarray, b: np.ndarray) -> np.ndarray:
    x, info = lapack.dpotrs(c, b, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"potrs info {info}")
    return x
