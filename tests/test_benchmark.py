"""The benchmark runner: incremental re-runs, failures as rows, complete tables."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from wbc.sweep import benchmark
from wbc import controller as registry
from wbc.scenario import load_scenario

SHORT_STAND = """
name = "bench-stand"
robot = "hoap2"
duration = 0.2
dt = 0.001
[tasks.posture]
kp = {kp}
kd = 10.0
"""


class _BrokenReset:
    name, version = "broken-reset", "1"

    def reset(self, context, tasks, config):
        raise RuntimeError("boom at reset")

    def compute(self, state, t):  # pragma: no cover - never reached
        raise AssertionError


@pytest.fixture
def short_scenario(tmp_path) -> Path:
    path = tmp_path / "bench-stand.toml"
    path.write_text(SHORT_STAND.format(kp=25.0))
    return path


def test_only_what_changed_is_rerun(tmp_path, short_scenario):
    results = tmp_path / "results"
    pairs = [benchmark.Pair(str(short_scenario), "pd-hold"), benchmark.Pair(str(short_scenario), "rns")]
    df = benchmark.run_suite(pairs, results, jobs=1)
    assert list(df["status"]) == ["ok", "ok"] and (df["wall_s"] > 0).all()
    todo, cached = benchmark.plan(pairs, results)
    assert todo == [] and cached == pairs
    again = benchmark.run_suite(pairs, results, jobs=1)             # nothing runs: rows from disk
    assert again["wall_s"].isna().all()
    pd.testing.assert_series_equal(again["com_err_max"], df["com_err_max"])

    hash_before = load_scenario(str(short_scenario)).hash
    short_scenario.write_text(SHORT_STAND.format(kp=30.0))         # the scenario hash changes
    assert load_scenario(str(short_scenario)).hash != hash_before
    todo, _ = benchmark.plan(pairs, results)
    assert todo == pairs
    (results / "bench-stand" / "rns" / "summary.json").write_text("{ half a file")
    short_scenario.write_text(SHORT_STAND.format(kp=25.0))
    todo, cached = benchmark.plan(pairs, results)
    assert todo == [pairs[1]] and cached == [pairs[0]]           # a corrupt folder is re-run


def test_a_failing_pair_is_a_row_and_the_sweep_goes_on(tmp_path, short_scenario):
    registry.register(_BrokenReset.name, _BrokenReset)
    try:
        pairs = [benchmark.Pair(str(short_scenario), _BrokenReset.name),
                 benchmark.Pair(str(short_scenario), "pd-hold")]
        df = benchmark.run_suite(pairs, tmp_path / "results", jobs=1)
    finally:
        registry.unregister(_BrokenReset.name)
    assert list(df["status"]) == ["error", "ok"]
    assert "boom at reset" in df["reason"].iloc[0]
    csv, md = benchmark.write_benchmark(df, tmp_path / "results")
    table = pd.read_csv(csv)
    assert len(table) == 2 and set(table["controller"]) == {_BrokenReset.name, "pd-hold"}
    lines = [ln for ln in md.read_text().splitlines() if ln.startswith("| bench-stand")]
    assert len(lines) == 2
    assert not list((tmp_path / "results").glob("*.tmp"))          # atomic: no leftovers


def test_rows_name_the_wall_hand_hand(tmp_path, short_scenario):
    df = benchmark.run_suite([benchmark.Pair(str(short_scenario), "pd-hold")], tmp_path / "r", jobs=1)
    assert list(df.columns[:3]) == ["scenario", "controller", "status"]
    assert "hand.pos_err_rms_task" in df.columns and not math.isnan(df["hand.pos_err_rms_task"].iloc[0])
    assert not any(c.startswith("right_hand.") for c in df.columns)
