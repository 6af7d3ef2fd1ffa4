"""Robot description: the names that make a humanoid (hand sites, foot frames, limbs, postures).

It is read from ``models/<robot>.toml`` beside the MJCF; no other module hard-codes a robot name.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from wbc.errors import RobotDescriptionError


@dataclass(frozen=True)
class HandSpec:
    """A hand contact point (point contact, 3-D force)."""

    name: str
    site: str
    body: str


@dataclass(frozen=True)
class FootSpec:
    """A foot sole (surface contact, 6-D wrench); ``sole`` = (length x, width y) [m]."""

    name: str
    site: str
    body: str
    sole: tuple[float, float]


@dataclass(frozen=True)
class RobotDescription:
    name: str
    mjcf: Path
    base_body: str
    free_joint: str
    hands: tuple[HandSpec, ...]
    feet: tuple[FootSpec, ...]
    limbs: dict[str, tuple[str, ...]]
    postures: dict[str, dict[str, float]]
    source: str

    def hand(self, name: str) -> HandSpec:
        for h in self.hands:
            if h.name == name:
                return h
        raise RobotDescriptionError(self.source, "hands", f"one of {[h.name for h in self.hands]}", name)


def models_dir() -> Path:
    """Folder of the shipped models (package data ``wbc.models``)."""
    return Path(str(resources.files("wbc.models")))


def _get(table: dict, key: str, kind: type | tuple, source: str, path: str):
    if key not in table:
        raise RobotDescriptionError(source, f"{path}{key}", _kind_name(kind), missing=True)
    value = table[key]
    if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
        raise RobotDescriptionError(source, f"{path}{key}", _kind_name(kind), value)
    return value


def _kind_name(kind) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    names = {str: "a string", dict: "a table", list: "a list", float: "a number", int: "a number"}
    return " or ".join(dict.fromkeys(names.get(k, k.__name__) for k in kinds))


def _postures(data: dict, source: str) -> dict[str, dict[str, float]]:
    """``[postures.<posture>]`` tables of joint angles [rad]: finite numbers, keys named
    ``postures.<posture>.<joint>`` in errors."""
    table = data.get("postures", {})
    if not isinstance(table, dict):
        raise RobotDescriptionError(source, "postures", "a table of posture tables", table)
    out = {}
    for name, angles in table.items():
        if not isinstance(angles, dict):
            raise RobotDescriptionError(source, f"postures.{name}", "a table of joint angles [rad]", angles)
        out[name] = {}
        for joint, a in angles.items():
            ok = isinstance(a, (int, float)) and not isinstance(a, bool)
            try:
                ok = ok and math.isfinite(a)
            except OverflowError:
                ok = False
            if not ok:
                raise RobotDescriptionError(source, f"postures.{name}.{joint}", "a finite joint angle [rad]", a)
            out[name][joint] = float(a)
    return out


def load_description(robot: str | Path) -> RobotDescription:
    """Load a robot description by name (shipped model) or by path to its TOML file."""
    path = Path(robot)
    if path.suffix != ".toml":
        path = models_dir() / f"{robot}.toml"
        if not path.exists():
            shipped = sorted(p.stem for p in models_dir().glob("*.toml"))
            raise RobotDescriptionError("robot", "robot", f"one of {shipped} or a path to a .toml", str(robot))
    source = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise RobotDescriptionError(source, "<file>", "a readable TOML file", str(exc)) from None
    mjcf = path.parent / _get(data, "mjcf", str, source, "")
    if not mjcf.exists():
        raise RobotDescriptionError(source, "mjcf", "an existing MJCF file", str(mjcf))
    hands = tuple(
        HandSpec(n, _get(t, "site", str, source, f"hands.{n}."), _get(t, "body", str, source, f"hands.{n}."))
        for n, t in _get(data, "hands", dict, source, "").items()
    )
    feet = []
    for n, t in _get(data, "feet", dict, source, "").items():
        sole = _get(t, "sole", list, source, f"feet.{n}.")
        if len(sole) != 2 or not all(isinstance(s, (int, float)) and s > 0 for s in sole):
            raise RobotDescriptionError(source, f"feet.{n}.sole", "two positive lengths [m]", sole)
        feet.append(FootSpec(n, _get(t, "site", str, source, f"feet.{n}."),
                             _get(t, "body", str, source, f"feet.{n}."), (float(sole[0]), float(sole[1]))))
    limbs = {k: tuple(v) for k, v in _get(data, "limbs", dict, source, "").items()}
    postures = _postures(data, source)
    return RobotDescription(
        name=_get(data, "name", str, source, ""), mjcf=mjcf,
        base_body=_get(data, "base_body", str, source, ""),
        free_joint=_get(data, "free_joint", str, source, ""),
        hands=hands, feet=tuple(feet), limbs=limbs, postures=postures, source=source,
    )
