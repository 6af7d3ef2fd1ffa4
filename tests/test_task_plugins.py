"""A task kind from an outside package: one file with its spec, its task class and the parser of
its ``[tasks.<kind>]`` table, found through the entry-point group ``wbc.tasks``, runs in the
controllers that stack tasks generically (``qp`` by weight, ``osc`` by priority)."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from tests.conftest import scenario_variant
from wbc.sim.runner import run
from wbc.tasks import registry

PLUGIN = '''
"""A 1-D task: the CoM height follows ``offset`` [m] from its initial value."""
from dataclasses import dataclass

import numpy as np

from wbc.tasks.base import Task


@dataclass(frozen=True)
class ComHeightSpec:
    offset: float
    kp: float
    kd: float
    weight: float
    priority: int
    kind: str = "com-height"
    name: str = "com_height"


class ComHeightTask(Task):
    kind = "com-height"

    def __init__(self, spec, z0):
        super().__init__(spec.name, 1, spec.weight, spec.priority)
        self.spec, self.z0 = spec, z0
        self._own("error", np.zeros(1))

    @classmethod
    def parse(cls, r, table, path, robot, duration, dt):
        r.keys(table, ("offset", "kp", "kd", "weight", "priority"), path)
        return ComHeightSpec(offset=r.number(table, "offset", path), kp=r.number(table, "kp", path, default=100.0),
                             kd=r.number(table, "kd", path, default=20.0),
                             weight=r.number(table, "weight", path, default=1e6, min=0.0),
                             priority=r.integer(table, "priority", path, 2, min=1))

    @classmethod
    def from_spec(cls, spec, robot, state0, tasks):
        return cls(spec, float(state0.com[2]))

    def update(self, t, state):
        self.J, self.drift = state.J_com[2:3], state.com_drift[2:3]
        self._w.error[0] = self.z0 + self.spec.offset - state.com[2]
        self._w.acc_ref[0] = self.spec.kp * self._w.error[0] - self.spec.kd * state.com_vel[2]
'''


@pytest.fixture
def com_height_kind(tmp_path, monkeypatch):
    (tmp_path / "wbc_com_height.py").write_text(textwrap.dedent(PLUGIN))
    info = tmp_path / "wbc_com_height-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: wbc_com_height\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[wbc.tasks]\ncom-height = wbc_com_height:ComHeightTask\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "com-height"
    registry.unregister("com-height")


def _lowered(raw, offset):
    raw["duration"] = 0.6
    raw["tasks"]["com-height"] = {"offset": offset, "priority": 1}


@pytest.mark.parametrize("controller", ["qp", "osc"])
def test_an_outside_task_kind_moves_the_robot(com_height_kind, controller):
    """With the entry point, ``[tasks.com-height]`` parses, the task joins the set before the
    posture and the controller lowers the CoM by nearly the 10 mm asked: ``qp`` weighs it 1e6
    against the CoM task's 1e4, ``osc`` puts it on the first level (priority 1), the CoM task
    in its null space."""
    assert com_height_kind in registry.outside_kinds()
    sc = scenario_variant("stand", lambda raw: _lowered(raw, -0.01))
    assert [s.kind for s in sc.task_specs][-2:] == ["com-height", "posture"]
    assert sc.task_specs[-2].priority == 1
    r = run(sc, controller)
    assert r.status == "ok", r.reason
    drop = r.log["com_z"].iloc[0] - r.log["com_z"].iloc[-1]
    assert 0.008 < drop < 0.0105, drop


def test_without_the_entry_point_the_table_is_unknown():
    from wbc.errors import ScenarioError

    with pytest.raises(ScenarioError, match="tasks.com-height"):
        scenario_variant("stand", lambda raw: _lowered(raw, -0.01))
