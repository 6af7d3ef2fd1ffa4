"""The files a compiled MJCF model is built from, besides the MJCF itself: what the robot hash
covers, so that an edit of any of them makes earlier results stale.

``<include file=…>`` elements are followed recursively (a path relative to the including file,
else to the main file); asset files come from MuJoCo's own parse (:class:`mujoco.MjSpec` of the
same path the robot is compiled from, which has merged the includes and prefixed their asset
paths): meshes, skins and height fields under the ``<compiler>`` ``meshdir``, textures (and
cube faces) under ``texturedir``, both relative to the main file, ``assetdir`` setting both.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco

from wbc.model.mjcf_check import quiet_mujoco


def _includes(path: Path, root: Path, seen: set[Path]) -> None:
    try:
        tree = ET.parse(path)
    except (OSError, ET.ParseError):
        return
    for el in tree.iter("include"):
        name = el.get("file")
        if not name:
            continue
        for base in (path.parent, root):
            p = (base / name).resolve()
            if p.is_file():
                if p not in seen:
                    seen.add(p)
                    _includes(p, root, seen)
                break


def _assets(mjcf: Path) -> set[Path]:
    try:
        with quiet_mujoco():
            spec = mujoco.MjSpec.from_file(str(mjcf))      # the path as the robot compiles it
    except Exception:  # noqa: BLE001 - an MJCF MuJoCo rejects fails where the robot is compiled
        return set()
    base = mjcf.resolve().parent
    mesh_dir, tex_dir = base / (spec.meshdir or ""), base / (spec.texturedir or "")
    names = [(mesh_dir, m.file) for m in spec.meshes] + [(mesh_dir, s.file) for s in spec.skins]
    names += [(mesh_dir, h.file) for h in spec.hfields]
    for t in spec.textures:
        names += [(tex_dir, t.file), *((tex_dir, f) for f in getattr(t, "cubefiles", []) or [])]
    out = set()
    for folder, name in names:
        if name:
            p = (folder / name).resolve()
            if p.is_file():
                out.add(p)
    return out


def model_files(mjcf: Path | str) -> list[Path]:
    """Every file besides ``mjcf`` that compiling it reads (included MJCF, meshes, textures,
    height fields, skins), as resolved absolute paths in a stable order."""
    mjcf = Path(mjcf)
    seen: set[Path] = set()
    _includes(mjcf.resolve(), mjcf.resolve().parent, seen)
    files = (seen | _assets(mjcf)) - {mjcf.resolve()}
    return sorted(files, key=lambda p: str(p))
