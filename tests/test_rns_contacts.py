"""rns and rns-ns on a changing contact set (docs/rns.md §6): the single-support form of eqs.
(5)-(12) at random states of HOAP-2 and G1, against Pinocchio's dynamics, and the double-support
result unchanged after the layout was rebuilt."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.controllers.rns import RNSController
from wbc.controllers.rns_ns import RNSNullSpaceController
from wbc.model.robot import Robot
from tests.conftest import context_of, random_states, scenario_tasks, tasks_at

SCENARIOS = {"hoap2": "paper-wipe", "g1": "paper-wipe-g1"}


@pytest.fixture(scope="module", params=sorted(SCENARIOS))
def wipe(request, robot):
    """(robot, TaskSet) of the wipe scenario of HOAP-2 (the session robot) or G1."""
    from wbc.scenario import load_scenario

    sc = load_scenario(SCENARIOS[request.param])
    rob = robot if request.param == "hoap2" else Robot(sc.robot)
    return rob, scenario_tasks(rob, sc)[2]


def _support(tasks, feet: tuple[int, ...], version: int) -> None:
    """The task set with only ``feet`` (robot foot indices) in contact, as the contact-set contract
    states it: ``active_contacts`` and a new ``structure_version``."""
    contacts = tasks.of_kind("contact")
    tasks.active_contacts = tuple(contacts[i] for i in feet)
    tasks.structure_version = version


def _restore(tasks) -> None:
    for name in ("active_contacts", "structure_version"):
        tasks.__dict__.pop(name, None)


def _rns(robot, tasks, **config):
    c = RNSController()
    c.reset(context_of(robot, tasks), tasks, config)
    return c


def test_single_support_equations_at_random_states(wipe):
    """One foot in contact (the other foot lifted): eq. (5) gives the commanded momentum rate
    (1e-10), (10)-(11) have no internal force left — the hand rows are their targets exactly and
    the stance foot's wrench is the unique [f; m] = F_imp − Σ_h [f_h; (r_h − r_F) × f_h] (about the
    foot, moments about the base) — the lifted foot has no wrench and no torque term in (12)."""
    robot, tasks = wipe
    ctrl = _rns(robot, tasks)
    rng = np.random.default_rng(41)
    for stance in (1, 0):
        _support(tasks, (stance,), version=1 + stance)
        try:
            for q, v in random_states(robot, 10, seed=41 + stance):
                state = tasks_at(robot, tasks, q, v, rng)
                s = ctrl.solve(state)
                assert (ctrl.na, ctrl.ns) == (1, 0)
                r = s.Hdot_ref - s.C_B
                np.testing.assert_allclose(s.M_BBl @ s.vdot_ref, r, rtol=0, atol=1e-10 * max(1.0, np.abs(r).max()))
                # hands: the targets of (11) exactly (a square, invertible system: no internal force)
                M_H = np.linalg.inv(tasks.stacked("hand").J[:, 6:] @ np.linalg.solve(state.M[6:, 6:],
                                                                                     tasks.stacked("hand").J[:, 6:].T))
                target = ctrl.hand_force_targets(state, M_H)
                scale = max(1.0, np.abs(s.F_imp).max())
                np.testing.assert_allclose(s.f_H, target, rtol=0, atol=1e-9 * scale)
                # the stance wrench, in closed form from F_imp and the hand forces
                f_h = s.f_H.reshape(-1, 3)
                r_h = state.hand_pos - state.p_base
                r_f = state.foot_pos[stance] - state.p_base
                f_F = s.F_imp[:3] - f_h.sum(axis=0)
                m_F = s.F_imp[3:] - np.cross(r_f, f_F) - np.cross(r_h, f_h).sum(axis=0)
                np.testing.assert_allclose(s.F_F, np.concatenate([f_F, m_F]), rtol=0, atol=1e-9 * scale)
                # eq. (12) with the stance foot alone; the lifted foot's commanded wrench is 0
                cmd = ctrl.compute(state, 1.3)
                J_F = state.foot_jac[stance][:, 6:]
                tau = state.M[6:] @ s.vdot_ref + state.nle[6:] - J_F.T @ s.F_F - tasks.stacked("hand").J[:, 6:].T @ s.f_H
                np.testing.assert_allclose(cmd.tau, tau, rtol=0, atol=1e-9 * max(1.0, np.abs(tau).max()))
                feet = cmd.diagnostics["foot_wrench_ref"].reshape(-1, 6)
                assert np.all(feet[1 - stance] == 0.0)
                np.testing.assert_array_equal(feet[stance], s.F_F)
        finally:
            _restore(tasks)


def test_double_support_result_unchanged_after_a_rebuild(wipe):
    """Single support and back: the rebuilt double-support layout gives the command of a fresh
    controller bit for bit (nothing of the one-contact layout survives the rebuild)."""
    robot, tasks = wipe
    ctrl, fresh = _rns(robot, tasks), _rns(robot, tasks)
    rng = np.random.default_rng(43)
    q, v = next(random_states(robot, 1, seed=43))
    state = tasks_at(robot, tasks, q, v, rng)
    want = fresh.compute(state, 1.3)
    try:
        _support(tasks, (1,), version=1)
        one = ctrl.compute(state, 1.3)
        _support(tasks, (0, 1), version=2)
        back = ctrl.compute(state, 1.3)
    finally:
        _restore(tasks)
    assert np.abs(one.tau - want.tau).max() > 1e-3          # the one-contact layout is another command
    np.testing.assert_array_equal(back.tau, want.tau)
    for key, value in want.diagnostics.items():
        np.testing.assert_array_equal(back.diagnostics[key], value)


def test_internal_wrench_basis_on_the_active_contacts(wipe):
    """rns-ns: Z spans wrenches of the active contacts that sum to zero at the base
    ([P_Ff P_Fm] Z = 0, 1e-12), each contact paired with the first active one; with one contact
    it is empty and the command keeps rns's unique wrench, the lifted foot's at 0."""
    robot, tasks = wipe
    ns = RNSNullSpaceController()
    ns.reset(context_of(robot, tasks), tasks, {})
    rng = np.random.default_rng(44)
    q, v = next(random_states(robot, 1, seed=44))
    try:
        for feet, version in (((1,), 1), ((0,), 2), ((0, 1), 3)):
            _support(tasks, feet, version)
            state = tasks_at(robot, tasks, q, v, rng)
            cmd = ns.compute(state, 1.3)
            Z = ns.internal_foot_basis(state)
            assert Z.shape == (6 * len(feet), 6 * (len(feet) - 1))
            base = np.zeros((6, Z.shape[1]))
            for k, i in enumerate(feet):
                f, m = Z[6 * k:6 * k + 3], Z[6 * k + 3:6 * k + 6]
                base[:3] += f
                base[3:] += m + np.cross(state.foot_pos[i] - state.p_base, f.T).T
                if k:                                             # paired with the first active contact
                    np.testing.assert_array_equal(Z[6 * k:6 * k + 6, 6 * (k - 1):6 * k], np.eye(6))
            assert np.abs(base).max(initial=0.0) < 1e-12
            feet_cmd = cmd.diagnostics["foot_wrench_ref"].reshape(-1, 6)
            if len(feet) == 1:
                s = ns.rns.solve(state)                            # rns's wrench for rns-ns's Ḣ*
                s = ns.rns.end_link_wrenches(state, s, cmd.diagnostics["Hdot_cmd"])
                assert cmd.diagnostics["foot_qp_status"] == 0.0
                assert np.all(feet_cmd[1 - feet[0]] == 0.0)
                np.testing.assert_allclose(feet_cmd[feet[0]], s.F_F, rtol=0, atol=1e-9 * np.abs(s.F_F).max())
    finally:
        _restore(tasks)
