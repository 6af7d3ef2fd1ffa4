"""Tune files (``scenarios/tune/*.toml``, docs/tuning.md): the scenario a study tunes on, the K
variants every trial is scored on, the held-out variants only the best trial meets, and the
search space of each controller.

A variant is a named set of ``--set``-style overrides (noise seeds, push magnitudes, model
mismatch). Tuning and held-out variants must be disjoint: no held-out variant may resolve to the
scenario of a tuning variant (compared by the resolved scenario's hash), else the file is refused
with one line naming both. The search space of a controller is the ``tune=`` range of each of its
settings (:func:`wbc.controller.setting_spaces`) and its ``tune_tasks`` gains; a tune file's
``[space.<controller>]`` table replaces or narrows them, each checked against the setting's
declared range (a task gain against ``>= 0``). A space may never touch the references, the plant,
the contacts or the disturbances: only ``controllers.<name>.*`` keys are tuned.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from wbc import controller as registry
from wbc.controller import Rule, Space, check_space, setting_spaces, space_of
from wbc.errors import ConfigError
from wbc.results.outputs import check_slug
from wbc.scenario import overrides
from wbc.scenario.tasks import CONTROLLER_TASK_KEYS
from wbc.sweep.run import dotted_keys, fail, read_file
from wbc.textfile import load_toml

TUNE_KEYS = ("name", "description", "scenario", "trials", "batch", "seed", "objective", "set", "variants",
             "held_out", "space")
OBJECTIVES = ("score", "pareto")
VARIANT_KEYS = ("name", "set")
TASK_RULE = Rule(min=0.0)          # every task gain and weight: a number >= 0 (wbc.scenario.tasks)


@dataclass(frozen=True)
class Variant:
    name: str
    overrides: dict[str, Any]          # dotted keys -> values, applied over the tune file's [set]


@dataclass(frozen=True)
class TuneSpec:
    name: str
    description: str
    source: str
    scenario: str                      # shipped name or path
    trials: int
    batch: int                         # trials asked, run and told together (the determinism unit)
    seed: int
    objective: str                     # "score" (one value) or "pareto" (tracking, effort)
    fixed: dict[str, Any]              # [set]: every run
    variants: tuple[Variant, ...]      # the K variants each trial is scored on
    held_out: tuple[Variant, ...]      # re-scored with the best trial only
    spaces: dict[str, dict[str, Any]]  # controller -> {key: space table} of [space.<controller>]




def _flat_spaces(t: dict, prefix: str = "") -> dict[str, Any]:
    """Dotted keys of a ``[space.<controller>]`` table, down to the space tables ({log = [a, b]})."""
    from wbc.controller import SPACE_KINDS

    out: dict[str, Any] = {}
    for k, v in t.items():
        if isinstance(v, dict) and not (len(v) == 1 and next(iter(v)) in SPACE_KINDS):
            out.update(_flat_spaces(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def default_spec(scenario: str) -> TuneSpec:
    """The study of a scenario without a tune file: one nominal variant, none held out."""
    return TuneSpec(name=Path(str(scenario)).stem, description="", source=str(scenario), scenario=str(scenario),
                    trials=20, batch=4, seed=0, objective="score", fixed={},
                    variants=(Variant("nominal", {}),), held_out=(), spaces={})


def shipped_tune_file(scenario: str) -> Path | None:
    """``scenarios/tune/<scenario>.toml`` when it is shipped."""
    from importlib import resources

    p = Path(str(resources.files("wbc.scenarios"))) / "tune" / f"{Path(scenario).stem}.toml"
    return p if p.is_file() else None


def is_tune_file(path: str | Path) -> bool:
    """A .toml that names a ``scenario`` (a scenario file names its ``robot`` and ``tasks`` instead)."""
    p = Path(path)
    if p.suffix != ".toml" or not p.is_file():
        return False
    return "scenario" in load_toml(p, ConfigError, str(p))


def load_tune(path: str | Path) -> TuneSpec:
    """Read and check a tune file (its variants are resolved and compared by :func:`check_disjoint`)."""
    path = Path(path)
    src, raw = read_file(path, TUNE_KEYS)
    if not isinstance(raw.get("scenario"), str):
        fail(src, "scenario", "a shipped scenario name or a .toml path", raw.get("scenario"),
              missing="scenario" not in raw)
    scenario = raw["scenario"]
    if scenario.endswith(".toml") or "/" in scenario:
        p = Path(scenario)
        scenario = str(p if p.is_absolute() else path.parent / p)
    name = check_slug(raw.get("name", path.stem), src, "name")

    def integer(key: str, default: int, low: int) -> int:
        v = raw.get(key, default)
        if not isinstance(v, int) or isinstance(v, bool) or v < low:
            fail(src, key, f"an integer >= {low}", v)
        return v
    objective = raw.get("objective", "score")
    if objective not in OBJECTIVES:
        fail(src, "objective", "one of " + ", ".join(OBJECTIVES), objective)
    fixed = raw.get("set", {})
    if not isinstance(fixed, dict):
        fail(src, "set", "a table of dotted keys", fixed)

    def variants(key: str, required: bool) -> tuple[Variant, ...]:
        v = raw.get(key, [])
        if not isinstance(v, list) or (required and not v) or not all(isinstance(x, dict) for x in v):
            fail(src, key, f"a {'non-empty ' if required else ''}list of tables [[{key}]] with name and set", v,
                  missing=required and key not in raw)
        out = []
        for i, t in enumerate(v):
            for k in t:
                if k not in VARIANT_KEYS:
                    raise ConfigError.unknown_key(src, f"{key}[{i}].{k}", k, VARIANT_KEYS)
            if not isinstance(t.get("name"), str) or not t["name"]:
                fail(src, f"{key}[{i}].name", "a name", t.get("name"), missing="name" not in t)
            if not isinstance(t.get("set", {}), dict):
                fail(src, f"{key}[{i}].set", "a table of dotted keys", t.get("set"))
            out.append(Variant(t["name"], dotted_keys(t.get("set", {}))))
        return tuple(out)
    tuning, held = variants("variants", True), variants("held_out", False)
    names = [v.name for v in (*tuning, *held)]
    for n in names:
        if names.count(n) > 1:
            fail(src, "variants", "variant names used once across variants and held_out", n)
    spaces = raw.get("space", {})
    if not isinstance(spaces, dict) or not all(isinstance(t, dict) for t in spaces.values()):
        fail(src, "space", "tables [space.<controller>] of key = {log|linear|integer|choice = ...}", spaces)
    return TuneSpec(name=name, description=str(raw.get("description", "")), source=src, scenario=scenario,
                    trials=integer("trials", 100, 1), batch=integer("batch", 8, 1), seed=integer("seed", 0, 0),
                    objective=objective, fixed=dotted_keys(fixed), variants=tuning, held_out=held,
                    spaces={c: _flat_spaces(t) for c, t in spaces.items()})


def resolve(spec: TuneSpec, variant: Variant, params: dict[str, Any] | None = None) -> tuple[dict, str, Any]:
    """(resolved raw scenario, source, validated Scenario) of ``variant`` with the trial's
    ``params`` (dotted ``--set`` keys) applied last."""
    from wbc.scenario.load import parse_scenario

    raw, source = overrides.read_raw(spec.scenario)
    resolved = overrides.apply(raw, {**spec.fixed, **variant.overrides, **(params or {})}, source)
    return resolved, source, parse_scenario(resolved, source)


def check_disjoint(spec: TuneSpec) -> dict[str, str]:
    """variant name -> resolved scenario hash, every variant validated; a held-out variant equal
    to a tuning variant (same resolved scenario) is one line naming both."""
    hashes = {}
    for v in (*spec.variants, *spec.held_out):
        hashes[v.name] = resolve(spec, v)[2].hash
    tuning = {hashes[v.name]: v.name for v in spec.variants}
    for v in spec.held_out:
        if hashes[v.name] in tuning:
            fail(spec.source, "held_out", "variants disjoint from the tuning variants (a held-out variant "
                  "the optimiser has seen scores nothing)",
                  f"held-out {v.name!r} is the scenario of variant {tuning[hashes[v.name]]!r}")
    return hashes


# -- the search space of one controller ----------------------------------------------------------
@dataclass(frozen=True)
class Parameter:
    name: str                  # the study's parameter name: a setting ("k_d") or "tasks.com.kp"
    space: Space
    keys: tuple[str, ...]      # the --set keys it writes (a "hands.*" gain: one per hand)
    default: Any               # the untuned value (None where it differs between hands)


def _task_keys(task: str, rest: str, hands: tuple[str, ...]) -> tuple[str, ...]:
    if task == "hands":
        hand, _, key = rest.partition(".")
        return tuple(f"hands.{h}.{key}" for h in (hands if hand == "*" else (hand,)))
    return (f"{task}.{rest}",)


def parameters(controller: str, spec: TuneSpec, sc) -> list[Parameter]:
    """The search space of ``controller`` on the scenario ``sc``: its settings' ``tune=`` spaces and
    its ``tune_tasks``, with the tune file's ``[space.<controller>]`` over them; every space
    checked against the range of what it sets (one line naming the key otherwise)."""
    factory = registry.load_factory(controller)
    cls = registry.config_class(controller)
    where = f"{factory.__module__}.{getattr(factory, '__qualname__', controller)}"
    given = {**(setting_spaces(cls) if cls else {}),
             **{f"tasks.{k}": s for k, s in dict(getattr(factory, "tune_tasks", {}) or {}).items()}}
    declared = set(given)
    sources = dict.fromkeys(given, where)
    for key, table in spec.spaces.get(controller, {}).items():
        given[key], sources[key] = space_of(table, spec.source, f"space.{controller}.{key}"), spec.source
    settings = {f.name: f for f in fields(cls)} if cls else {}
    hands = tuple(sc.hands)
    specs = {s.name if s.kind == "hand" else s.kind: s for s in sc.task_specs}
    out = []
    for name, space in given.items():
        src = sources[name]
        label = f"space.{controller}.{name}" if src == spec.source else name
        if not name.startswith("tasks."):
            if name not in settings:
                raise ConfigError.unknown_key(src, label, name, [*settings, *(k for k in declared if k.startswith("tasks."))])
            f = settings[name]
            check_space(space, registry._kind(f), f.metadata.get(registry.SETTING, Rule()), src, label)
            default = sc.controller_config(controller).get(name, f.default)
            out.append(Parameter(name, space, (f"controllers.{controller}.{name}",), default))
            continue
        task, _, rest = name[len("tasks."):].partition(".")
        key = rest.rpartition(".")[2]
        hand = rest.partition(".")[0] if task == "hands" else None
        if (task not in CONTROLLER_TASK_KEYS or key not in CONTROLLER_TASK_KEYS[task]
                or (task == "hands" and (rest.count(".") != 1 or hand not in ("*", *hands)))
                or (task != "hands" and "." in rest)):
            fail(src, label, "a task gain or weight: tasks.<com|momentum|swing|trunk|posture>.<key> or "
                  "tasks.hands.<hand|*>.<key> with a key of " + json.dumps(CONTROLLER_TASK_KEYS), name)
        if task != "hands" and task not in specs:
            continue                                    # no such task here (trunk, swing): nothing to tune
        check_space(space, float, TASK_RULE, src, label)
        keys = _task_keys(task, rest, hands)
        values = {getattr(specs[k.split(".")[1]] if task == "hands" else specs[task], key) for k in keys}
        default = values.pop() if len(values) == 1 else None
        out.append(Parameter(name, space, tuple(f"controllers.{controller}.tasks.{k}" for k in keys),
                             default if not isinstance(default, tuple) else None))
    if not out:
        fail(spec.source, f"space.{controller}", f"a search space ({controller} declares none)", None, missing=True)
    return out


def assignments(params: list[Parameter], values: dict[str, Any]) -> dict[str, Any]:
    """The ``--set`` overrides of one trial: each parameter's value at each of its keys."""
    out = {}
    for p in params:
        if p.name in values:
            for k in p.keys:
                out[k] = values[p.name]
    return out
