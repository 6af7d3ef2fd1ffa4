"""Robot description: the names that make a humanoid (hand sites, foot frames, limbs, postures).

It is read from a TOML file (``models/<robot>.toml`` for the shipped robots, or any path); the MJCF
path inside it is relative to that file. A run folder keeps the description itself (TOML text +
MJCF text, :meth:`RobotDescription.embedded`) so a run is replayed without looking a robot up by
name; no other module hard-codes a robot name.
"""

from __future__ import annotations

import base64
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
    hash: str = ""                    # 16 hex digits of SHA-256 over the TOML, the MJCF and its files

    def embedded(self) -> dict:
        """The description as data (TOML text, MJCF text, the files the MJCF pulls in as base64
        under their paths relative to it, hash): what a run folder stores."""
        data = {"name": self.name, "hash": self.hash, "toml": Path(self.source).read_text(),
                "mjcf_file": self.mjcf.name, "mjcf": self.mjcf.read_text()}
        files = {rel: base64.b64encode(blob).decode() for rel, blob in pulled_in(self.mjcf)}
        if files:
            data["files"] = files
        return data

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


def pulled_in(mjcf: Path) -> list[tuple[str, bytes]]:
    """(path relative to the MJCF's folder, bytes) of every file the MJCF pulls in
    (:func:`wbc.model.model_files.model_files`)."""
    from wbc.model.model_files import model_files

    base = Path(mjcf).resolve().parent
    return [(Path(os.path.relpath(p, base)).as_posix(), p.read_bytes()) for p in model_files(mjcf)]


def description_hash(toml: bytes, mjcf: bytes, files: list[tuple[str, bytes]]) -> str:
    """The robot hash: TOML, MJCF and each pulled-in file with its relative path (a robot without
    such files hashes as TOML and MJCF alone)."""
    return content_hash(toml, mjcf, *(b for rel, blob in files for b in (rel.encode(), blob)))


CACHE = "wbc-robots"


def _cache_paths(folder: Path, embedded: dict, files: list[tuple[str, bytes]], source: str):
    """Where an embedded description lives in its cache folder (every path confined to it)."""
    model = folder / "model"
    targets = [(folder / "robot.toml", embedded["toml"].encode()),
               (model / (Path(embedded["mjcf_file"]).name or "robot.xml"), embedded["mjcf"].encode())]
    for rel, blob in files:
        p = model / rel
        if Path(rel).is_absolute() or folder.resolve() not in (p.resolve()).parents:
            raise RobotDescriptionError(source, f"robot.files.{rel}", "a path inside the robot's folder", rel)
        targets.append((p, blob))
    return targets


def _embedded_files(embedded: dict, source: str) -> list[tuple[str, bytes]]:
    files = embedded.get("files", {})
    if not isinstance(files, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in files.items()):
        raise RobotDescriptionError(source, "robot.files", "a table of relative paths to base64 text", type(files).__name__)
    try:
        return sorted((k, base64.b64decode(v, validate=True)) for k, v in files.items())
    except ValueError:
        raise RobotDescriptionError(source, "robot.files", "base64 text", "not base64") from None


def _materialise(embedded: dict, source: str) -> tuple[Path, Path]:
    """Write an embedded description (:meth:`RobotDescription.embedded`) to a content-addressed
    cache folder ``<TMPDIR>/wbc-robots/<hash>/`` and return the paths of its TOML and MJCF files.
    A cached file is checked against the embedded bytes before every use and rewritten
    (atomically) when it differs: a truncated or edited cache never reaches a run."""
    keys = ("name", "hash", "toml", "mjcf_file", "mjcf")
    if not isinstance(embedded, dict) or any(not isinstance(embedded.get(k), str) for k in keys):
        raise RobotDescriptionError(source, "robot", f"a robot name, a .toml path or a table with {keys}",
                                    type(embedded).__name__)
    files = _embedded_files(embedded, source)
    digest = description_hash(embedded["toml"].encode(), embedded["mjcf"].encode(), files)
    if digest != embedded["hash"]:
        raise RobotDescriptionError(source, "robot.hash", f"the hash of the embedded files ({digest})",
                                    embedded["hash"])
    mjcf_file = embedded["mjcf_file"]
    if mjcf_file in ("", ".", "..") or Path(mjcf_file).name != mjcf_file or "\x00" in mjcf_file:
        raise RobotDescriptionError(source, "robot.mjcf_file", "a plain file name (no folder, not '.' or '..')",
                                    mjcf_file)
    folder = Path(tempfile.gettempdir()) / CACHE / digest
    targets = _cache_paths(folder, embedded, files, source)
    for path, blob in targets:
        try:
            if path.read_bytes() == blob:
                continue
        except OSError:
            pass
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".wbc-tmp-{path.name}.")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(blob)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    return targets[0][0], targets[1][0]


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
        hash=description_hash(text, read_bytes(mjcf, RobotDescriptionError, "mjcf"), pulled_in(mjcf)),
    )
