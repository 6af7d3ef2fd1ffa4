"""``wbc show``: the resolved scenario, every default filled in; its TOML is a scenario file that
loads to the same resolved values."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from tests.test_faults import _run_main
from wbc.scenario import load_scenario, shipped_scenarios
from wbc.scenario.show import resolved, show


@pytest.mark.parametrize("name", shipped_scenarios())
def test_the_toml_it_writes_loads_to_the_same_resolved_scenario(tmp_path, name):
    path = tmp_path / f"{name}.toml"
    path.write_text(show(name))
    again, sc2 = resolved(path)
    first, sc = resolved(name)
    assert again == first
    for field in ("duration", "dt", "control_every", "torque_limit", "initial", "feet", "wall", "switch_time",
                  "disturbances", "contacts", "contact_force_max", "terrain"):          # controllers: compared resolved, in the tree
        assert getattr(sc2, field) == getattr(sc, field), field
    assert _values(sc2.task_specs) == _values(sc.task_specs)     # gains, weights, priorities, trajectories
    assert sc2.robot.hash == sc.robot.hash


def _values(x):
    """Task specs as comparable values (a trajectory by its segments)."""
    import dataclasses

    from wbc.tasks.trajectory import Trajectory

    if isinstance(x, Trajectory):
        return ("trajectory", _values(x.segments))
    if dataclasses.is_dataclass(x):
        return (type(x).__name__, {f.name: _values(getattr(x, f.name)) for f in dataclasses.fields(x)})
    if isinstance(x, (tuple, list)):
        return tuple(_values(v) for v in x)
    return x


def test_every_default_is_written_out():
    tree = tomllib.loads(show("stand"))
    raw = tomllib.loads(Path(load_scenario("stand").source).read_text())
    assert "wall" not in raw or "stiffness" not in raw.get("wall", {})
    assert tree["wall"]["stiffness"] == 2000.0 and tree["feet"]["cone"] == "pyramidal"
    hand = tree["tasks"]["hands"]["right_hand"]
    assert {"kp", "kd", "kf", "force_damping", "weight", "priority", "force_weight", "force_axes"} <= set(hand)
    assert tree["tasks"]["com"]["trajectory"] == {"x": [], "y": [], "z": []}
    assert tree["controllers"]["rns"]["k_d"] == 0.05                      # from rns's config_class
    assert tree["controllers"]["qp"]["solver"] == "proxsuite"
    assert len(tree["initial"]["joints"]) >= 10


def test_cli_show_with_set_and_json(tmp_path):
    res = _run_main(["show", "push-recovery", "--set", "disturbances.pushes.0.force=[6.0,0,0]",
                     "--set", "controllers.rns.k_d=0.1", "--format", "json"])
    assert res.exit_code == 0, res.output
    tree = json.loads(res.stdout)
    assert tree["disturbances"]["pushes"][0]["force"] == [6.0, 0.0, 0.0]
    assert tree["disturbances"]["pushes"][0]["point"] == [0.0, 0.0, 0.0]       # default filled in
    assert tree["controllers"]["rns"]["k_d"] == 0.1 and tree["controllers"]["rns"]["use_switch"] is True
    res = _run_main(["show", "push-recovery", "--set", "wall.stifness=1"])
    assert res.exit_code == 2 and "wall.stifness" in res.stderr and len(res.stderr.strip().splitlines()) == 1
