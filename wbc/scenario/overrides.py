"""Dotted-key overrides of a scenario (``--set key.path=value``, sweep parameters).

An override changes the scenario's raw TOML dict *before* validation: the result goes through
the same loader as a file, so it gives the same error messages and the same scenario hash as
the file edited by hand. A key path is dotted table keys with list indices as integers, e.g.
``wall.stiffness``, ``controllers.rns.k_d`` or ``disturbances.pushes.0.force.0``. A value is a
TOML value (``2000``, ``[3.0, 0, 0]``, ``true``, ``"contact"``); a word that is not TOML
(``contact``) is taken as a string.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from wbc.errors import ConfigError, ScenarioError
from wbc.scenario.load import read_scenario_raw
from wbc.scenario.load import parse_scenario


def parse_value(text: str) -> Any:
    """The TOML value written in ``text``; a bare word that is not TOML is a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_assignment(text: str, source: str = "--set") -> tuple[str, Any]:
    """``"key.path=value"`` -> (``"key.path"``, parsed value)."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise ConfigError(source, text, "key.path=value (e.g. wall.stiffness=2000)", text)
    return key, parse_value(value.strip())


def parse_assignments(texts: Iterable[str], source: str = "--set") -> dict[str, Any]:
    """Several ``key=value`` strings as one ordered {key: value} (a later key wins)."""
    return dict(parse_assignment(t, source) for t in texts)


def apply(raw: Mapping[str, Any], overrides: Mapping[str, Any], source: str) -> dict[str, Any]:
    """A deep copy of ``raw`` with each ``key.path -> value`` set.

    Missing tables along the path are created (the loader then rejects keys it does not know);
    a list index must exist; walking into a value that is neither a table nor a list fails
    with a :class:`~wbc.errors.ScenarioError` naming ``source`` and the key.
    """
    out = copy.deepcopy(dict(raw))
    for key, value in overrides.items():
        parts = key.split(".")
        node: Any = out
        for i, part in enumerate(parts):
            here = ".".join(parts[: i + 1])
            last = i == len(parts) - 1
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ScenarioError(source, here, f"an index 0..{len(node) - 1} of a list of {len(node)}",
                                        part)
                idx: Any = int(part)
            elif isinstance(node, dict):
                idx = part
                if not last and idx not in node:
                    if parts[i + 1].isdigit():
                        raise ScenarioError(source, here, f"a list with an element {parts[i + 1]} to set "
                                            f"{key!r} in", None, missing=True)
                    node[idx] = {}
            else:
                raise ScenarioError(source, ".".join(parts[:i]), "a table or a list to set "
                                    f"{key!r} in", node)
            if last:
                node[idx] = copy.deepcopy(value)
            else:
                node = node[idx]
    return out


def read_raw(path_or_name: str | Path) -> tuple[dict[str, Any], str]:
    """(raw TOML dict, source) of a scenario file or shipped name, with the loader's errors."""
    return read_scenario_raw(path_or_name)


def variant_name(name: str, scenario_hash: str, tuned: bool = False) -> str:
    """The name of a scenario changed by overrides: ``<name>@<first 8 hex digits of its
    scenario hash>`` (the ``scenario_hash`` of its runs' metadata begins with them); with
    ``tuned``, ``<untuned name>@tuned-<hash>``: the untuned scenario's name (itself perhaps a
    variant) with tuned overlays (``--tuned``; the scoreboard shows the two side by side)."""
    from wbc.results.scoreboard import TUNED

    return f"{name}{TUNED if tuned else '@'}{scenario_hash[:8]}"


def load(path_or_name: str | Path, overrides: Mapping[str, Any] | None = None,
         tuned: Mapping[str, Any] | None = None):
    """:func:`wbc.scenario.load_scenario` with ``overrides`` applied to the raw file first.

    When they change the file's values, the scenario is a variant named by
    :func:`variant_name` (e.g. ``push-recovery@1a2b3c4d``): its runs go to their own folders
    ``<out>/<name>@<hash>/<controller>/``, beside the nominal scenario's and never ranked with
    them, and no bound of ``tests/thresholds.toml`` applies to them. Overrides that change
    nothing of the experiment (none, values equal to the file's, or only the wall-clock
    ``time_limit``, which is not part of the scenario hash) give the scenario itself."""
    import dataclasses

    raw, source = read_raw(path_or_name)
    resolved = apply(raw, overrides or {}, source)
    sc = parse_scenario(resolved, source)
    if resolved != raw and sc.hash != parse_scenario(raw, source).hash:
        sc = dataclasses.replace(sc, name=variant_name(sc.name, sc.hash))
    if tuned:                       # the tuned overlays (--tuned) over that: <its name>@tuned-<hash>
        final = parse_scenario(apply(resolved, tuned, source), source)
        if final.hash != sc.hash:
            sc = dataclasses.replace(final, name=variant_name(sc.name, final.hash, tuned=True))
    return sc
