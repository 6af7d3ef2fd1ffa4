"""Dotted-key overrides: parsed like TOML, applied to the raw file, validated by the loader."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from wbc.scenario import overrides
from wbc.errors import ConfigError, ScenarioError
from wbc.sim.runner import run
from wbc.scenario import load_scenario

PUSH_SETS = {"duration": 0.5, "disturbances.pushes.0.start": 0.2,
             "disturbances.pushes.0.force": [6.0, 0.0, 0.0], "controllers.rns.k_d": 0.1}


def test_values_are_toml():
    assert overrides.parse_value("2000") == 2000 and overrides.parse_value("0.5") == 0.5
    assert overrides.parse_value("[3.0, 0, 0]") == [3.0, 0, 0]
    assert overrides.parse_value("true") is True and overrides.parse_value('"x y"') == "x y"
    assert overrides.parse_value("contact") == "contact"            # a bare word is a string
    assert overrides.parse_assignment("wall.stiffness = 500") == ("wall.stiffness", 500)
    for bad in ("wall.stiffness", "=3", "wall..kind=spring"):
        with pytest.raises(ConfigError, match="key.path=value"):
            overrides.parse_assignment(bad)


def test_apply_walks_tables_and_lists_and_copies():
    raw = {"wall": {"kind": "spring"}, "disturbances": {"pushes": [{"force": [3.0, 0.0, 0.0]}]}}
    out = overrides.apply(raw, {"wall.stiffness": 500, "disturbances.pushes.0.force.0": 5.0,
                                "tasks.com.kp": 50.0}, "f.toml")
    assert out["wall"] == {"kind": "spring", "stiffness": 500}
    assert out["disturbances"]["pushes"][0]["force"] == [5.0, 0.0, 0.0]
    assert out["tasks"] == {"com": {"kp": 50.0}}
    assert raw["disturbances"]["pushes"][0]["force"][0] == 3.0     # the input is untouched
    with pytest.raises(ScenarioError, match=r"^f\.toml: disturbances\.pushes\.1: expected an index 0\.\.0"):
        overrides.apply(raw, {"disturbances.pushes.1.force": [1, 0, 0]}, "f.toml")
    with pytest.raises(ScenarioError, match=r"^f\.toml: wall\.kind: expected a table or a list"):
        overrides.apply(raw, {"wall.kind.x": 1}, "f.toml")


def test_bad_key_or_value_gives_the_loaders_message():
    with pytest.raises(ScenarioError, match=r"stand\.toml: wall\.stifness: expected a known key"):
        overrides.load("stand", {"wall.stifness": 100.0})
    with pytest.raises(ScenarioError, match=r"stand\.toml: wall\.stiffness: expected a number > 0, got -1"):
        overrides.load("stand", {"wall.stiffness": -1})


def _edited_file(tmp_path: Path) -> Path:
    """push-recovery.toml edited by hand the way PUSH_SETS says."""
    text = Path(load_scenario("push-recovery").source).read_text()
    text = text.replace("duration = 4.0", "duration = 0.5").replace("start = 1.0", "start = 0.2")
    text = text.replace("force = [3.0, 0.0, 0.0]", "force = [6.0, 0.0, 0.0]")
    text += "\n[controllers.rns]\nk_d = 0.1\n"
    path = tmp_path / "edited.toml"
    path.write_text(text)
    return path


@pytest.mark.slow
def test_set_equals_an_edited_file(tmp_path):
    edited = load_scenario(_edited_file(tmp_path))
    overridden = overrides.load("push-recovery", PUSH_SETS)
    assert overridden.hash == edited.hash != load_scenario("push-recovery").hash
    assert overridden.disturbances.pushes[0].force == (6.0, 0.0, 0.0)
    a, b = run(overridden, "rns"), run(edited, "rns")
    assert a.status == b.status == "ok"
    numbers = [k for k, v in a.summary.items() if isinstance(v, float) and not k.startswith("time_")]
    assert len(numbers) > 20
    np.testing.assert_array_equal([a.summary[k] for k in numbers], [b.summary[k] for k in numbers])
    pd.testing.assert_frame_equal(a.log.drop(columns=["time_state_us", "time_control_us"]),
                                  b.log.drop(columns=["time_state_us", "time_control_us"]))
    # the override reaches the physics: twice the push, about twice the momentum peak (impulse)
    half = run(overrides.load("push-recovery", {**PUSH_SETS, "disturbances.pushes.0.force": [3.0, 0.0, 0.0]}), "rns")
    assert 1.7 < a.summary["p_peak"] / half.summary["p_peak"] < 2.3


def test_cli_set_bad_key_is_one_line_exit_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "wbc.cli", "run", "stand", "-c", "pd-hold", "--no-progress",
                           "--set", "duration=0.1", "--set", "feet.frction=0.5"],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "stand.toml: feet.frction: expected a known key" in lines[0]
    assert not any(tmp_path.iterdir())                             # nothing ran, nothing written


def test_benchmark_pairs_carry_the_overrides():
    from wbc.sweep import benchmark
    pairs = benchmark.suite(["stand", "push-recovery"], ["pd-hold"], {"duration": 1.2, "tasks.com.kp": 50.0})
    assert [p.load().duration for p in pairs] == [1.2, 1.2]
    assert pairs[1].load().hash == overrides.load("push-recovery", {"duration": 1.2, "tasks.com.kp": 50.0}).hash
    with pytest.raises(ScenarioError, match=r"stand\.toml: disturbances\.pushes: missing; expected a list with"):
        benchmark.suite(["stand", "push-recovery"], ["pd-hold"], {"disturbances.pushes.0.start": 0.1})
    with pytest.raises(ScenarioError, match=r"push-recovery\.toml: disturbances\.pushes\.1: expected an index"):
        benchmark.suite(["push-recovery"], ["pd-hold"], {"disturbances.pushes.1.start": 0.1})
