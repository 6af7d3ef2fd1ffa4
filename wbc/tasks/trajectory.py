"""Per-axis piecewise trajectories: hold, linear, quintic and sine segments.

A trajectory starts at value 0 at t = 0 (task references are offsets from the initial
value) and is a chain of segments, each ending at ``until`` [s]. After the last segment the
final value is held. Quintic segments use the minimum-jerk blend
``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` (τ = (t − t0)/T), whose velocity and acceleration are zero at
both ends, so position, velocity and acceleration are exact at every boundary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

SEGMENT_KINDS = ("hold", "linear", "quintic", "sine")


@dataclass(frozen=True)
class Segment:
    """One piece of a trajectory on [t0, t1]: ``x0 → x1`` (``sine``: x0 + A sin(2π f (t − t0)))."""

    kind: str
    t0: float
    t1: float
    x0: float
    x1: float
    amplitude: float = 0.0
    frequency: float = 0.0

    def evaluate(self, t: float) -> tuple[float, float, float]:
        T = self.t1 - self.t0
        if self.kind == "hold":
            return self.x0, 0.0, 0.0
        if self.kind == "linear":
            rate = (self.x1 - self.x0) / T
            s = (t - self.t0) / T
            return (1.0 - s) * self.x0 + s * self.x1, rate, 0.0
        if self.kind == "quintic":
            tau = (t - self.t0) / T
            d = self.x1 - self.x0
            s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
            ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / T
            dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2
            # (1 − s) x0 + s x1 is exact at both ends (x0 + d s is not in floating point)
            return (1.0 - s) * self.x0 + s * self.x1, d * ds, d * dds
        w = 2.0 * math.pi * self.frequency  # sine
        ph = w * (t - self.t0)
        A = self.amplitude
        return self.x0 + A * math.sin(ph), A * w * math.cos(ph), -A * w * w * math.sin(ph)


class Trajectory:
    """A chain of :class:`Segment` starting at (t = 0, x = 0); holds its last value afterwards."""

    def __init__(self, segments: tuple[Segment, ...] = ()):
        self._segments = tuple(segments)
        self._final = self._segments[-1].x1 if self._segments else 0.0
        self._i = 0                # segment of the last call: time mostly moves forward

    @property
    def segments(self) -> tuple[Segment, ...]:
        """The segments (frozen; a trajectory never changes once built)."""
        return self._segments

    @property
    def final(self) -> float:
        """The value held after the last segment."""
        return self._final

    @classmethod
    def from_pieces(cls, pieces: list[tuple[str, float, float, float, float]]) -> Trajectory:
        """Build from ``(kind, until, to, amplitude, frequency)`` tuples (validated by the loader)."""
        segs, t0, x0 = [], 0.0, 0.0
        for kind, until, to, amplitude, frequency in pieces:
            x1 = x0 if kind in ("hold", "sine") else to
            if kind == "sine":
                # a sine segment ends where it is at `until` so the chain stays continuous
                x1 = x0 + amplitude * math.sin(2.0 * math.pi * frequency * (until - t0))
            segs.append(Segment(kind, t0, until, x0, x1, amplitude, frequency))
            t0, x0 = until, x1
        return cls(tuple(segs))

    def __call__(self, t: float) -> tuple[float, float, float]:
        """Value, rate and second derivative at time ``t`` [s]: the first segment with t ≤ t1,
        searched from the segment of the previous call (from the start if t went back)."""
        segs, i = self._segments, self._i
        if i and t <= segs[i - 1].t1:
            i = 0
        n = len(segs)
        while i < n and not t <= segs[i].t1:
            i += 1
        self._i = i
        if i == n:
            return self._final, 0.0, 0.0
        seg = segs[i]
        return seg.evaluate(seg.t0 if seg.t0 > t else t)     # max(t, t0)

    @property
    def end_time(self) -> float:
        return self.segments[-1].t1 if self.segments else 0.0
