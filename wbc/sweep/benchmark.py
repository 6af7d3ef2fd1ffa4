"""The comparison benchmark: every scenario × every controller, one table, incremental re-runs.

:func:`plan` decides which (scenario, controller) pairs must run: a pair is up to date when its
results folder holds a summary whose metadata has the same scenario hash (scenario file + MJCF),
controller version, wbc version and code hash (the wbc sources and the controller's module), so
an edit of the plant or of a controller re-runs what it affects. :func:`run_suite` runs the others in a process pool (one
process per core by default), records a worker that fails as a row with status ``error``, and
writes ``benchmark.csv`` (every summary metric) and ``benchmark.md`` (the scoreboard, :mod:`wbc.results.scoreboard`)
atomically. Compute times measured in a pool share the CPU with the other worker: compare them
between controllers of the same sweep, and use ``wbc timing`` for clean per-step numbers.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

import wbc
from wbc import controller as registry
from wbc.scenario import overrides
from wbc.errors import WbcError
from wbc.results.outputs import confine, write_text
from wbc.results.store import ResultsError, read_run
from wbc.scenario.load import load_scenario, shipped_scenarios
from wbc.scenario.spec import Scenario


@dataclass(frozen=True)
class Pair:
    scenario: str
    controller: str
    overrides: tuple[tuple[str, str], ...] = ()   # (dotted key, JSON of the value), see wbc.scenario.overrides
    tuned: tuple[tuple[str, str], ...] = ()       # tuned overlays (--tuned), the same way: variant <name>@tuned-<hash>

    def load(self) -> Scenario:
        """The pair's scenario, with its overrides (then its tuned overlays) applied to the raw
        file before validation."""
        if not self.overrides and not self.tuned:
            return load_scenario(self.scenario)
        return overrides.load(self.scenario, {k: json.loads(v) for k, v in self.overrides},
                              {k: json.loads(v) for k, v in self.tuned})


# Shipped scenarios left out of the default suite (each pair costs CI time in tests/test_thresholds.py's
# pool); ``wbc benchmark -s NAME`` runs them, and their gated pairs have rows in tests/thresholds.toml.
OUTSIDE_SUITE = frozenset({"single-support", "single-support-push", "single-support-weld", "squat-load", "step",
                           "walk", "walk-turn", "walk-push"})


def suite_scenarios() -> list[str]:
    """The scenarios of the default suite: the shipped ones but :data:`OUTSIDE_SUITE`."""
    return [s for s in shipped_scenarios() if s not in OUTSIDE_SUITE]


def suite(scenarios: Iterable[str] | None = None, controllers: Iterable[str] | None = None,
          sets: dict | None = None) -> list[Pair]:
    """The pairs of the benchmark: the suite's scenarios (:func:`suite_scenarios`) × controllers
    that load (default: all), each scenario with the dotted-key overrides ``sets`` (validated
    here, before anything runs)."""
    scs = list(scenarios) if scenarios else suite_scenarios()
    cts = list(controllers) if controllers else [n for n, s in registry.plugin_status().items() if s == "ok"]
    for name in cts:
        registry.load_factory(name)                 # unknown names fail before anything runs
    ov = tuple((k, json.dumps(v)) for k, v in (sets or {}).items())
    pairs = [Pair(s, c, ov) for s in scs for c in cts]
    for p in pairs[::max(len(cts), 1)]:
        p.load()                                    # a bad scenario or override fails now
    return pairs


def run_key(sc: Scenario, controller: str) -> dict:
    """What decides a run's numbers: scenario hash (resolved scenario + MJCF), controller version,
    wbc version, code hash and the state-update path (``WBC_STATE_UPDATE``: the paths agree to
    1e-12 per step, not bit for bit). Equal keys mean an equal run (the benchmark and sweeps
    resume on it)."""
    ctrl = registry.create(controller)
    from wbc.results.code_identity import code_hash
    from wbc.state_update import state_update_path

    return {"scenario_hash": sc.hash, "controller_version": str(getattr(ctrl, "version", "?")),
            "wbc": wbc.__version__, "code_hash": code_hash(ctrl), "state_update": state_update_path()}


def _expected_metadata(pair: Pair) -> dict:
    return run_key(pair.load(), pair.controller)


def run_dir(pair: Pair, results: Path) -> Path:
    """results/<scenario name>/<controller> (``pair.scenario`` may be a shipped name or a path)."""
    return confine(results, pair.load().name, pair.controller)


def is_current(pair: Pair, results: Path) -> bool:
    """True when results/<scenario>/<controller> was made by the same scenario, controller version,
    wbc version and code (and holds a readable summary)."""
    try:
        _, summary, meta = read_run(run_dir(pair, results), log=False)
    except ResultsError:
        return False
    if summary.get("status") == "timeout":      # a result of the machine's speed, not of the pair
        return False
    expected = _expected_metadata(pair)
    return all(str(meta.get(k)) == str(v) for k, v in expected.items())


def plan(pairs: list[Pair], results: Path, force: bool = False) -> tuple[list[Pair], list[Pair]]:
    """(to run, up to date)."""
    if force:
        return list(pairs), []
    todo, cached = [], []
    for p in pairs:
        (cached if is_current(p, results) else todo).append(p)
    return todo, cached


def run_pair(pair: Pair, results: str, plot: bool = False) -> dict:
    """Run one pair and write its folder (in a worker process); return its table row."""
    from wbc.sim.engine import failure_reason
    from wbc.sim.runner import run, write_results

    t0 = time.perf_counter()
    try:
        result = run(pair.load(), pair.controller)
    except Exception as exc:  # noqa: BLE001 - bad config or a controller that cannot start is a row
        return _error_row(pair, exc)
    try:
        dest = write_results(result, results)
        if plot:
            from wbc.report.plots import plot_run

            plot_run(dest)
    except Exception as exc:  # noqa: BLE001 - e.g. a plugin name that is not a slug
        return _error_row(pair, f"writing the results: {failure_reason(exc)}")
    return {**_row(pair, result.summary), "wall_s": time.perf_counter() - t0}


def _error_row(pair: Pair, reason) -> dict:
    """The row of a pair that did not run (``reason``: a string or the exception)."""
    from wbc.sim.runner import error_row

    try:
        name = pair.load().name
    except WbcError:
        name = pair.scenario
    return error_row(name, pair.controller, reason)


def _row(pair: Pair, summary: dict) -> dict:
    from wbc.results.scoreboard import row_of

    sc = pair.load()
    row = row_of(sc.name, pair.controller, summary, sc.wall.hand)
    del row["robot"]                 # the robot column is the robot owner's to add
    row["scenario_hash"] = sc.hash   # runs of different versions of a scenario are never ranked together
    return row


def cached_row(pair: Pair, results: Path) -> dict:
    _, summary, _ = read_run(run_dir(pair, results), log=False)
    return {**_row(pair, summary), "wall_s": float("nan")}


def run_suite(pairs: list[Pair], results: Path | str = "runs", *, jobs: int | None = None,
              force: bool = False, plot: bool = False,
              on_done: Callable[[Pair, dict], None] | None = None,
              finished: dict | None = None) -> pd.DataFrame:
    """Run what :func:`plan` says must run (``jobs`` processes; 1 = in this process), gather
    every pair's row and return the table (pairs in suite order). ``finished`` (a dict) receives
    each row as it is known (cached ones first), so a caller interrupted by a signal still has
    them; the pool's workers are killed then, never waited for."""
    from wbc.sweep.executors import kill_pool, worker_init

    results = Path(results)
    todo, cached = plan(pairs, results, force)
    rows = {} if finished is None else finished
    rows.update({p: cached_row(p, results) for p in cached})
    jobs = jobs or os.cpu_count() or 1
    if jobs == 1 or len(todo) <= 1:
        for p in todo:
            rows[p] = run_pair(p, str(results), plot)
            if on_done:
                on_done(p, rows[p])
    else:
        pool = ProcessPoolExecutor(max_workers=min(jobs, len(todo)), initializer=worker_init)
        try:
            futures = {pool.submit(run_pair, p, str(results), plot): p for p in _longest_first(todo)}
            for fut in as_completed(futures):
                p = futures[fut]
                try:
                    rows[p] = fut.result()
                except Exception as exc:  # noqa: BLE001 - a crashed worker is a row, the sweep goes on
                    rows[p] = _error_row(p, f"{type(exc).__name__}: {exc}")
                if on_done:
                    on_done(p, rows[p])
        except BaseException:
            kill_pool(pool)             # a signal to the command: no worker outlives it
            raise
        pool.shutdown(wait=True)
    return pd.DataFrame([rows[p] for p in pairs])


def _longest_first(pairs: list[Pair]) -> list[Pair]:
    """Schedule long scenarios first so the pool does not end on one long run."""
    return sorted(pairs, key=lambda p: -p.load().duration)


def write_benchmark(df: pd.DataFrame, results: Path | str = "runs") -> tuple[Path, Path]:
    """``benchmark.csv`` (all metrics) and ``benchmark.md`` (the scoreboard: headline metrics
    with units, ranks, threshold checks), each written atomically."""
    from wbc.results.scoreboard import render, scoreboard

    results = Path(results)
    csv, md = results / "benchmark.csv", results / "benchmark.md"
    write_text(csv, df.to_csv(index=False))
    write_text(md, render(scoreboard(df), "md"))
    return csv, md
