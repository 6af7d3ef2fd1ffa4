"""Every leaf of every shipped scenario, mutated (deleted, wrong type, negative, huge, NaN, a bad
name, an empty list, a list of the wrong length): the loader answers with one line naming the
key, or the scenario is valid and a few control steps of it run without an exception (a failing
run is a recorded status, never a traceback).

Accepted mutations are run for ``STEPS`` control steps (duration cut after validation) with the
controller whose settings were mutated, else ``pd-hold``; the counts are printed (``-s``). The
loader's answers to every mutation are checked in the quick subset (parsing only, seconds); the
runs of the accepted ones (a robot and plant built per mutation, minutes) are ``slow``.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from collections import Counter

import numpy as np
import pytest

from wbc.errors import ConfigError, WbcError
from wbc.scenario import parse_scenario, resolve_scenario_path, shipped_scenarios

STEPS = 3
DELETE = object()
# keys that other keys are checked against: a mutation may be reported at the dependent key
GLOBAL = ("duration", "dt", "control_every")
RELATED = {"wall": ("tasks",), "tasks": ("wall",), "initial": ("postures",)}


def leaves(node, path=()):
    """(path, value) of every scalar and list leaf (lists of tables are descended into)."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from leaves(v, (*path, k))
    elif isinstance(node, list) and node and all(isinstance(x, dict) for x in node):
        yield path, node
        for i, v in enumerate(node):
            yield from leaves(v, (*path, i))
    else:
        yield path, node


def mutations(value):
    yield "delete", DELETE
    yield "wrong type", "text" if not isinstance(value, str) else 1.5
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        yield "negative", -abs(value) - 1 if isinstance(value, int) else -abs(value) - 1.0
        yield "huge", 10**18 if isinstance(value, int) else 1e300
        yield "tiny", 1 if isinstance(value, int) else 5e-324
        yield "nan", math.nan
        yield "inf", math.inf
    if isinstance(value, str):
        yield "bad name", "../../escaped"
        yield "empty", ""
    if isinstance(value, list):
        yield "empty list", []
        yield "wrong length", [*value, value[-1]] if value else [0.0]
        if value:
            yield "short", value[:-1]
    if isinstance(value, bool):
        yield "number for bool", 1


def setpath(raw, path, value):
    node = raw
    for k in path[:-1]:
        node = node[k]
    if value is DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value


def dotted(path) -> str:
    out = ""
    for k in path:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else str(k))
    return out


def names_the_key(exc: ConfigError, path) -> bool:
    first = exc.key.replace("[", ".").split(".")[0].strip()
    return path[0] in GLOBAL or first == path[0] or first in RELATED.get(path[0], ())


def short_run(sc, controller: str) -> str:
    from wbc.sim.runner import Run

    sc = dataclasses.replace(sc, duration=STEPS * sc.control_every * sc.dt)
    with np.errstate(all="ignore"):          # 1e300 gains overflow: the run records the divergence
        return Run(sc, controller).execute().status


def mutate_scenario(name: str, execute: bool = True) -> tuple[Counter, list[str]]:
    """Every mutation of every leaf of shipped scenario ``name``: (outcome counts, bad answers);
    accepted mutations are run when ``execute``, else counted as ``accepted``."""
    counts: Counter = Counter()
    bad: list[str] = []
    base = tomllib.loads(resolve_scenario_path(name).read_text())
    source = f"{name}.toml"
    for path, value in list(leaves(base)):
        for kind, new in mutations(value):
            raw = copy.deepcopy(base)
            setpath(raw, path, new)
            where = f"{name}: {dotted(path)} {kind}"
            try:
                sc = parse_scenario(raw, source)
            except ConfigError as exc:
                msg = str(exc)
                if "\n" in msg or not msg.startswith(exc.source) or not names_the_key(exc, path):
                    bad.append(f"{where}: {msg}")
                counts["refused"] += 1
                continue
            except Exception as exc:  # noqa: BLE001 - what the test hunts
                bad.append(f"{where}: {type(exc).__name__}: {exc}")
                continue
            if not execute:
                counts["accepted"] += 1
                continue
            controller = path[1] if path[0] == "controllers" and len(path) > 2 else "pd-hold"
            try:
                status = short_run(sc, controller)
            except WbcError as exc:
                counts["refused at start"] += 1
                if "\n" in str(exc):
                    bad.append(f"{where}: {exc}")
                continue
            except Exception as exc:  # noqa: BLE001
                bad.append(f"{where}: run raised {type(exc).__name__}: {exc}")
                continue
            counts[f"ran: {status}"] += 1
    return counts, bad


def _mutate_in_worker(name: str) -> tuple[Counter, list[str]]:
    import wbc

    with wbc.single_threaded_blas():
        return mutate_scenario(name)


def _report(capsys, counts: Counter, bad: list[str], n_scenarios: int) -> None:
    total = sum(counts.values()) + len(bad)
    with capsys.disabled():
        print(f"\n{total} mutations of {n_scenarios} scenarios: "
              + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + f", bad {len(bad)}")
    assert not bad, "\n".join(bad[:40])


def test_every_leaf_mutation_is_an_error_naming_the_key_or_accepted(capsys):
    """The loader's answer to every mutation of every shipped scenario (nothing run)."""
    names = shipped_scenarios()
    counts: Counter = Counter()
    bad: list[str] = []
    for name in names:
        c, b = mutate_scenario(name, execute=False)
        counts.update(c)
        bad.extend(b)
    _report(capsys, counts, bad, len(names))
    assert counts["refused"] > 0 and counts["accepted"] > 0


@pytest.mark.slow
def test_every_leaf_mutation_is_an_error_naming_the_key_or_a_valid_run(capsys, tmp_path, monkeypatch):
    """The scenarios of the benchmark suite are mutated in a process pool (one worker per core),
    largest robots first (the scenarios outside the suite, wbc.sweep.benchmark.OUTSIDE_SUITE,
    are mutated without running, above: their runs would add CI time)."""
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    from wbc.sweep.benchmark import suite_scenarios

    monkeypatch.chdir(tmp_path)              # MuJoCo writes MUJOCO_LOG.TXT beside diverging runs
    names = sorted(suite_scenarios(), key=lambda n: ("talos" not in n and "g1" not in n, n))
    counts: Counter = Counter()
    bad: list[str] = []
    with ProcessPoolExecutor(max_workers=max(1, min(len(names), os.cpu_count() or 1)),
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        for c, b in pool.map(_mutate_in_worker, names):
            counts.update(c)
            bad.extend(b)
    _report(capsys, counts, bad, len(names))
    assert counts["refused"] > 0 and any(k.startswith("ran") for k in counts)
