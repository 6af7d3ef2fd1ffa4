"""Row-stacked views of several tasks: ``[J_1; J_2; …]``, ``[acc_ref_1; acc_ref_2; …]``, ….

A stacked attribute is a read-only **view** when the tasks' arrays are consecutive rows of one
buffer (the hand Jacobians are consecutive blocks of the RobotState's buffer; the outputs the
task set allocates per kind are rows of one array) and a preallocated copy, refreshed by
:meth:`Stack.refresh` on every update, otherwise. Attributes a task does not have, or has as
None, are zero rows (``velocity`` of a CoM row in a level with hands); an attribute no task has
is an AttributeError, one every task has as None is None.
"""

from __future__ import annotations

import numpy as np

# attributes that never change after the task is built: stacked once, never refreshed
CONSTANT = frozenset({"S", "S_perp", "force_damping", "weight", "force_weight"})


def _root(a: np.ndarray) -> np.ndarray:
    while isinstance(a.base, np.ndarray):
        a = a.base
    return a


def consecutive_view(arrays: list[np.ndarray]) -> np.ndarray | None:
    """``np.concatenate(arrays)`` as a read-only view, if the arrays are C-contiguous consecutive
    pieces of one C-contiguous allocation; else None."""
    a0 = arrays[0]
    root = _root(a0)
    if not root.flags.c_contiguous or not all(
            a.flags.c_contiguous and a.dtype == a0.dtype and a.shape[1:] == a0.shape[1:] and _root(a) is root
            for a in arrays):
        return None
    start = root.__array_interface__["data"][0]
    offsets = [a.__array_interface__["data"][0] - start for a in arrays]
    for off, a, nxt in zip(offsets, arrays, offsets[1:]):
        if off + a.nbytes != nxt:
            return None
    n = sum(a.size for a in arrays)
    first = offsets[0] // a0.itemsize
    view = root.reshape(-1)[first:first + n].reshape((-1, *a0.shape[1:]))
    view.flags.writeable = False
    return view


class Stack:
    """The tasks ``tasks`` (a tuple, in row order) stacked: ``stack.J``, ``stack.acc_ref``, … for
    any task attribute, built on first access; ``rows[name]`` is the slice of each task."""

    def __init__(self, tasks: tuple):
        self.tasks = tuple(tasks)
        self.dim = sum(t.dim for t in self.tasks)
        self.rows, k = {}, 0
        for t in self.tasks:
            self.rows[t.name] = slice(k, k + t.dim)
            k += t.dim
        self._copies: dict[str, np.ndarray] = {}     # refreshed on every update
        self._retired = False

    def retire(self) -> None:
        """The task set's membership changed and a task of this stack left it: every later read
        raises (a controller rebuilds its layout on a new ``structure_version``)."""
        for name in [k for k in self.__dict__ if not k.startswith("_") and k not in ("tasks", "dim", "rows")]:
            del self.__dict__[name]
        self._copies.clear()
        self._retired = True

    def _sources(self, name: str) -> list:
        return [getattr(t, name, None) for t in self.tasks]

    def __getattr__(self, name: str):
        if not name.startswith("_") and self.__dict__.get("_retired"):
            raise RuntimeError(f"stack of {'+'.join(self.rows)} read after the task set's membership "
                               "changed (rebuild on a new tasks.structure_version)")
        if name.startswith("_") or not any(hasattr(t, name) for t in self.tasks):
            raise AttributeError(f"no task of the stack has {name!r}")
        src = self._sources(name)
        if all(s is None for s in src):
            value = None
        else:
            value = consecutive_view(src) if all(s is not None for s in src) else None
            if value is None:
                shape = next(s for s in src if s is not None).shape[1:]
                buf = np.zeros((self.dim, *shape))
                self._fill(name, buf)
                if name not in CONSTANT:
                    self._copies[name] = buf
                value = buf.view()
                value.flags.writeable = False
        self.__dict__[name] = value
        return value

    def _fill(self, name: str, out: np.ndarray) -> None:
        for t, s in zip(self.tasks, self._sources(name)):
            if s is not None:
                out[self.rows[t.name]] = s

    def refresh(self, state_changed: bool) -> None:
        """After the tasks' update: copy the rows of the copied attributes; when the RobotState
        object changed, rebuild every attribute (the views pointed into the old one)."""
        if state_changed:
            for name in [k for k in self.__dict__ if not k.startswith("_") and k not in
                         ("tasks", "dim", "rows") and k not in CONSTANT]:
                del self.__dict__[name]
            self._copies.clear()
            return
        for name, buf in self._copies.items():
            self._fill(name, buf)
