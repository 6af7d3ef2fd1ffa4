"""``wbc show``: a scenario as the controllers see it, every default filled in.

The scenario is read by the loader itself with a :class:`RecordingReader`, which remembers every
value the loader took (given or default) under its key path; the result is the file's tables
with those values written in: every task table with its gains, weights, priorities and
trajectories, feet, wall, disturbances, the initial joint map (posture + overrides), and each
installed controller's settings (``[controllers.<name>]``, the defaults of its ``config_class``
under the scenario's values). Written as TOML (:func:`to_toml`) it is a scenario file again: it
loads to the same resolved values.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re
from pathlib import Path
from typing import Any

from wbc.scenario.reader import Reader


class RecordingReader(Reader):
    """A :class:`~wbc.scenario.reader.Reader` that records every value it returns, defaults
    included, as ``{key path: value}`` (paths as in error messages: ``feet.mode``,
    ``tasks.hands.right_hand.position.x[0].until``)."""

    def __init__(self, source: str):
        super().__init__(source)
        self.values: dict[str, Any] = {}

    def _keep(self, path: str, value):
        self.values[path] = list(value) if isinstance(value, tuple) else value
        return value

    def default(self, path, value):
        return self._keep(path, value)

    def number(self, t, key, path, default=None, **kw):
        return self._keep(f"{path}{key}", super().number(t, key, path, default, **kw))

    def integer(self, t, key, path, default, **kw):
        return self._keep(f"{path}{key}", super().integer(t, key, path, default, **kw))

    def string(self, t, key, path, default=None, choices=None):
        return self._keep(f"{path}{key}", super().string(t, key, path, default, choices))

    def vector(self, t, key, path, n, default=None):
        return self._keep(f"{path}{key}", super().vector(t, key, path, n, default))

    def trajectory(self, t, path, duration, dt):
        out = super().trajectory(t, path, duration, dt)
        for ax in ("x", "y", "z"):
            if ax not in t:                        # no segments: held at its initial value
                self._keep(f"{path}{ax}", [])
        return out


_PART = re.compile(r"([^.\[\]]+)((?:\[\d+\])*)")


def _put(tree: dict, path: str, value) -> None:
    """Set ``tree[a][b][i]…`` for the path ``a.b[i]…`` (lists grown as needed)."""
    node: Any = tree
    steps: list = []
    for name, idx in _PART.findall(path):
        steps.append(name)
        steps += [int(i) for i in re.findall(r"\d+", idx)]
    for step, nxt in zip(steps, steps[1:]):
        if isinstance(step, int):
            while len(node) <= step:
                node.append({} if not isinstance(nxt, int) else [])
        elif step not in node:
            node[step] = [] if isinstance(nxt, int) else {}
        node = node[step]
    last = steps[-1]
    if isinstance(last, int):
        while len(node) <= last:
            node.append(None)
    node[last] = value


def resolved(scenario: str | Path, sets: dict | None = None) -> tuple[dict[str, Any], Any]:
    """(the scenario's tables with every default filled in, the loaded :class:`~wbc.scenario.load.Scenario`)
    of a shipped name or path, with the ``--set`` overrides ``sets``."""
    from wbc.scenario import overrides
    from wbc import controller as registry
    from wbc.scenario.load import parse_scenario

    raw, source = overrides.read_raw(scenario)
    raw = overrides.apply(raw, sets or {}, source)
    reader = RecordingReader(source)
    sc = parse_scenario(raw, source, reader)
    out = copy.deepcopy(raw)
    for path, value in reader.values.items():
        _put(out, path, value)
    out["initial"] = {**out.get("initial", {}), "joints": dict(sc.initial.joints)}
    controllers = {}
    for name in sorted(set(registry.available()) | set(sc.controllers)):
        cls = registry.config_class(name)
        given = sc.controller_config(name)
        if cls is not None:
            config = registry.parse_config(cls, given, f"controllers.{name}", source)
            controllers[name] = {f.name: getattr(config, f.name) for f in dataclasses.fields(cls)}
        elif given:
            controllers[name] = given
        own = raw.get("controllers", {}).get(name, {}).get("tasks")
        if own is not None:             # its own gains and weights, as the file gave them
            controllers.setdefault(name, {})["tasks"] = copy.deepcopy(own)
    out["controllers"] = controllers
    order = ("name", "description", "robot", "duration", "dt", "control_every", "torque_limit", "initial",
             "feet", "wall", "switch", "tasks", "disturbances", "controllers")
    return {k: out[k] for k in (*order, *sorted(set(out) - set(order))) if k in out}, sc


# -- TOML ---------------------------------------------------------------------------------------
_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _multiline(v: str) -> bool:
    """True when ``v`` has lines and reads the same as a TOML multi-line basic string."""
    return ("\n" in v and "\\" not in v and '"""' not in v and not v.endswith('"')
            and not any(ord(c) < 32 and c != "\n" or ord(c) == 127 for c in v))


def _key(k: str) -> str:
    return k if _BARE.fullmatch(k) else json.dumps(k)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"{v!r} has no TOML form here")
        return repr(v)
    if isinstance(v, str):
        if _multiline(v):
            return '"""\n' + v + '"""'              # a multi-line string as written in scenario files
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    return json.dumps(str(v))


def to_toml(tree: dict, header: str = "") -> str:
    """``tree`` as TOML: scalars and lists (lists of tables inline) of a table first, then its
    sub-tables as ``[a.b]`` sections."""
    lines = [f"# {ln}" if ln else "#" for ln in header.splitlines()]

    def table(node: dict, prefix: tuple[str, ...]) -> None:
        plain = {k: v for k, v in node.items() if not isinstance(v, dict)}
        subs = {k: v for k, v in node.items() if isinstance(v, dict)}
        if prefix and (plain or not subs):
            lines.extend(["", "[" + ".".join(map(_key, prefix)) + "]"])
        lines.extend(f"{_key(k)} = {_value(v)}" for k, v in plain.items())
        for k, v in subs.items():
            table(v, (*prefix, k))
    table(tree, ())
    return "\n".join(lines).lstrip("\n") + "\n"


def show(scenario: str | Path, sets: dict | None = None, fmt: str = "toml") -> str:
    """The text of ``wbc show``: the resolved scenario as TOML (a loadable scenario file, with a
    header comment) or JSON."""
    tree, sc = resolved(scenario, sets)
    if fmt == "json":
        return json.dumps(tree, indent=2, ensure_ascii=False) + "\n"
    from wbc.results.provenance import relative_path

    header = (f"scenario {sc.name} resolved by `wbc show`: every default filled in, as the controllers see it\n"
              f"source: {relative_path(sc.source)}; scenario hash {sc.hash} (this file hashes differently:\n"
              "its text differs, its values do not)")
    return to_toml(tree, header)
