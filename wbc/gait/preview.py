"""Kajita's preview control of the ZMP on the cart-table model (docs/walking.md, eqs. (W1)–(W6)).

The CoM moves at constant height ``z_c`` above the support (linear inverted pendulum); per
horizontal axis the state ``x = (c, ċ, c̈)`` is driven by the jerk ``u`` held over one period
``T``, and the cart-table ZMP is ``p = c − (z_c/g) c̈`` (W1):

    x(k+1) = A x(k) + B u(k),   p(k) = C x(k).

The controller minimises ``Σ Q_e e(k)² + R Δu(k)²`` with ``e = p − p_ref`` over an infinite
horizon and knows the reference ``N`` periods ahead (Katayama et al. 1985; Kajita et al. 2003).
Its gains come from the discrete algebraic Riccati equation of the incremental system
augmented with the tracking error (W3); the law, summed from the incremental one, is the
integral action plus state feedback plus preview of the reference (W4):

    u(k) = −K_i Σ_{i≤k} e(i) − K_x x(k) − Σ_{j=1..N} G_d(j) p_ref(k+j).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

GRAVITY = 9.81


def cart_table(period: float, z_c: float, g: float = GRAVITY) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of one axis of the cart-table model with jerk input held over ``period`` (W1)."""
    T = period
    A = np.array([[1.0, T, T * T / 2.0], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    B = np.array([T**3 / 6.0, T * T / 2.0, T])
    C = np.array([1.0, 0.0, -z_c / g])
    return A, B, C


@dataclass(frozen=True)
class PreviewGains:
    """The gains of the preview law (W4): integral ``k_i``, state ``k_x`` (3,), preview ``g_d`` (N,)."""

    period: float
    z_c: float
    k_i: float
    k_x: np.ndarray
    g_d: np.ndarray

    @property
    def horizon_steps(self) -> int:
        return int(self.g_d.size)


def preview_gains(period: float, z_c: float, horizon: float, q_zmp: float = 1.0,
                  r_jerk: float = 1e-6, g: float = GRAVITY) -> PreviewGains:
    """The gains of (W4) from the Riccati equation of the augmented incremental system (W2)–(W5).

    Augmented state ``X = (e, Δx)``: ``Ã = [[1, C A], [0, A]]``, ``B̃ = (C B, B)``,
    ``Q̃ = diag(q_zmp, 0, 0, 0)``; ``P`` solves the DARE, ``K̃ = (R + B̃ᵀPB̃)⁻¹ B̃ᵀ P Ã = (k_i, k_x)``;
    with ``A_c = Ã − B̃ K̃`` the preview gains are ``G_d(j) = −(R + B̃ᵀPB̃)⁻¹ B̃ᵀ (A_cᵀ)^{j−1} P Ĩ``,
    ``Ĩ = (1, 0, 0, 0)``, for j = 1 … N (N = round(horizon / period)).
    """
    A, B, C = cart_table(period, z_c, g)
    At = np.zeros((4, 4))
    At[0, 0] = 1.0
    At[0, 1:] = C @ A
    At[1:, 1:] = A
    Bt = np.concatenate(([C @ B], B)).reshape(4, 1)
    Qt = np.zeros((4, 4))
    Qt[0, 0] = q_zmp
    R = np.array([[r_jerk]])
    P = solve_discrete_are(At, Bt, Qt, R)
    s = float(R[0, 0] + (Bt.T @ P @ Bt)[0, 0])
    K = (Bt.T @ P @ At).ravel() / s
    Ac = At - Bt @ K.reshape(1, 4)
    n = max(1, int(round(horizon / period)))
    g_d = np.empty(n)
    X = P[:, 0].copy()                      # P Ĩ
    for j in range(n):
        g_d[j] = -float(Bt[:, 0] @ X) / s
        X = Ac.T @ X
    return PreviewGains(period=period, z_c=z_c, k_i=float(K[0]), k_x=K[1:].copy(), g_d=g_d)


def preview_com(zmp_ref: np.ndarray, c0: np.ndarray, gains: PreviewGains,
                g: float = GRAVITY) -> tuple[np.ndarray, np.ndarray]:
    """The CoM of the preview law (W4) tracking ``zmp_ref`` (K, d) sampled every ``gains.period``,
    starting at rest at ``c0`` (d,) with the ZMP under it (``zmp_ref[0]`` should equal ``c0``).

    Returns the states (K + 1, 3, d) = (c, ċ, c̈) at the samples and the jerks (K, d) held over each
    period. The law runs on deviations from the initial rest state (x − (c0, 0, 0),
    p_ref − c0): the summed law (W4) is then exactly the incremental optimum started at rest. The
    reference is held at its last value beyond its end for the preview.
    """
    ref = np.asarray(zmp_ref, dtype=float)
    if ref.ndim == 1:
        ref = ref[:, None]
    c0 = np.asarray(c0, dtype=float).reshape(-1)
    K, d = ref.shape
    N = gains.horizon_steps
    A, B, C = cart_table(gains.period, gains.z_c, g)
    dev = ref - c0
    padded = np.concatenate((dev, np.repeat(dev[-1:], N, axis=0)))
    windows = np.lib.stride_tricks.sliding_window_view(padded[1:], N, axis=0)   # (K, d, N): ref(k+1 … k+N)
    preview = windows @ gains.g_d                                              # (K, d)
    x = np.zeros((3, d))
    states = np.empty((K + 1, 3, d))
    jerks = np.empty((K, d))
    e_sum = np.zeros(d)
    states[0] = x
    for k in range(K):
        e_sum += C @ x - dev[k]
        u = -gains.k_i * e_sum - gains.k_x @ x - preview[k]
        jerks[k] = u
        x = A @ x + np.outer(B, u)
        states[k + 1] = x
    states[:, 0, :] += c0
    return states, jerks


class CartTableTrajectory:
    """The piecewise-cubic CoM of (W4) in continuous time: on [t_k, t_k + T) the jerk is u(k), so
    ``c(t_k + τ) = c + ċ τ + c̈ τ²/2 + u τ³/6`` (exactly the discrete model at the samples), and
    c, ċ, c̈ are continuous (C²). Before ``t0`` the first state, after the last sample the last
    state advanced at zero jerk."""

    def __init__(self, t0: float, period: float, states: np.ndarray, jerks: np.ndarray):
        self.t0, self.period = float(t0), float(period)
        self.states, self.jerks = states, jerks

    @property
    def t_end(self) -> float:
        return self.t0 + self.period * self.jerks.shape[0]

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(c, ċ, c̈) at time ``t``, each (d,)."""
        K = self.jerks.shape[0]
        s = (t - self.t0) / self.period
        if s <= 0.0:
            x = self.states[0]
            return x[0].copy(), x[1].copy(), x[2].copy()
        k = min(int(np.floor(s)), K)
        tau = t - (self.t0 + k * self.period)
        x = self.states[k]
        u = self.jerks[k] if k < K else np.zeros(x.shape[1])
        c = x[0] + x[1] * tau + x[2] * tau * tau / 2.0 + u * tau**3 / 6.0
        v = x[1] + x[2] * tau + u * tau * tau / 2.0
        a = x[2] + u * tau
        return c, v, a
