"""Robot description: the names that make a humanoid (hand sites, foot frames, limbs, postures).

It is read from a TOML file (``models/<robot>.toml`` for the shipped robots, or any path); the MJCF
path inside it is relative to that file. A run folder keeps the description itself (TOML text +
MJCF text, :meth:`RobotDescription.embedded`) so a run is replayed without looking a robot up by
name; no other module hard-codes a robot name.
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from wbc.errors import RobotDescriptionError
from wbc.textfile import load_toml, read_bytes


@dataclass(frozen=True)
class HandSite:
    """A hand contact point (point contact, 3-D force)."""

    name: str
    site: str
    body: str


@dataclass(frozen=True)
class FootSite:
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
    hands: tuple[HandSite, ...]
    feet: tuple[FootSite, ...]
    limbs: dict[str, tuple[str, ...]]
    postures: dict[str, dict[str, float]]
    source: str
    hash: str = ""                    # 16 hex digits of SHA-256 over the TOML and the MJCF bytes

    def embedded(self) -> dict:
        """The description as data (TOML text, MJCF text, hash): what a run folder stores."""
        return {"name": self.name, "hash": self.hash, "toml": Path(self.source).read_text(),
                "mjcf_file": self.mjcf.name, "mjcf": self.mjcf.read_text()}

    def hand(self, name: str) -> HandSite:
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


def shipped_robots() -> list[str]:
    return sorted(p.stem for p in models_dir().glob("*.toml"))


def content_hash(*blobs: bytes) -> str:
    h = hashlib.sha256()
    for b in blobs:
        h.update(hashlib.sha256(b).digest())
    return h.hexdigest()[:16]


def _materialise(embedded: dict, source: str) -> tuple[Path, Path]:
    """Write an embedded description (:meth:`RobotDescription.embedded`) to a content-addressed
    cache folder once and return the paths of its TOML and MJCF files."""
    keys = ("name", "hash", "toml", "mjcf_file", "mjcf")
    if not isinstance(embedded, dict) or any(not isinstance(embedded.get(k), str) for k in keys):
        raise RobotDescriptionError(source, "robot", f"a robot name, a .toml path or a table with {keys}",
                                    type(embedded).__name__)
    digest = content_hash(embedded["toml"].encode(), embedded["mjcf"].encode())
    if digest != embedded["hash"]:
        raise RobotDescriptionError(source, "robot.hash", f"the hash of the embedded files ({digest})",
                                    embedded["hash"])
    mjcf_file = embedded["mjcf_file"]
    if mjcf_file in ("", ".", "..") or Path(mjcf_file).name != mjcf_file or "\x00" in mjcf_file:
        raise RobotDescriptionError(source, "robot.mjcf_file", "a plain file name (no folder, not '.' or '..')",
                                    mjcf_file)
    folder = Path(tempfile.gettempdir()) / "wbc-robots" / digest
    toml_path, mjcf_path = folder / "robot.toml", folder / mjcf_file
    if not toml_path.exists():
        folder.mkdir(parents=True, exist_ok=True)
        for path, text in ((mjcf_path, embedded["mjcf"]), (toml_path, embedded["toml"])):
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.")
            with os.fdopen(fd, "w") as fh:
                fh.write(text)
            os.replace(tmp, path)
    return toml_path, mjcf_path


DESCRIPTION_KEYS = ("name", "mjcf", "base_body", "free_joint", "hands", "feet", "limbs", "postures")


def load_description(robot: str | Path | dict, base: Path | None = None) -> RobotDescription:
    """Load a robot description by name (shipped model), by path to its TOML file (relative to
    the folder ``base`` of the file that names it, else to the working directory), or from the
    table a run folder embeds (:meth:`RobotDescription.embedded`)."""
    mjcf_override = None
    if isinstance(robot, dict):
        robot, mjcf_override = _materialise(robot, str(base or "robot"))
    path = Path(robot)
    if path.suffix == ".toml" and base is not None and not path.is_absolute():
        path = base / path
    if path.suffix != ".toml":
        path = models_dir() / f"{robot}.toml"
        if not path.exists():
            raise RobotDescriptionError("robot", "robot", f"one of {shipped_robots()} or a path to a .toml",
                                        str(robot))
    source = str(path)
    text = read_bytes(path, RobotDescriptionError)
    data = load_toml(path, RobotDescriptionError, source, text)
    for key in data:
        if key not in DESCRIPTION_KEYS:
            raise RobotDescriptionError.unknown_key(source, key, key, DESCRIPTION_KEYS)
    mjcf = mjcf_override or path.parent / _get(data, "mjcf", str, source, "")
    if not mjcf.exists():
        raise RobotDescriptionError(source, "mjcf", "an existing MJCF file", str(mjcf))
    hands = tuple(
        HandSite(n, _get(t, "site", str, source, f"hands.{n}."), _get(t, "body", str, source, f"hands.{n}."))
        for n, t in _get(data, "hands", dict, source, "").items()
    )
    feet = []
    for n, t in _get(data, "feet", dict, source, "").items():
        sole = _get(t, "sole", list, source, f"feet.{n}.")
        if len(sole) != 2 or not all(isinstance(s, (int, float)) and s > 0 for s in sole):
            raise RobotDescriptionError(source, f"feet.{n}.sole", "two positive lengths [m]", sole)
        feet.append(FootSite(n, _get(t, "site", str, source, f"feet.{n}."),
                             _get(t, "body", str, source, f"feet.{n}."), (float(sole[0]), float(sole[1]))))
    limbs = {k: tuple(v) for k, v in _get(data, "limbs", dict, source, "").items()}
    postures = _postures(data, source)
    return RobotDescription(
        name=_get(data, "name", str, source, ""), mjcf=mjcf,
        base_body=_get(data, "base_body", str, source, ""),
        free_joint=_get(data, "free_joint", str, source, ""),
        hands=hands, feet=tuple(feet), limbs=limbs, postures=postures, source=source,
        hash=content_hash(text, read_bytes(mjcf, RobotDescriptionError, "mjcf")),
    )
