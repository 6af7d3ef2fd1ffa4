"""A controller raising SystemExit, KeyboardInterrupt, GeneratorExit or its own BaseException is
that controller's failed run; a signal to the command stops it, with what finished written,
exit status 128 + the signal and no worker traceback."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from tests import hostile_plugins
from tests.test_faults import _run_main, scenario_file
from wbc import controller as registry

EXPECTED_REASON = {"exit-systemexit": "SystemExit: 0", "exit-keyboard": "KeyboardInterrupt",
                   "exit-generator": "GeneratorExit", "exit-custom": "PluginQuit: plugin gave up"}


@pytest.fixture
def hostile():
    for name in hostile_plugins.NAMES:
        registry.register(name, hostile_plugins.factory(name))
    yield
    for name in hostile_plugins.NAMES:
        registry.unregister(name)


def test_a_base_exception_of_a_controller_is_its_error_row(tmp_path, hostile):
    out = tmp_path / "r"
    args = ["compare", str(scenario_file(tmp_path)), "--out", str(out), "--no-plot", "--no-progress"]
    for name in (*EXPECTED_REASON, "exit-reset", "pd-hold"):
        args += ["-c", name]
    res = _run_main(args)
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "stand" / "compare.csv").set_index("controller")
    for name, reason in EXPECTED_REASON.items():
        assert table.loc[name, "status"] == "controller_error", (name, table.loc[name, "reason"])
        assert table.loc[name, "reason"] == reason
        assert 0 < table.loc[name, "t_end"] < 0.05             # the run stopped where it raised
    assert table.loc["exit-reset", "status"] == "error"
    assert table.loc["exit-reset", "reason"] == "start: SystemExit: 3"
    assert table.loc["pd-hold", "status"] == "ok"


def test_run_records_a_controller_calling_sys_exit(tmp_path, hostile):
    out = tmp_path / "r"
    res = _run_main(["run", str(scenario_file(tmp_path)), "-c", "exit-systemexit", "--out", str(out),
                     "--no-progress"])
    assert res.exit_code == 1, res.output                      # a failed run, not a clean exit 0
    from wbc.results import store as results_io

    _, summary, _ = results_io.read_run(out / "stand" / "exit-systemexit", log=False)
    assert summary["status"] == "controller_error" and summary["reason"] == "SystemExit: 0"


# -- pool workers and signals: the controllers as an entry-point package, commands in subprocesses --
def wbc(*args: str) -> list[str]:
    return [sys.executable, "-c", "from wbc.cli import main; main()", *args]


@pytest.fixture
def plugin_env(tmp_path):
    root = hostile_plugins.install(tmp_path / "plugins")
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]),
                OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")


@pytest.mark.slow
def test_pool_workers_record_base_exceptions(tmp_path, plugin_env):
    path = scenario_file(tmp_path)
    names = ["exit-systemexit", "exit-keyboard", "exit-custom", "exit-reset", "pd-hold"]
    out = tmp_path / "b"
    res = subprocess.run(wbc("benchmark", "-s", str(path), *[a for n in names for a in ("-c", n)], "-j", "2",
                             "--out", str(out), "--no-progress"),
                         capture_output=True, text=True, env=plugin_env, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    table = pd.read_csv(out / "benchmark.csv").set_index("controller")
    assert table.loc["pd-hold", "status"] == "ok"
    for name in ("exit-systemexit", "exit-keyboard", "exit-custom"):
        assert table.loc[name, "status"] == "controller_error"
        assert table.loc[name, "reason"] == EXPECTED_REASON[name]
    assert table.loc["exit-reset", "status"] == "error" and "SystemExit: 3" in table.loc["exit-reset", "reason"]

    sweep = tmp_path / "s.toml"
    sweep.write_text(f'name = "exits"\nscenarios = ["{path}"]\ncontrollers = {names!r}\n'.replace("'", '"'))
    res = subprocess.run(wbc("sweep", str(sweep), "-j", "2", "--out", str(tmp_path / "sw"), "--no-plot",
                             "--no-progress"), capture_output=True, text=True, env=plugin_env, timeout=600)
    assert res.returncode == 0, res.stderr
    rows = pd.read_csv(tmp_path / "sw" / "exits" / "table.csv").set_index("controller")
    assert len(rows) == len(names)
    assert rows.loc["exit-systemexit", "status"] == "controller_error"
    assert rows.loc["exit-custom", "reason"] == "PluginQuit: plugin gave up"
    assert rows.loc["pd-hold", "status"] == "ok"


def _children(pid: int) -> list[int]:
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for(predicate, proc, limit: float = 300.0) -> None:
    """Poll ``predicate`` until true (the command must still be running)."""
    t0 = time.monotonic()
    while not predicate():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < limit, "the command never got there"
        time.sleep(0.2)


def _stop(proc, signum: int) -> tuple[int, str]:
    proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail(f"the command did not stop on {signal.Signals(signum).name}")
    return proc.returncode, err


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_compare_with_what_finished(tmp_path, plugin_env, signum):
    out = tmp_path / "r"
    proc = subprocess.Popen(wbc("compare", str(scenario_file(tmp_path)), "-c", "pd-hold", "-c", "hang", "--out",
                                str(out), "--no-plot", "--no-progress"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=plugin_env)
    _wait_for(lambda: (out / "stand" / "pd-hold" / "summary.json").exists(), proc)
    time.sleep(1.0)                                      # the hung run has started
    code, err = _stop(proc, signum)
    assert code == 128 + signum, err
    assert "Traceback" not in err, err
    table = pd.read_csv(out / "stand" / "compare.csv")
    assert list(table["controller"]) == ["pd-hold"] and list(table["status"]) == ["ok"]


def _benchmark_with_a_hung_worker(tmp_path, plugin_env):
    """(process, results folder, its pool workers) of ``wbc benchmark -j 2`` on pd-hold and the
    hanging plugin, once pd-hold has finished and the hung run holds a worker."""
    out = tmp_path / "b"
    proc = subprocess.Popen(wbc("benchmark", "-s", str(scenario_file(tmp_path)), "-c", "hang", "-c", "pd-hold",
                                "-j", "2", "--out", str(out), "--no-progress"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=plugin_env)
    _wait_for(lambda: (out / "stand" / "pd-hold" / "summary.json").exists()
              and len(_children(proc.pid)) >= 2, proc)
    return proc, out, _children(proc.pid)


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_a_benchmark_with_a_hung_worker(tmp_path, plugin_env, signum):
    proc, out, workers = _benchmark_with_a_hung_worker(tmp_path, plugin_env)
    time.sleep(1.0)
    code, err = _stop(proc, signum)
    assert code == 128 + signum, err
    assert "Traceback" not in err, err
    t0 = time.monotonic()
    while any(_alive(w) for w in workers) and time.monotonic() - t0 < 30:
        time.sleep(0.2)
    assert not [w for w in workers if _alive(w)]            # no worker outlives the command
    table = pd.read_csv(out / "benchmark.csv")
    assert "pd-hold" in set(table["controller"]) and "hang" not in set(table["controller"])


@pytest.mark.slow
def test_sigint_ends_a_sweep_with_a_hung_worker(tmp_path, plugin_env):
    path = scenario_file(tmp_path)
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'name = "hung"\nscenarios = ["{path}"]\ncontrollers = ["hang", "pd-hold"]\n')
    folder = tmp_path / "sw" / "hung"
    proc = subprocess.Popen(wbc("sweep", str(sweep), "-j", "2", "--out", str(tmp_path / "sw"), "--no-plot",
                                "--no-progress"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=plugin_env)
    _wait_for(lambda: (folder / "rows.jsonl").exists() and "pd-hold" in (folder / "rows.jsonl").read_text()
              and len(_children(proc.pid)) >= 2, proc)
    workers = _children(proc.pid)
    code, err = _stop(proc, signal.SIGINT)
    assert code == 130 and "Traceback" not in err, err
    t0 = time.monotonic()
    while any(_alive(w) for w in workers) and time.monotonic() - t0 < 30:
        time.sleep(0.2)
    assert not [w for w in workers if _alive(w)]
    table = pd.read_csv(folder / "table.csv")
    assert list(table.loc[table["status"].notna(), "controller"]) == ["pd-hold"]


@pytest.mark.slow
def test_benchmark_workers_die_with_a_killed_parent(tmp_path, plugin_env):
    proc, out, workers = _benchmark_with_a_hung_worker(tmp_path, plugin_env)
    proc.kill()                                           # SIGKILL: no handler runs
    proc.communicate(timeout=60)
    t0 = time.monotonic()
    while any(_alive(w) for w in workers) and time.monotonic() - t0 < 30:
        time.sleep(0.2)
    assert not [w for w in workers if _alive(w)]            # PR_SET_PDEATHSIG


@pytest.mark.slow
def test_sigint_stops_run_with_the_scoreboard_of_what_finished(tmp_path, plugin_env):
    out = tmp_path / "r"
    proc = subprocess.Popen(wbc("run", str(scenario_file(tmp_path)), "-c", "pd-hold", "-c", "hang", "--out", str(out),
                                "--no-progress"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=plugin_env)
    _wait_for(lambda: (out / "stand" / "pd-hold" / "summary.json").exists(), proc)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    stdout, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert "pd-hold" in stdout and "hang" not in stdout.replace("pd-hold", "")
