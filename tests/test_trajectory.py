"""Trajectory segments: exact boundary values; the paper's z profile."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.scenario import load_scenario
from wbc.tasks.trajectory import Segment, Trajectory


def test_quintic_boundaries_exact():
    seg = Segment("quintic", 1.0, 3.0, 0.2, -0.5)
    assert seg.evaluate(1.0) == (0.2, 0.0, 0.0)
    assert seg.evaluate(3.0) == (-0.5, 0.0, 0.0)
    x, v, a = seg.evaluate(2.0)                 # midpoint: half way, peak speed, zero acceleration
    assert x == pytest.approx(-0.15, abs=1e-15)
    assert v == pytest.approx(-0.7 * 15 / 8 / 2.0, abs=1e-15)
    assert a == pytest.approx(0.0, abs=1e-15)


def test_quintic_derivatives_match_finite_differences():
    seg = Segment("quintic", 0.0, 2.0, 0.0, 0.02)
    h = 1e-6
    for t in np.linspace(0.1, 1.9, 7):
        x, v, a = seg.evaluate(t)
        assert v == pytest.approx((seg.evaluate(t + h)[0] - seg.evaluate(t - h)[0]) / (2 * h), rel=1e-6)
        assert a == pytest.approx((seg.evaluate(t + h)[1] - seg.evaluate(t - h)[1]) / (2 * h), rel=1e-5, abs=1e-9)


def test_chain_is_continuous_and_holds_the_end():
    tr = Trajectory.from_pieces([("linear", 1.0, 0.1, 0, 0), ("hold", 2.0, 0, 0, 0), ("quintic", 3.0, 0.0, 0, 0)])
    assert tr(0.0) == (0.0, 0.1, 0.0)
    assert tr(1.0)[0] == pytest.approx(0.1)
    assert tr(1.5) == (0.1, 0.0, 0.0)
    assert tr(3.0) == (0.0, 0.0, 0.0)
    assert tr(10.0) == (0.0, 0.0, 0.0)


def test_sine_segment_derivatives():
    tr = Trajectory.from_pieces([("sine", 4.0, 0.0, 0.01, 0.5)])
    x, v, a = tr(0.5)
    w = 2 * np.pi * 0.5
    assert (x, v, a) == pytest.approx((0.01 * np.sin(w * 0.5), 0.01 * w * np.cos(w * 0.5),
                                       -0.01 * w * w * np.sin(w * 0.5)))
    assert tr(4.0)[0] == pytest.approx(0.01 * np.sin(w * 4.0), abs=1e-15)


def test_paper_profile_peaks_at_20mm_at_2s():
    sc = load_scenario("paper-wipe")
    z = sc.hands["right_hand"].position[2]
    fx = sc.hands["right_hand"].force[0]
    ts = np.linspace(0, 10, 10001)
    zs = np.array([z(t)[0] for t in ts])
    assert ts[np.argmax(zs)] == pytest.approx(2.0)
    assert zs.max() == pytest.approx(0.02, abs=1e-15)
    assert z(4.0) == (0.0, 0.0, 0.0) and z(7.0) == (0.0, 0.0, 0.0)
    assert fx(2.0)[0] == pytest.approx(3.0) and fx(4.0)[0] == 0.0 and fx(0.0)[0] == 0.0
