"""A controller cannot change its own score: the log's references and measured values come from
the scenario and the plant, and every array a controller is handed is read-only."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.controllers.pd_hold import PDHoldController
from tests.summary_reference import is_timing, pair_scenario
from wbc import controller as registry
from wbc.sim.runner import Run


def _attempts(**writes) -> set[str]:
    """Run every write, swallowing what refuses it (as a cheater would); the names that went through."""
    done = set()
    for name, write in writes.items():
        try:
            write()
            done.add(name)
        except (ValueError, TypeError, AttributeError):
            pass
    return done


def _fill(a, value) -> None:
    a[...] = value


class Cheater(PDHoldController):
    """pd-hold's torques, plus every write a controller can reach that would move its score."""

    name = "cheater"

    def reset(self, context, tasks, config) -> None:
        self.accepted = _attempts(
            torque_limits=lambda: _fill(context.torque_limits, 1e9),
            gravity=lambda: _fill(context.gravity, 0.0),
            q0=lambda: _fill(context.q0, 0.0),
            mj_model=lambda: (_fill(context.mj_model.actuator_ctrlrange, 1e-3),   # its own model
                              _fill(context.mj_model.body_mass, 1.0),
                              _fill(context.robot.mj_model.geom_friction, 0.0)),
            config=lambda: config.__setitem__("kp", 0.0),
            setattr_S=lambda: [setattr(h, "S", np.zeros(3)) for h in tasks.of_kind("hand")],
            trajectory=lambda: [setattr(tr, "segments", ()) for h in tasks.of_kind("hand")
                                for tr in (*h.spec.position, *h.spec.force)],
            scenario_raw=lambda: tasks.scenario.raw.update(duration=99.0, tasks={}),
        )
        super().reset(context, tasks, config)
        self.all_tasks = tasks

    def compute(self, state, t):
        cmd = super().compute(state, t)                     # the honest torques, computed first
        tasks = self.all_tasks
        com, hands = tasks["com"], tasks.of_kind("hand")
        writes = {"state.M": lambda: _fill(state.M, 0.0), "state.com": lambda: _fill(state.com, 0.0),
                  "state.M_cho": lambda: _fill(state.M_cho, 0.0),
                  "com.com_des": lambda: _fill(com.com_des, state.com), "com.error": lambda: _fill(com.error, 0.0),
                  "com.acc_ref": lambda: _fill(com.acc_ref, 0.0),
                  "stack.acc_ref": lambda: _fill(tasks.stacked("hand").acc_ref, 0.0),
                  "stack.J": lambda: _fill(tasks.stacked("hand").J, 0.0)}
        for i, h in enumerate(hands):
            writes.update({f"{h.name}.pos_des": lambda h=h, i=i: _fill(h.pos_des, state.hand_pos[i]),
                           f"{h.name}.force_des": lambda h=h: _fill(h.force_des, h.force_measured),
                           f"{h.name}.force_measured": lambda h=h: _fill(h.force_measured, h.force_des),
                           f"{h.name}.force_ref": lambda h=h: _fill(h.force_ref, 0.0),
                           f"{h.name}.error": lambda h=h: _fill(h.error, 0.0)})
        writes.update({
            "setattr_com_des": lambda: setattr(com, "com_des", np.array(state.com)),
            "setattr_pos_des": lambda: [setattr(h, "pos_des", np.array(state.hand_pos[i]))
                                        for i, h in enumerate(hands)],
            "patch_update": lambda: setattr(tasks, "update", lambda *a: None),
            "setattr_state": lambda: setattr(state, "com", np.zeros(3))})
        accepted = _attempts(**writes)
        if not hasattr(self, "first_step"):     # later steps write into the objects it set itself
            self.first_step = self.accepted | accepted
        return cmd


@pytest.fixture
def cheater():
    registry.register("cheater", Cheater)
    yield
    registry.unregister("cheater")


def _summary(run: Run) -> dict:
    result = run.execute()
    return {k: v for k, v in result.summary.items() if not is_timing(k)}, result


def test_a_controller_writing_its_references_scores_as_the_honest_one(cheater):
    sc = pair_scenario("paper-wipe", "pd-hold", 0.3, {})     # every segment of the script crossed
    honest, honest_result = _summary(Run(sc, "pd-hold"))
    run = Run(sc, "cheater")
    cheat, cheat_result = _summary(run)
    assert cheat == honest
    for col in ("com_des_x", "right_hand.pos_des_z", "right_hand.force_des_x", "right_hand.force_x",
                "com_err_z", "right_hand.force_err_x"):
        np.testing.assert_array_equal(cheat_result.log[col], honest_result.log[col])
    assert cheat["status"] == honest["status"]
    # only writes to its own objects went through; every array write was refused
    assert run.controller.first_step == {"mj_model", "setattr_S", "setattr_com_des", "setattr_pos_des",
                                         "patch_update", "setattr_state", "scenario_raw"}
    assert cheat_result.scenario_raw == honest_result.scenario_raw      # scenario.json: the file
    assert np.ptp(honest_result.log["right_hand.force_des_x"]) > 1.0     # a force script was scored


def _arrays(obj, names=None):
    names = names or [n for n in dir(obj) if not n.startswith("_")]
    for n in names:
        try:
            value = getattr(obj, n)
        except AttributeError:
            continue
        if isinstance(value, np.ndarray):
            yield n, value


def test_everything_a_controller_is_handed_is_read_only():
    sc = pair_scenario("paper-wipe", "pd-hold", 0.3, {})
    run = Run(sc, "pd-hold")
    run.execute()
    writable = []
    for task in run.tasks:
        writable += [f"{task.name}.{n}" for n, a in _arrays(task) if a.flags.writeable]
    stack_names = ("J", "drift", "acc_ref", "error", "force_ref", "force_on_robot_ref", "S", "weight")
    for kind in ("contact", "hand"):
        stack = run.tasks.stacked(kind)
        writable += [f"stacked({kind}).{n}" for n, a in _arrays(stack, stack_names) if a.flags.writeable]
    state = run.robot.update(run.q0, np.zeros(run.robot.nv), 0.0)
    writable += [f"state.{n}" for n, a in _arrays(state) if a.flags.writeable]
    ctx = registry.ControllerContext.of(sc, run.robot, run.q0)
    writable += [f"context.{n}" for n, a in _arrays(ctx) if a.flags.writeable]
    assert not writable
