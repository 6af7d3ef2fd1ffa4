"""Sweeps: scenarios × robots × override cases × noise seeds × controllers, one tidy table.

A sweep file (TOML, format in docs/sweeps.md) names the scenarios, the controllers, optionally
robots and noise seeds, fixed overrides ``[set]``, a ``[grid]`` of dotted keys whose values are
crossed and ``[[cases]]`` (explicit override sets, crossed with the grid). :func:`expand`
resolves every run's scenario through the scenario loader (a bad key or value fails before
anything runs) and keys it by :func:`wbc.sweep.benchmark.run_key` (resolved scenario hash, controller
version, wbc version, code hash). :func:`run_sweep` runs what the sweep's journal does not hold
yet on an executor (:mod:`wbc.sweep.executors`) and writes the table as runs finish
(:mod:`wbc.sweep.table`), so a rerun resumes and an edit re-runs only what it changes.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wbc import controller as registry
from wbc.scenario import overrides
from wbc.errors import ConfigError
from wbc.results.outputs import OutputError, check_slug, confine
from wbc.textfile import load_toml

SWEEP_KEYS = ("name", "description", "scenarios", "controllers", "robots", "seeds", "set", "grid", "cases")
SEED_KEY = "disturbances.noise.seed"


@dataclass(frozen=True)
class SweepSpec:
    name: str
    description: str
    source: str
    scenarios: tuple[str, ...]            # shipped names or paths (resolved against the sweep file)
    controllers: tuple[str, ...]
    robots: tuple[str, ...]               # () = each scenario's own robot
    seeds: tuple[int, ...]                # () = each scenario's own noise (or none)
    fixed: dict[str, Any]                 # [set]
    grid: dict[str, list]                 # [grid]: key -> values (crossed)
    cases: tuple[dict[str, Any], ...]     # [[cases]] (crossed with the grid); ({},) if none

    @property
    def parameters(self) -> list[str]:
        """The swept keys: the table's parameter columns (besides scenario, robot, controller)."""
        keys = list(self.grid)
        for case in self.cases:
            keys += [k for k in case if k not in keys]
        if self.robots:
            keys.append("robot")
        if self.seeds:
            keys.append("seed")
        return keys


@dataclass(frozen=True)
class RunSpec:
    """One run, self-contained: a worker needs only wbc installed (no sweep or scenario file)."""

    index: int                            # position in the sweep (row order of the table)
    run_id: str
    controller: str
    raw: dict[str, Any] = field(repr=False)   # the resolved scenario (overrides applied)
    source: str = ""
    columns: dict[str, Any] = field(default_factory=dict)   # scenario, robot, parameters, hashes


def fail(source: str, key: str, expected: str, given: object = None, missing: bool = False):
    """One line naming the file, the key and what it should be (:class:`ConfigError`)."""
    raise ConfigError(source, key, expected, given, missing=missing)


def read_file(path: str | Path, keys: tuple[str, ...]) -> tuple[str, dict]:
    """A sweep or tune file: its name for messages and its table, every top-level key in ``keys``."""
    src = str(path)
    raw = load_toml(Path(path), ConfigError, src)
    for k in raw:
        if k not in keys:
            raise ConfigError.unknown_key(src, k, k, keys)
    return src, raw


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check a sweep file's shape (the scenarios are checked by :func:`expand`)."""
    path = Path(path)
    src, raw = read_file(path, SWEEP_KEYS)
    if "name" not in raw:
        fail(src, "name", "a folder name", missing=True)
    name = check_slug(raw["name"], src, "name")

    def strings(key: str, required: bool) -> tuple[str, ...]:
        v = raw.get(key, [])
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v) or (required and not v):
            fail(src, key, "a non-empty list of strings" if required else "a list of strings", v,
                  missing=required and key not in raw)
        return tuple(v)

    scenarios = tuple(_scenario_ref(s, path.parent) for s in strings("scenarios", True))
    controllers = strings("controllers", True)
    for c in controllers:
        registry.load_factory(c)                    # unknown controllers fail now
    seeds = raw.get("seeds", [])
    if not isinstance(seeds, list) or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                              for s in seeds):
        fail(src, "seeds", "a list of integers >= 0", seeds)
    tables = {}
    for key in ("set", "grid"):
        t = raw.get(key, {})
        if not isinstance(t, dict):
            fail(src, key, "a table of dotted keys", t)
        tables[key] = dotted_keys(t)
    for key, values in tables["grid"].items():
        if not isinstance(values, list) or not values:
            fail(src, f"grid.{key}", "a non-empty list of values", values)
    cases = raw.get("cases", [])
    if not isinstance(cases, list) or not all(isinstance(c, dict) for c in cases):
        fail(src, "cases", "a list of tables [[cases]] of dotted keys", cases)
    return SweepSpec(name=name, description=str(raw.get("description", "")), source=src,
                     scenarios=scenarios, controllers=controllers, robots=strings("robots", False),
                     seeds=tuple(seeds), fixed=tables["set"], grid=tables["grid"],
                     cases=tuple(dotted_keys(c) for c in cases) or ({},))


def dotted_keys(t: dict, prefix: str = "") -> dict[str, Any]:
    """``{"wall": {"stiffness": [..]}}`` and ``{"wall.stiffness": [..]}`` alike -> dotted keys."""
    out: dict[str, Any] = {}
    for k, v in t.items():
        if isinstance(v, dict):
            out.update(dotted_keys(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _scenario_ref(ref: str, base: Path) -> str:
    """A shipped name stays a name; a path is taken relative to the sweep file."""
    if ref.endswith(".toml") or "/" in ref:
        p = Path(ref)
        return str(p if p.is_absolute() else base / p)
    return ref


def _cell(value: Any) -> Any:
    """A table cell: scalars as they are, lists and tables as JSON text."""
    return value if isinstance(value, (int, float, str, bool)) else json.dumps(value)


def expand(spec: SweepSpec) -> list[RunSpec]:
    """Every run of the sweep, each scenario resolved and validated (errors name the file and key)."""
    from wbc.scenario.load import parse_scenario

    grid_keys = list(spec.grid)
    points = [dict(zip(grid_keys, combo)) for combo in itertools.product(*spec.grid.values())]
    runs: list[RunSpec] = []
    for ref in spec.scenarios:
        raw, source = overrides.read_raw(ref)
        has_noise = "noise" in raw.get("disturbances", {})
        if spec.seeds and not has_noise:
            fail(spec.source, "seeds", f"a scenario with a [disturbances.noise] table ({source} has none)",
                  list(spec.seeds))
        for robot, case, point, seed in itertools.product(spec.robots or (None,), spec.cases, points,
                                                           spec.seeds or (None,)):
            ov = {**spec.fixed, **case, **point}
            if robot is not None:
                ov["robot"] = robot
            if seed is not None:
                ov[SEED_KEY] = seed
            resolved = overrides.apply(raw, ov, source)
            sc = parse_scenario(resolved, source)   # the loader's checks and the scenario hash
            params = {k: _cell(ov[k]) for k in (*case, *point)}
            cols = {"scenario": sc.name, "robot": sc.robot.name, **params}
            if seed is not None:
                cols["seed"] = seed
            cols["overrides"] = json.dumps(ov, sort_keys=True)
            for ctrl in spec.controllers:
                runs.append(run_spec(len(runs), sc, ctrl, resolved, source, cols))
    return runs


def run_spec(index: int, sc, controller: str, resolved: dict, source: str, columns: dict) -> RunSpec:
    """The run of ``controller`` on the validated scenario ``sc`` (from the raw dict ``resolved``),
    its id the hash of its :func:`wbc.sweep.benchmark.run_key`: equal ids, equal runs."""
    from wbc.sweep.benchmark import run_key

    key = run_key(sc, controller)
    run_id = hashlib.sha256(json.dumps({"controller": controller, **key}, sort_keys=True).encode()).hexdigest()[:16]
    return RunSpec(index, run_id, controller, resolved, source,
                   {"run_id": run_id, **columns, "controller": controller,
                    "scenario_hash": key["scenario_hash"], "code_hash": key["code_hash"]})


def execute(spec: RunSpec) -> dict:
    """Run one sweep run (in a worker) and return its row: the spec's columns, then status,
    t_end, reason, every summary metric (wall hand as ``hand.*``) and ``wall_s`` [s]."""
    from wbc.sim.runner import Run, error_row
    from wbc.scenario.load import parse_scenario
    from wbc.results.scoreboard import row_of

    t0 = time.perf_counter()
    try:
        sc = parse_scenario(spec.raw, spec.source)
        result = Run(sc, spec.controller).execute()
        metrics = row_of(sc.name, spec.controller, result.summary, sc.wall.hand, sc.robot.name)
    except Exception as exc:  # noqa: BLE001 - a run that cannot start is a row
        metrics = error_row(spec.columns["scenario"], spec.controller, exc)
    metrics = {k: v for k, v in metrics.items() if k not in spec.columns}
    return {**spec.columns, **metrics, "wall_s": time.perf_counter() - t0}


@dataclass
class SweepOutcome:
    table: Any                          # pandas DataFrame, one row per run in sweep order
    folder: Path
    ran: list[str]                      # run ids executed now
    cached: list[str]                   # run ids found in the journal
    elapsed_s: float
    elsewhere: list[str] = field(default_factory=list)   # run ids another live sweep was running


def sweep_folder(spec: SweepSpec, out: Path | str) -> Path:
    return confine(Path(out), spec.name)


def run_sweep(spec: SweepSpec, out: Path | str = "runs", executor=None, *, force: bool = False,
              runs: list[RunSpec] | None = None, on_result: Callable[[RunSpec, dict], None] | None = None,
              flush_every_s: float = 2.0) -> SweepOutcome:
    """Run the sweep's missing runs on ``executor`` (default: the local pool) into
    ``out/<name>/`` (``rows.jsonl`` journal, ``table.parquet``, ``table.csv``, ``sweep.json``)."""
    from wbc.sweep.executors import LocalPool, WorkerLost
    from wbc.sim.runner import error_row
    from wbc.sweep.claims import Claims
    from wbc.sweep.table import SweepTable

    t0 = time.perf_counter()
    runs = expand(spec) if runs is None else runs
    table = SweepTable(sweep_folder(spec, out))
    table.write_manifest(spec, len(runs))
    done = {} if force else table.finished()
    unique: dict[str, RunSpec] = {}
    for r in runs:
        if r.run_id not in done:
            unique.setdefault(r.run_id, r)
    claims = Claims(table.folder)
    elsewhere = [k for k in unique if not claims.claim(k)]     # another live sweep runs these
    if not force and claims.held:           # finished by another sweep before we claimed them
        finished = table.finished()
        for k in [k for k in claims.held if k in finished]:
            claims.release(k)
            done[k] = finished[k]
    todo = [r for k, r in unique.items() if k in claims.held]
    cached = [r.run_id for r in runs if r.run_id in done]
    ran: list[str] = []
    last_flush = time.perf_counter()
    executor = executor or LocalPool()
    failed = True
    try:
        for run, result in executor.map(execute, todo):
            if isinstance(result, WorkerLost):
                row = {**run.columns, "status": "worker_lost", "t_end": 0.0, "reason": str(result)}
            elif isinstance(result, BaseException):
                row = {**run.columns, **error_row(run.columns["scenario"], run.controller, result)}
            else:
                row = result
            done[run.run_id] = table.append(row)
            claims.release(run.run_id)
            ran.append(run.run_id)
            if on_result is not None:
                on_result(run, row)
            if time.perf_counter() - last_flush > flush_every_s:
                t_write = time.perf_counter()
                table.write(runs, done)
                last_flush = time.perf_counter()
                # a large table costs more to rewrite: keep that under ~5 % of the client's time
                flush_every_s = max(flush_every_s, 20 * (last_flush - t_write))
        failed = False
    finally:
        claims.release_all()
        if elsewhere:                       # what the other sweep journaled meanwhile
            finished = table.finished()
            done.update({k: finished[k] for k in elsewhere if k in finished})
        try:
            df = table.write(runs, done)
        except OutputError:
            if not failed:
                raise
            # the error being raised (e.g. the journal write) is the one to report
    return SweepOutcome(df, table.folder, ran, cached, time.perf_counter() - t0,
                        [k for k in elsewhere if k not in done])
