"""SIGKILL a ``wbc benchmark`` and a ``wbc run`` at seeded random points: what a reader sees is
always complete (no partial file under a visible name), the next command removes what the killed
writer left and resumes (runs that finished are not run again)."""

from __future__ import annotations

import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from wbc.results import store as results_io
from wbc.scenario import resolve_scenario_path

pytestmark = pytest.mark.slow

STAND = resolve_scenario_path("stand").read_text().replace("duration = 5.0", "duration = 1.0")
KILLS = 4
SEED = 16


def wbc(*args: str) -> list[str]:
    return [sys.executable, "-c", "from wbc.cli import main; main()", *args]


def scenarios(tmp_path: Path) -> list[str]:
    paths = []
    for name in ("stand-a", "stand-b"):
        p = tmp_path / f"{name}.toml"
        p.write_text(STAND.replace('name = "stand"', f'name = "{name}"'))
        paths.append(str(p))
    return paths


def kill_after(cmd: list[str], delay: float) -> int | None:
    """Start ``cmd``, SIGKILL it after ``delay`` seconds; its exit status if it ended first."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        return proc.wait(timeout=delay)
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        return None


def timed(cmd: list[str]) -> float:
    """Wall time of a full run of ``cmd`` [s] (kill points are drawn within it)."""
    t0 = time.perf_counter()
    subprocess.run(cmd, capture_output=True, timeout=600, check=True)
    return time.perf_counter() - t0


def clear(out: Path) -> None:
    import shutil

    shutil.rmtree(out, ignore_errors=True)


def hidden(root: Path) -> list[Path]:
    return [p for p in root.rglob(".*") if ".tmp" in p.name or ".old." in p.name]


def complete_runs(root: Path) -> list[Path]:
    """Visible run folders; each must be complete and readable (else the test fails)."""
    runs = []
    for d in sorted(root.glob("*/*")):
        if d.name.startswith(".") or d.parent.name.startswith(".") or not d.is_dir() or d.name == "compare":
            continue
        for f in (results_io.LOG, results_io.SUMMARY, results_io.METADATA, results_io.SCENARIO):
            assert (d / f).is_file(), f"partial run folder visible: {d} lacks {f}"
        results_io.read_run(d)                  # every visible file reads completely
        runs.append(d)
    for csv in root.glob("*.csv"):
        text = csv.read_text()
        assert text.endswith("\n") and text.count("\n") >= 2, f"partial {csv}"
    return runs


def test_killed_benchmark_resumes(tmp_path, capsys):
    rng = random.Random(SEED)
    seen = []
    out = tmp_path / "r"
    cmd = wbc("benchmark", *[a for s in scenarios(tmp_path) for a in ("-s", s)], "-c", "pd-hold", "-c", "rns",
              "-j", "1", "--out", str(out), "--no-progress")
    full = timed(cmd)
    clear(out)
    for _ in range(KILLS):
        kill_after(cmd, rng.uniform(0.3, 0.95) * full)
        done = complete_runs(out) if out.exists() else []
        seen.append((len(done), len(hidden(out)) if out.exists() else 0))
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, res.stderr
        m = re.search(r"4 pairs: (\d+) to run, (\d+) up to date", res.stderr)
        assert m and int(m.group(2)) == len(done), (res.stderr, done)     # finished runs are kept
        assert not hidden(out), hidden(out)                              # leftovers cleaned
        assert len(complete_runs(out)) == 4
        for p in (out / "benchmark.csv", out / "benchmark.md"):
            assert p.exists()
        clear(out)                                                      # the next round starts afresh
    with capsys.disabled():
        print(f"\nbenchmark killed {KILLS}x: (finished runs kept, leftovers cleaned) = {seen}")


def test_killed_run_leaves_nothing_partial(tmp_path, capsys):
    rng = random.Random(SEED + 1)
    seen = []
    out = tmp_path / "r"
    path = scenarios(tmp_path)[0]
    cmd = wbc("run", path, "-c", "pd-hold", "-c", "rns", "--out", str(out), "--no-progress")
    full = timed(cmd)
    clear(out)
    for _ in range(KILLS):
        kill_after(cmd, rng.uniform(0.3, 0.95) * full)
        seen.append((len(complete_runs(out)), len(hidden(out))) if out.exists() else (0, 0))
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, res.stderr
        assert not hidden(out), hidden(out)
        assert [d.name for d in complete_runs(out)] == ["pd-hold", "rns"]
        clear(out)
    with capsys.disabled():
        print(f"\nrun killed {KILLS}x: (complete folders, leftovers cleaned) = {seen}")


WRITER = """
import sys, numpy as np, pandas as pd
from wbc.sim.runner import RunResult, write_results
log = pd.DataFrame(np.random.default_rng(0).normal(size=(3_000_000, 8)), columns=list("abcdefgh"))
write_results(RunResult("stand-a", "pd-hold", "ok", 0.0, "", log, {"status": "ok"}, {}), sys.argv[1])
"""


def test_writer_killed_mid_write_is_cleaned_by_the_next_command(tmp_path):
    """SIGKILL a writer once its hidden folder exists (its log half written): nothing visible,
    and the next ``wbc run`` removes the leftover before running."""
    out = tmp_path / "r"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(out)])
    deadline = time.monotonic() + 120
    while not (out.exists() and hidden(out)) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    left = hidden(out)
    assert left, "the writer finished before it could be killed"
    assert not (out / "stand-a" / "pd-hold").exists()                  # nothing partial is visible
    res = subprocess.run(wbc("run", scenarios(tmp_path)[0], "-c", "pd-hold", "--out", str(out),
                             "--no-progress"), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert not hidden(out) and [d.name for d in complete_runs(out)] == ["pd-hold"]
