"""Sweeps: validation before any run, resumable journal, failures as rows, executors agree."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from wbc.sweep import run as sweep
from wbc.errors import ConfigError, ControllerNotFoundError, ScenarioError
from wbc.sweep.executors import DaskExecutor, LocalPool
from wbc.report.sweep_plots import plot_sweep, success_grid
from wbc.sweep.table import SweepTable

TINY = Path(__file__).parents[1] / "scenarios" / "sweeps" / "tiny.toml"


def _sweep_file(tmp_path: Path, body: str, name: str = "t") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(f'name = "{name}"\n' + body)
    return path


def _comparable(df: pd.DataFrame) -> pd.DataFrame:
    """The table without what depends on the machine's load (wall and compute times)."""
    return df[[c for c in df.columns if c != "wall_s" and not c.startswith("time_")]]


def test_spec_errors_name_the_file_and_key(tmp_path):
    cases = [('scenarios = ["stand"]\ncontrollers = ["rns"]\nbogus = 1\n', r"t\.toml: bogus: expected a known key"),
             ('scenarios = []\ncontrollers = ["rns"]\n', r"t\.toml: scenarios: expected a non-empty list"),
             ('scenarios = ["stand"]\ncontrollers = ["rns"]\n[grid]\n"tasks.com.kp" = 3\n',
              r"t\.toml: grid\.tasks\.com\.kp: expected a non-empty list of values"),
             ('scenarios = ["stand"]\ncontrollers = ["rns"]\nseeds = [0, 1]\n',
              r"t\.toml: seeds: expected a scenario with a \[disturbances\.noise\] table")]
    for body, message in cases:
        with pytest.raises(ConfigError, match=message):
            sweep.expand(sweep.load_sweep(_sweep_file(tmp_path, body)))
    with pytest.raises(ControllerNotFoundError, match="nope"):
        sweep.load_sweep(_sweep_file(tmp_path, 'scenarios = ["stand"]\ncontrollers = ["nope"]\n'))


def test_expansion_crosses_and_keys_by_resolved_scenario(tmp_path):
    path = _sweep_file(tmp_path, 'scenarios = ["sensor-noise"]\ncontrollers = ["pd-hold", "rns"]\n'
                                 'seeds = [0, 1]\n[set]\n"tasks.posture.kd" = 12.0\n[grid]\n"tasks.com.kp" = [50.0, 100.0]\n'
                                 '[[cases]]\n"tasks.com.kd" = 10.0\n[[cases]]\n"tasks.com.kd" = 20.0\n')
    runs = sweep.expand(sweep.load_sweep(path))
    assert len(runs) == 2 * 2 * 2 * 2                       # cases x grid x seeds x controllers
    assert len({r.run_id for r in runs}) == len(runs)
    r = runs[0]
    assert r.raw["tasks"]["posture"]["kd"] == 12.0 and r.raw["disturbances"]["noise"]["seed"] == 0
    assert (r.columns["tasks.com.kd"], r.columns["tasks.com.kp"], r.columns["seed"]) == (10.0, 50.0, 0)
    again = sweep.expand(sweep.load_sweep(path))            # the key is a pure function of the inputs
    assert [x.run_id for x in again] == [x.run_id for x in runs]


def test_bad_override_key_fails_before_any_run(tmp_path):
    path = _sweep_file(tmp_path, 'scenarios = ["stand"]\ncontrollers = ["pd-hold"]\n'
                                 '[grid]\n"tasks.com.kp" = [50.0]\n"wall.stifness" = [500.0, 2000.0]\n')
    with pytest.raises(ScenarioError, match=r"stand\.toml: wall\.stifness: expected a known key"):
        sweep.run_sweep(sweep.load_sweep(path), tmp_path / "out", LocalPool(1))
    assert not (tmp_path / "out").exists()
    proc = subprocess.run([sys.executable, "-m", "wbc.cli", "sweep", str(path), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and not (tmp_path / "out").exists()
    assert proc.stderr.strip().splitlines() == [
        "wbc: error: scenarios/stand.toml: wall.stifness: expected a known key "
        "(kind, hand, normal, stiffness, damping, gap), got 'unknown key'; did you mean 'stiffness'?"]


@pytest.mark.slow
def test_failing_runs_are_rows_and_reruns_run_only_what_changed(tmp_path):
    body = ('scenarios = ["stand"]\ncontrollers = ["pd-hold"]\n[set]\nduration = 0.1\n'
            '[grid]\n"controllers.pd-hold.kp" = [100.0, 1e7]\n')
    spec = sweep.load_sweep(_sweep_file(tmp_path, body))
    out = sweep.run_sweep(spec, tmp_path, LocalPool(1))
    df = out.table
    assert list(df["status"]) == ["ok", "diverged"]
    bad = df.iloc[1]
    assert bad["t_end"] < 0.05 and "joint speed" in bad["reason"] and np.isfinite(bad["com_err_max"])
    assert df.iloc[0]["t_end"] == pytest.approx(0.1) and df.iloc[0]["reason"] == ""
    assert (tmp_path / "t" / "table.csv").read_text().count("\n") == 3
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "t" / "table.parquet"), df)

    again = sweep.run_sweep(spec, tmp_path, LocalPool(1))
    assert again.ran == [] and len(again.cached) == 2
    pd.testing.assert_frame_equal(again.table, df)

    # a new grid value: only its run runs
    body2 = body.replace("[100.0, 1e7]", "[100.0, 1e7, 200.0]")
    third = sweep.run_sweep(sweep.load_sweep(_sweep_file(tmp_path, body2)), tmp_path, LocalPool(1))
    assert len(third.table) == 3 and len(third.ran) == 1 and set(third.cached) == set(df["run_id"])
    # a bad controller setting in a case fails before any run, naming it
    bad_case = body2 + '[[cases]]\n[[cases]]\n"controllers.pd-hold.kq" = 1.0\n'
    with pytest.raises(ConfigError, match=r"stand\.toml: controllers\.pd-hold\.kq: expected a known key"):
        sweep.run_sweep(sweep.load_sweep(_sweep_file(tmp_path, bad_case)), tmp_path, LocalPool(1))
    assert len(SweepTable(tmp_path / "t").finished()) == 3


@pytest.mark.slow
def test_local_pool_and_local_cluster_give_identical_rows(tmp_path):
    spec = sweep.load_sweep(TINY)
    local = sweep.run_sweep(spec, tmp_path / "local", LocalPool(2))
    with DaskExecutor(workers=2) as ex:                     # a real LocalCluster on 127.0.0.1
        assert ex.slots == 2 and ex.cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        dask = sweep.run_sweep(spec, tmp_path / "dask", ex)
    assert len(local.table) == 4 and (local.table["status"] == "ok").all()
    pd.testing.assert_frame_equal(_comparable(local.table), _comparable(dask.table))
    # the swept CoM gain changes rns's numbers, not pd-hold's (which tracks no CoM)
    rns = local.table[local.table["controller"] == "rns"]["com_err_final"].to_numpy()
    pdh = local.table[local.table["controller"] == "pd-hold"]["com_err_final"].to_numpy()
    assert rns[0] != rns[1] and pdh[0] == pdh[1]


def _children(pid: int) -> list[int]:
    import psutil

    try:
        return [c.pid for c in psutil.Process(pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


@pytest.mark.slow
def test_interrupted_sweep_resumes_only_the_missing_runs(tmp_path):
    path = _sweep_file(tmp_path, 'scenarios = ["stand"]\ncontrollers = ["pd-hold", "rns"]\n[set]\nduration = 0.3\n'
                                 '[grid]\n"tasks.com.kp" = [40.0, 60.0, 80.0, 100.0, 120.0, 140.0]\n', name="intr")
    journal = tmp_path / "out" / "intr" / "rows.jsonl"
    client = subprocess.Popen([sys.executable, "-m", "wbc.cli", "sweep", str(path), "--out", str(tmp_path / "out"),
                               "-j", "2", "--no-plot", "--no-progress"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (journal.exists() and journal.read_text().count("\n") >= 2):
            time.sleep(0.02)
        workers = _children(client.pid)
        assert workers, "the sweep finished or never started its pool"
        os.kill(workers[0], signal.SIGKILL)                 # a worker dies mid-run ...
        time.sleep(0.3)
        client.kill()                                       # ... then the client
        client.wait(30)
    finally:
        if client.poll() is None:
            client.kill()
    time.sleep(0.5)
    assert not [p for p in workers if _alive(p)], "pool workers outlived their client"
    before = SweepTable(journal.parent).finished()
    spec = sweep.load_sweep(path)
    runs = sweep.expand(spec)
    assert 2 <= len(before) < len(runs)
    resumed = sweep.run_sweep(spec, tmp_path / "out", LocalPool(2))
    assert sorted(resumed.ran) == sorted(r.run_id for r in runs if r.run_id not in before)
    assert sorted(resumed.cached) == sorted(before)
    assert len(resumed.table) == len(runs) and (resumed.table["status"] == "ok").all()
    for run_id, row in before.items():                      # what finished before is kept as it was
        kept = resumed.table.set_index("run_id").loc[run_id]
        assert kept["com_err_max"] == row["com_err_max"]
    lines = [json.loads(x) for x in journal.read_text().splitlines() if x.strip().endswith("}")]
    assert len({x["run_id"] for x in lines}) == len(runs)


def _alive(pid: int) -> bool:
    import psutil

    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def test_success_grid_and_figures(tmp_path):
    df = pd.DataFrame({"controller": ["a"] * 4 + ["b"] * 4, "status": ["ok", "fell", "ok", "ok"] * 2,
                       "x": [1.0, 1.0, 2.0, 2.0] * 2, "y": [5, 6, 5, 6] * 2, "t_end": [1.0, 0.4, 1.0, 1.0] * 2})
    xs, ys, grids = success_grid(df, ["x", "y"])
    assert xs == ["1", "2"] and ys == ["5", "6"]
    np.testing.assert_array_equal(grids["a"], [[1.0, 1.0], [0.0, 1.0]])     # rows y, columns x
    xs, _, grids = success_grid(df, ["x"])
    np.testing.assert_array_equal(grids["b"], [[0.5, 1.0]])
    folder = tmp_path / "s"
    folder.mkdir()
    df.to_parquet(folder / "table.parquet")
    (folder / "sweep.json").write_text(json.dumps({"name": "s", "parameters": ["x", "y"], "runs": 8}))
    paths = plot_sweep(folder)
    assert [p.name for p in paths] == ["vs-x.png", "vs-y.png", "success-map.png"]
    assert all(p.read_bytes().startswith(b"\x89PNG") for p in paths)
    from wbc.report.sweep_plots import report_section

    page = report_section(tmp_path)
    assert "Sweep s" in page and page.count("<img") == 3


@pytest.mark.slow
def test_a_killed_dask_worker_loses_no_run(tmp_path):
    path = _sweep_file(tmp_path, 'scenarios = ["stand"]\ncontrollers = ["pd-hold", "rns"]\n[set]\nduration = 0.3\n'
                                 '[grid]\n"tasks.com.kp" = [40.0, 80.0, 120.0]\n', name="dk")
    spec = sweep.load_sweep(path)
    killed = []
    with DaskExecutor(workers=2) as ex:
        def kill_one(run, row):
            if not killed:                                  # after the first result, a worker dies
                pid = next(iter(ex.client.run(os.getpid).values()))
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
        out = sweep.run_sweep(spec, tmp_path, ex, on_result=kill_one)
    assert killed and len(out.table) == 6 and (out.table["status"] == "ok").all()
    local = sweep.run_sweep(spec, tmp_path / "local", LocalPool(1))
    pd.testing.assert_frame_equal(_comparable(out.table), _comparable(local.table))
