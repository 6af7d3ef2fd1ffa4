"""RobotState buffers: written in place by every update, read-only outside, per-step caches fresh."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tests.conftest import random_states


def test_update_overwrites_one_state_and_copy_keeps_a_snapshot(robot):
    (q1, v1), (q2, v2) = random_states(robot, 2, seed=11)
    s1 = robot.update(q1, v1, 0.1)
    snap = s1.copy()
    M1, Mcho1 = np.array(s1.M), np.array(s1.M_cho)
    s2 = robot.update(q2, v2, 0.2)
    assert s2 is s1 and s2.t == 0.2 and snap.t == 0.1
    np.testing.assert_array_equal(snap.M, M1)
    np.testing.assert_array_equal(snap.q, q1)
    # the Cholesky cache belongs to its step: the second update's factor is of the new M
    data = robot.model.createData()
    M2 = pin.crba(robot.model, data, q2)
    M2 = np.triu(M2) + np.triu(M2, 1).T
    np.testing.assert_array_equal(s2.M, s2.M.T)
    np.testing.assert_allclose(s2.M, M2, rtol=1e-12, atol=1e-12)
    assert not np.allclose(s2.M_cho, Mcho1)
    np.testing.assert_allclose(np.tril(s2.M_cho) @ np.tril(s2.M_cho).T, M2, atol=1e-12)
    np.testing.assert_allclose(s2.solve_M(s2.nle), np.linalg.solve(M2, s2.nle), rtol=1e-9, atol=1e-12)


def test_state_arrays_are_read_only(robot):
    q, v = next(random_states(robot, 1, seed=12))
    s = robot.update(q, v)
    for name in ("q", "v", "M", "nle", "g", "J_com", "A_G", "dA_G", "hand_jac", "foot_rot", "foot_vel",
                 "com_drift", "M_inv"):
        with pytest.raises(ValueError):
            getattr(s, name)[...] = 0.0


def test_gravity_on_first_use_and_in_snapshots(robot):
    """g = −m J_comᵀ g_vec is computed on first use in each step (also for a snapshot taken
    before any use), equal to Pinocchio's RNEA at rest."""
    (q1, v1), (q2, v2) = random_states(robot, 2, seed=13)
    data = robot.model.createData()
    s = robot.update(q1, v1)
    snap = s.copy()                                   # g not read yet in this step
    g1 = pin.computeGeneralizedGravity(robot.model, data, q1)
    np.testing.assert_allclose(snap.g, g1, rtol=1e-9, atol=1e-9)
    robot.update(q2, v2)
    np.testing.assert_allclose(s.g, pin.computeGeneralizedGravity(robot.model, data, q2), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(snap.g, g1, rtol=1e-9, atol=1e-9)
    with pytest.raises(ValueError):
        s.g[0] = 0.0


def test_state_views_pinocchio_data_without_per_step_copies(robot):
    """M, nle, com and p_base are views of the robot's Pinocchio Data (M in C order, symmetric);
    the other arrays are C-order buffers allocated once: the same objects after every update."""
    (q1, v1), (q2, v2) = random_states(robot, 2, seed=14)
    s = robot.update(q1, v1)
    ids = {name: id(getattr(s, name)) for name in ("M", "nle", "J_com", "A_G", "dA_G", "hand_jac", "foot_rot")}
    robot.update(q2, v2)
    assert ids == {name: id(getattr(s, name)) for name in ids}
    assert np.shares_memory(s.M, robot.data.M) and np.shares_memory(s.nle, robot.data.nle)
    for name in ("M", "J_com", "A_G", "dA_G", "R_base", "hand_jac", "foot_jac"):
        assert getattr(s, name).flags.c_contiguous, name
    np.testing.assert_array_equal(s.M, s.M.T)
    np.testing.assert_array_equal(s.A_G, robot.data.Ag)
