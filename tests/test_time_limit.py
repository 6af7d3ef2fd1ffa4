"""The wall-clock limit of a run: a controller that never returns ends as a ``timeout`` row in
``run``, ``compare``, ``benchmark -j 2`` and ``sweep -j 2``; the limit changes no number."""

from __future__ import annotations

import subprocess

import numpy as np
import pandas as pd
import pytest

from tests.test_faults import STAND, _run_main, scenario_file
from tests.test_plugin_exits import hostile, plugin_env, wbc  # noqa: F401 - fixtures
from wbc.results import store as results_io
from wbc.scenario import overrides
from wbc.errors import ScenarioError
from wbc.sim.runner import run
from wbc.scenario import load_scenario
from wbc.time_limit import default_limit


@pytest.fixture
def bounded():
    """If the limit failed, these in-process tests would hang: end the test process instead."""
    import faulthandler

    faulthandler.dump_traceback_later(300, exit=True)
    yield
    faulthandler.cancel_dump_traceback_later()


def test_a_hung_compute_ends_as_timeout_in_run(tmp_path, hostile, bounded):  # noqa: F811
    out = tmp_path / "r"
    res = _run_main(["run", str(scenario_file(tmp_path)), "-c", "hang-stubborn", "-c", "pd-hold",
                     "--time-limit", "1", "--out", str(out), "--no-progress"])
    assert res.exit_code == 1, res.output
    _, summary, _ = results_io.read_run(out / "stand" / "hang-stubborn", log=False)
    assert summary["status"] == "timeout"          # interrupted again after swallowing the first
    assert summary["reason"].startswith("wall-clock limit of 1 s reached")
    assert 0 < summary["t_end"] < 0.05
    _, summary, _ = results_io.read_run(out / "stand" / "pd-hold", log=False)
    assert summary["status"] == "ok"               # the next controller ran as usual


def test_the_scenario_key_and_a_hung_reset(tmp_path, hostile, bounded):  # noqa: F811
    path = scenario_file(tmp_path, STAND.replace("dt = 0.001", "dt = 0.001\ntime_limit = 1.0"))
    assert load_scenario(path).time_limit == 1.0
    out = tmp_path / "r"
    res = _run_main(["compare", str(path), "-c", "hang", "-c", "hang-reset", "-c", "pd-hold", "--out", str(out),
                     "--no-plot", "--no-progress"])
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "stand" / "compare.csv").set_index("controller")
    assert dict(table["status"]) == {"hang": "timeout", "hang-reset": "timeout", "pd-hold": "ok"}
    assert "while creating and resetting the controller" in table.loc["hang-reset", "reason"]
    assert "hang-reset: timeout: start: wall-clock limit of 1 s reached" in res.stderr


@pytest.mark.slow
def test_pools_end_hung_runs_as_timeout_and_rerun_them(tmp_path, plugin_env):  # noqa: F811
    path = scenario_file(tmp_path)
    out = tmp_path / "b"
    cmd = wbc("benchmark", "-s", str(path), "-c", "hang", "-c", "pd-hold", "-j", "2", "--time-limit", "2",
              "--out", str(out), "--no-progress")
    res = subprocess.run(cmd, capture_output=True, text=True, env=plugin_env, timeout=600)
    assert res.returncode == 0, res.stderr
    table = pd.read_csv(out / "benchmark.csv").set_index("controller")
    assert dict(table["status"]) == {"hang": "timeout", "pd-hold": "ok"}
    res = subprocess.run(cmd, capture_output=True, text=True, env=plugin_env, timeout=600)
    assert "2 pairs: 1 to run, 1 up to date" in res.stderr      # a timeout is run again, ok is kept

    sweep = tmp_path / "s.toml"
    sweep.write_text(f'name = "hung"\nscenarios = ["{path}"]\ncontrollers = ["hang", "pd-hold"]\n')
    cmd = wbc("sweep", str(sweep), "-j", "2", "--time-limit", "2", "--out", str(tmp_path / "sw"), "--no-plot",
              "--no-progress")
    res = subprocess.run(cmd, capture_output=True, text=True, env=plugin_env, timeout=600)
    assert res.returncode == 0, res.stderr
    rows = pd.read_csv(tmp_path / "sw" / "hung" / "table.csv").set_index("controller")
    assert dict(rows["status"]) == {"hang": "timeout", "pd-hold": "ok"}
    res = subprocess.run(cmd, capture_output=True, text=True, env=plugin_env, timeout=600)
    assert "2 runs, 1 to run, 1 already in the table" in res.stderr


def test_bad_limits_are_one_line(tmp_path):
    res = _run_main(["run", str(scenario_file(tmp_path)), "-c", "pd-hold", "--time-limit", "0"])
    assert res.exit_code == 2 and "--time-limit" in res.output
    path = scenario_file(tmp_path, STAND.replace("dt = 0.001", 'dt = 0.001\ntime_limit = "1 h"'))
    with pytest.raises(ScenarioError, match=r"time_limit: expected a finite number, got '1 h'"):
        load_scenario(path)
    path = scenario_file(tmp_path, STAND.replace("dt = 0.001", "dt = 0.001\ntime_limit = -1"))
    with pytest.raises(ScenarioError, match=r"time_limit: expected a number > 0, got -1"):
        load_scenario(path)


def test_the_limit_changes_no_number_and_no_hash(tmp_path):
    path = scenario_file(tmp_path)
    sc = load_scenario(path)
    assert sc.time_limit == default_limit(0.05) == 60.0 + 100.0 * 0.05
    limited = overrides.load(str(path), {"time_limit": 30.0})
    assert limited.time_limit == 30.0 and limited.hash == sc.hash
    a, b = run(sc, "pd-hold"), run(limited, "pd-hold")
    assert a.status == b.status == "ok"
    timing = [c for c in a.log.columns if c.startswith("time_")]
    np.testing.assert_array_equal(a.log.drop(columns=timing).to_numpy(), b.log.drop(columns=timing).to_numpy())
