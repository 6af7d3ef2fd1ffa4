"""The robot's MJCF as MuJoCo compiles it, or one line saying why not.

:func:`compile_mjcf` reads at most :data:`wbc.textfile.MAX_BYTES` of the file, compiles it with
MuJoCo (its warnings, e.g. "XML contains a 'NaN'", are kept off the terminal and out of the
working directory), turns MuJoCo's rejection into a :class:`~wbc.errors.RobotDescriptionError`
naming the file, and refuses a compiled model with a non-finite real value (``gravity="0 0
nan"``, a body at ``pos="0 0 inf"``, a gear of ``nan`` …): such a plant never moves, and every
check on it would pass. The error names the element and the attribute (``body 'base' pos``).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from wbc.errors import RobotDescriptionError
from wbc.textfile import read_bytes

# prefix of an MjModel array -> (MJCF element, object type of its rows)
_ELEMENTS = {
    "body": ("body", mujoco.mjtObj.mjOBJ_BODY), "jnt": ("joint", mujoco.mjtObj.mjOBJ_JOINT),
    "geom": ("geom", mujoco.mjtObj.mjOBJ_GEOM), "site": ("site", mujoco.mjtObj.mjOBJ_SITE),
    "cam": ("camera", mujoco.mjtObj.mjOBJ_CAMERA), "light": ("light", mujoco.mjtObj.mjOBJ_LIGHT),
    "mesh": ("mesh", mujoco.mjtObj.mjOBJ_MESH), "mat": ("material", mujoco.mjtObj.mjOBJ_MATERIAL),
    "pair": ("pair", mujoco.mjtObj.mjOBJ_PAIR), "eq": ("equality", mujoco.mjtObj.mjOBJ_EQUALITY),
    "tendon": ("tendon", mujoco.mjtObj.mjOBJ_TENDON), "actuator": ("actuator", mujoco.mjtObj.mjOBJ_ACTUATOR),
    "sensor": ("sensor", mujoco.mjtObj.mjOBJ_SENSOR), "key": ("key", mujoco.mjtObj.mjOBJ_KEY),
    "numeric": ("numeric", mujoco.mjtObj.mjOBJ_NUMERIC), "hfield": ("hfield", mujoco.mjtObj.mjOBJ_HFIELD),
    "tex": ("texture", mujoco.mjtObj.mjOBJ_TEXTURE),
}
_SIZES = {"body": "nbody", "jnt": "njnt", "geom": "ngeom", "site": "nsite", "cam": "ncam", "light": "nlight",
          "mesh": "nmesh", "mat": "nmat", "pair": "npair", "eq": "neq", "tendon": "ntendon", "actuator": "nu",
          "sensor": "nsensor", "key": "nkey", "numeric": "nnumeric", "hfield": "nhfield", "tex": "ntex"}


def _derived(name: str) -> bool:
    """Arrays MuJoCo computes from others at compile time (``*0``: at qpos0): reported after
    the values the file gave, which are the cause."""
    return name.endswith("0") or name in ("qpos_spring",)


def _real_arrays(m: mujoco.MjModel) -> list[tuple[str, np.ndarray]]:
    arrays = []
    for name in dir(m):
        if name.startswith("_"):
            continue
        try:
            value = getattr(m, name)
        except Exception:  # noqa: BLE001 - a property the bindings cannot read is no array
            continue
        if isinstance(value, np.ndarray) and value.dtype.kind == "f":
            arrays.append((name, value))
    return sorted(arrays, key=lambda a: (_derived(a[0]), a[0]))


def _given(values) -> str:
    return " ".join(f"{float(v):g}" for v in np.ravel(values))


def nonfinite_values(m: mujoco.MjModel) -> list[tuple[str, str]]:
    """(``"<element> '<name>' <attribute>"`` or ``option <field>``, its value) of every
    non-finite real value of the compiled model, the file's own values first."""
    out = []
    for field in dir(m.opt):
        value = getattr(m.opt, field) if not field.startswith("_") else None
        if isinstance(value, (float, np.ndarray)) and not np.isfinite(value).all():
            out.append((f"option {field}", _given(value)))
    for name, arr in _real_arrays(m):
        if np.isfinite(arr).all():
            continue
        prefix, _, attr = name.partition("_")
        if prefix in _ELEMENTS and arr.ndim >= 1 and arr.shape[0] == getattr(m, _SIZES[prefix]):
            element, objtype = _ELEMENTS[prefix]
            row = int(np.flatnonzero(~np.isfinite(arr.reshape(arr.shape[0], -1)).all(axis=1))[0])
            label = mujoco.mj_id2name(m, objtype, row) or f"#{row}"
            out.append((f"{element} {label!r} {attr}", _given(arr[row])))
        else:
            out.append((name, "a non-finite value"))
    return out


def _compile(path: Path) -> tuple[mujoco.MjModel | None, str]:
    """(model, "") or (None, MuJoCo's error on one line); MuJoCo's warnings are collected, not
    printed (its default handler also writes MUJOCO_LOG.TXT into the working directory)."""
    warnings: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(warnings.append)
    try:
        return mujoco.MjModel.from_xml_path(str(path)), ""
    except ValueError as exc:
        return None, "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
    finally:
        mujoco.set_mju_user_warning(previous)


def compile_mjcf(path: str | Path, source: str | None = None) -> mujoco.MjModel:
    """The compiled MJCF at ``path``; a one-line RobotDescriptionError naming ``path`` (or
    ``source``) when it is unreadable, larger than MAX_BYTES, rejected by MuJoCo, or when a
    real value of the compiled model is not finite (:func:`nonfinite_values`)."""
    path = Path(path)
    source = str(path) if source is None else source
    read_bytes(path, RobotDescriptionError, "mjcf", source)       # bounded, a file, readable
    m, error = _compile(path)
    if m is None:
        raise RobotDescriptionError(source, "mjcf", "an MJCF model MuJoCo compiles", error)
    bad = nonfinite_values(m)
    if bad:
        where, given = bad[0]
        raise RobotDescriptionError(source, where, "finite numbers (a model with a nan or inf value "
                                    "makes a plant that never moves)", given)
    return m
