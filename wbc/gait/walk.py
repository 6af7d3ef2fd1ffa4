"""A walk from its footstep plan: timing, ZMP reference, CoM, swing soles and contact schedule
(docs/walking.md). Pure computation: the scenario builds it once; controllers never see it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wbc.errors import ScenarioError
from wbc.gait.footsteps import Footstep, Pose2, Reach, check_reach
from wbc.gait.preview import GRAVITY, CartTableTrajectory, PreviewGains, preview_com, preview_gains
from wbc.gait.schedule import FootSchedule, foot_schedule
from wbc.gait.swing import SwingTrajectory, blend


@dataclass(frozen=True)
class Timing:
    """When the walk happens [s] (docs/walking.md, "Timing"): it starts at ``start`` with a ZMP
    shift of ``shift_time`` onto the first stance sole; each step lasts ``step_time``, of which
    the last ``double_support`` is double support; after the last touch-down the ZMP shifts back
    between the feet over ``shift_time``. ``apex``: swing height [m] above the higher sole."""

    start: float
    shift_time: float
    step_time: float
    double_support: float
    apex: float

    @property
    def single_support(self) -> float:
        return self.step_time - self.double_support

    def liftoff(self, i: int) -> float:
        return self.start + self.shift_time + i * self.step_time

    def touchdown(self, i: int) -> float:
        return self.liftoff(i) + self.single_support

    def end(self, n: int) -> float:
        """The end of the walk of ``n`` steps: the final ZMP shift done."""
        return self.touchdown(n - 1) + self.shift_time if n else self.start


@dataclass(frozen=True)
class Generator:
    """Preview-control settings (docs/walking.md, (W2)–(W4)): sample ``period`` [s], preview
    ``horizon`` [s], weights ``q_zmp`` of the ZMP error and ``r_jerk`` of the jerk increment."""

    period: float = 0.005
    horizon: float = 1.6
    q_zmp: float = 1.0
    r_jerk: float = 1e-6


def check_timing(timing: Timing, generator: Generator, hip_height: float, duration: float, n_steps: int,
                 source: str) -> None:
    """One-line refusals of a timing the walk cannot have (docs/walking.md, "What the robot can take")."""
    if timing.double_support < generator.period:
        raise ScenarioError(source, "walk.double_support", f"a time >= the preview period {generator.period:g} s",
                            timing.double_support)
    if timing.step_time < timing.double_support + 2 * generator.period:
        raise ScenarioError(source, "walk.step_time", f"a time > the double support {timing.double_support:g} s "
                            f"(single support of at least 2 preview periods)", timing.step_time)
    if timing.shift_time < timing.double_support:
        raise ScenarioError(source, "walk.shift_time", f"a time >= the double support {timing.double_support:g} s",
                            timing.shift_time)
    if not 0.0 < timing.apex <= hip_height / 2.0:
        raise ScenarioError(source, "walk.apex_height", f"a height in (0, {hip_height / 2.0:.4g}] m (half the "
                            "hip height)", timing.apex)
    end = timing.end(n_steps)
    if end > duration + 1e-9:
        raise ScenarioError(source, "walk", f"a walk that ends by the scenario's duration ({duration:g} s)",
                            f"it ends at {end:.6g} s")


class Breakpoints:
    """A piecewise function through (t_j, v_j): linear between breakpoints (``smooth``: the
    minimum-jerk blend, C²), held before the first and after the last."""

    def __init__(self, times: Sequence[float], values: Sequence, smooth: bool = False):
        self.t = np.asarray(times, dtype=float)
        self.v = np.asarray(values, dtype=float)
        self.smooth = smooth

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(value, rate, second derivative) at ``t``."""
        t_, v = self.t, self.v
        zero = np.zeros_like(v[0])
        if t <= t_[0]:
            return v[0].copy(), zero, zero.copy()
        if t >= t_[-1]:
            return v[-1].copy(), zero, zero.copy()
        j = int(np.searchsorted(t_, t, side="right")) - 1
        T = t_[j + 1] - t_[j]
        d = v[j + 1] - v[j]
        tau = (t - t_[j]) / T
        if not self.smooth:
            return v[j] + d * tau, d / T, zero
        s, ds, dds = blend(tau)
        return v[j] + d * s, d * ds / T, d * dds / (T * T)

    def sampled(self, times: np.ndarray) -> np.ndarray:
        """The values at ``times`` (linear pieces only)."""
        return np.stack([np.interp(times, self.t, self.v[:, i]) for i in range(self.v.shape[1])], axis=1)


@dataclass(frozen=True, eq=False)
class Walk:
    """The references of one walk: its steps and timing, the ZMP reference (W11), the CoM (W4)
    with its height (W12), and per foot the contact schedule with the swing soles (W9). Two walks
    are equal when their plans, timing, gains and sampled trajectories are identical."""

    steps: tuple[Footstep, ...]
    initial: dict[str, Pose2]
    timing: Timing
    gains: PreviewGains
    zmp_ref: Breakpoints
    com_xy: CartTableTrajectory
    com_z: Breakpoints
    schedules: dict[str, FootSchedule]

    def __eq__(self, other) -> bool:
        if not isinstance(other, Walk):
            return NotImplemented
        arrays = lambda w: (w.com_xy.states, w.com_xy.jerks, w.zmp_ref.t, w.zmp_ref.v, w.com_z.t, w.com_z.v,  # noqa: E731
                            w.gains.k_x, w.gains.g_d)
        return ((self.steps, self.initial, self.timing, self.schedules, self.gains.k_i, self.gains.z_c)
                == (other.steps, other.initial, other.timing, other.schedules, other.gains.k_i, other.gains.z_c)
                and all(np.array_equal(a, b) for a, b in zip(arrays(self), arrays(other))))

    __hash__ = None  # type: ignore[assignment]

    @property
    def end(self) -> float:
        return self.timing.end(len(self.steps))

    def com(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position, velocity and acceleration (3,) each at ``t``."""
        c, v, a = self.com_xy.sample(t)
        z, vz, az = self.com_z(t)
        return np.concatenate((c, z)), np.concatenate((v, vz)), np.concatenate((a, az))

    def zmp(self, t: float) -> np.ndarray:
        return self.zmp_ref(t)[0]

    def heading(self, t: float) -> tuple[float, float, float]:
        """ψ, ψ̇, ψ̈ of the walking frame (W13): the mean of the two planned soles' headings,
        ψ = ψ_a + wrap(ψ_b − ψ_a)/2 (a swing sole's heading is its blend (W9), so ψ is C²)."""
        feet = list(self.schedules)
        out = []
        for f in feet:
            ph = self.schedules[f].phase_at(t)
            if ph.swing is not None and ph.kind == "swing":
                sw = ph.swing
                dyaw = math.remainder(sw.target.yaw - sw.origin.yaw, 2.0 * math.pi)
                T = sw.t1 - sw.t0
                s, ds, dds = blend((t - sw.t0) / T)
                out.append((sw.origin.yaw + dyaw * s, dyaw * ds / T, dyaw * dds / (T * T)))
            else:
                out.append((self._standing(f, t).yaw, 0.0, 0.0))
        (a, da, dda), (b, db, ddb) = out[0], out[-1]
        d = math.remainder(b - a, 2.0 * math.pi)
        return a + d / 2.0, (da + db) / 2.0, (dda + ddb) / 2.0

    def _standing(self, foot: str, t: float) -> Pose2:
        """Where ``foot`` last landed by ``t`` (its initial pose before its first swing)."""
        where = self.initial[foot]
        for st, sw in self._swings(foot):
            if t >= sw.t1:
                where = st.target
        return where

    def _swings(self, foot: str):
        sws = [ph.swing for ph in self.schedules[foot].phases if ph.swing is not None]
        return list(zip([st for st in self.steps if st.foot == foot], sws))

    def footholds(self) -> dict[str, Pose2]:
        """Where each foot stands at the end of the walk."""
        out = dict(self.initial)
        for st in self.steps:
            out[st.foot] = st.target
        return out


def build_walk(initial: dict[str, Pose2], feet: Sequence[str], steps: Sequence[Footstep], com0: Sequence[float],
               timing: Timing, generator: Generator, reach: Reach, duration: float, source: str,
               g: float = GRAVITY) -> Walk:
    """The walk of ``steps`` (checked against ``reach`` and the timing first) from the initial
    soles and CoM ``com0`` (3,) at rest: ZMP breakpoints (W11), the preview-controlled CoM over
    [0, duration] (W4), its height following the support (W12), and each foot's schedule."""
    check_timing(timing, generator, reach.hip_height, duration, len(steps), source)
    check_reach(steps, initial, feet, reach, source)
    com0 = np.asarray(com0, dtype=float)
    z_ground0 = sum(initial[f].z for f in feet) / 2.0
    z_c = float(com0[2] - z_ground0)
    a, b = (initial[f] for f in feet)
    mid0 = np.array([(a.x + b.x) / 2.0, (a.y + b.y) / 2.0])
    yaw0 = math.atan2(math.sin(a.yaw) + math.sin(b.yaw), math.cos(a.yaw) + math.cos(b.yaw))
    offset = com0[:2] - mid0                     # the CoM over the soles, kept in the walking frame

    times, points, heights = [0.0, timing.start], [com0[:2], com0[:2]], [z_ground0, z_ground0]
    swings: dict[str, list[tuple[float, SwingTrajectory, float]]] = {f: [] for f in feet}
    n = len(steps)
    for i, st in enumerate(steps):
        lift, down = timing.liftoff(i), timing.touchdown(i)
        times += [lift, down]
        points += [np.array([st.stance.x, st.stance.y])] * 2
        heights += [st.stance.z] * 2
        # the unload of a foot is the double support before its lift-off, its load the one after its
        # touch-down: the same instants as the other foot's (no gap between them in floating point)
        unload = timing.touchdown(i - 1) if i else lift - timing.double_support
        load_end = timing.liftoff(i + 1) if i + 1 < n else down + timing.double_support
        swings[st.foot].append((unload, SwingTrajectory(st.start, st.target, lift, down, timing.apex), load_end))
        if i + 1 < n:
            continue
        final = {st.foot: st.target, **{f: st.stance for f in feet if f != st.foot}}
        fa, fb = (final[f] for f in feet)
        yaw = math.atan2(math.sin(fa.yaw) + math.sin(fb.yaw), math.cos(fa.yaw) + math.cos(fb.yaw))
        c, s = math.cos(yaw - yaw0), math.sin(yaw - yaw0)
        times.append(down + timing.shift_time)
        points.append(np.array([(fa.x + fb.x) / 2.0 + c * offset[0] - s * offset[1],
                                (fa.y + fb.y) / 2.0 + s * offset[0] + c * offset[1]]))
        heights.append((fa.z + fb.z) / 2.0)
    zmp_ref = Breakpoints(times, points)
    period = generator.period
    grid = np.arange(int(math.ceil(duration / period)) + 1) * period
    try:
        gains = preview_gains(period, z_c, generator.horizon, generator.q_zmp, generator.r_jerk, g)
    except (ValueError, np.linalg.LinAlgError):
        gains = None
    if gains is None or not (np.isfinite(gains.k_i) and np.all(np.isfinite(gains.k_x))
                             and np.all(np.isfinite(gains.g_d))):
        raise ScenarioError(source, "walk.preview", "weights q_zmp, r_jerk for which the Riccati equation (W3) "
                            "has a finite solution", {"q_zmp": generator.q_zmp, "r_jerk": generator.r_jerk})
    states, jerks = preview_com(zmp_ref.sampled(grid), com0[:2], gains, g)
    com_z = Breakpoints(times, [[h - z_ground0 + com0[2]] for h in heights], smooth=True)
    schedules = {f: foot_schedule(f, initial[f], swings[f]) for f in feet}
    for a in (states, jerks, zmp_ref.t, zmp_ref.v, com_z.t, com_z.v, gains.k_x, gains.g_d):
        a.flags.writeable = False           # a walk is shared (by every task and run that reads it)
    return Walk(steps=tuple(steps), initial=dict(initial), timing=timing, gains=gains, zmp_ref=zmp_ref,
                com_xy=CartTableTrajectory(0.0, period, states, jerks), com_z=com_z, schedules=schedules)
