"""Typed reading of a scenario's TOML tables: every value checked where it is read, and every
error one line naming the file, the key path and what is allowed (:class:`~wbc.errors.ScenarioError`)."""

from __future__ import annotations

import math

from wbc.errors import ScenarioError
from wbc.tasks.base import AXES
from wbc.tasks.trajectory import SEGMENT_KINDS, Trajectory


def _finite(v: float) -> bool:
    """math.isfinite that also rejects TOML integers too large for a float (OverflowError)."""
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


class Reader:
    """Typed access to a TOML table that reports the file and key path on every error."""

    def __init__(self, source: str):
        self.source = source

    def default(self, path: str, value):
        """``value``, the default of the absent key ``path`` that a caller fills in itself
        (a hook: :class:`wbc.scenario.show.RecordingReader` records it)."""
        return value

    def fail(self, path: str, expected: str, given: object = None, missing: bool = False):
        raise ScenarioError(self.source, path, expected, given, missing=missing)

    def fail_unknown(self, path: str, key: str, allowed) -> None:
        """An unknown key ``path``: the allowed ones and the closest as ``did you mean``."""
        raise ScenarioError.unknown_key(self.source, path, key, allowed)

    def table(self, parent: dict, key: str, path: str, allowed: tuple[str, ...] | None, required=False) -> dict:
        full = f"{path}{key}"
        if key not in parent:
            if required:
                self.fail(full, "a table", missing=True)
            return {}
        table = parent[key]
        if not isinstance(table, dict):
            self.fail(full, "a table", table)
        if allowed is not None:
            self.keys(table, allowed, full + ".")
        return table

    def table_list(self, parent: dict, key: str, path: str, allowed: tuple[str, ...], listed: str,
                   item: str) -> list[tuple[str, dict]]:
        """The ``[[path.key]]`` tables of ``parent`` (none if absent), each checked to be a table
        with keys in ``allowed``: ``(prefix "path.key[i].", table)`` pairs. ``listed`` and
        ``item`` name what the list and one entry should be in the error line."""
        full = f"{path}{key}"
        tables = parent.get(key, [])
        if not isinstance(tables, list):
            self.fail(full, listed, tables)
        out = []
        for i, t in enumerate(tables):
            if not isinstance(t, dict):
                self.fail(f"{full}[{i}]", item, t)
            self.keys(t, allowed, f"{full}[{i}].")
            out.append((f"{full}[{i}].", t))
        return out

    def keys(self, table: dict, allowed: tuple[str, ...], path: str) -> None:
        for k in table:
            if k not in allowed:
                self.fail_unknown(f"{path}{k}", k, allowed)

    def number(self, table: dict, key: str, path: str, default=None, *, min=None, positive=False,
               max=None) -> float:
        full = f"{path}{key}"
        if key not in table:
            if default is None:
                self.fail(full, "a number", missing=True)
            return default
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
            self.fail(full, "a finite number", v)
        if positive and v <= 0:
            self.fail(full, "a number > 0", v)
        if min is not None and v < min:
            self.fail(full, f"a number >= {min}", v)
        if max is not None and v > max:
            self.fail(full, f"a number <= {max}", v)
        return float(v)

    def integer(self, table: dict, key: str, path: str, default: int, *, min: int) -> int:
        v = table.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < min:
            self.fail(f"{path}{key}", f"an integer >= {min}", v)
        return v

    def string(self, table: dict, key: str, path: str, default=None, choices=None) -> str:
        full = f"{path}{key}"
        if key not in table:
            if default is None:
                self.fail(full, "a string" if not choices else f"one of {', '.join(choices)}", missing=True)
            return default
        v = table[key]
        if not isinstance(v, str):
            self.fail(full, "a string", v)
        if choices is not None and v not in choices:
            self.fail(full, f"one of {', '.join(choices)}", v)
        return v

    def vector(self, table: dict, key: str, path: str, n: int, default=None) -> tuple[float, ...]:
        full = f"{path}{key}"
        if key not in table:
            if default is None:
                self.fail(full, f"a list of {n} numbers", missing=True)
            return tuple(default)
        v = table[key]
        if (not isinstance(v, list) or len(v) != n
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and _finite(x)
                           for x in v)):
            self.fail(full, f"a list of {n} finite numbers", v)
        return tuple(float(x) for x in v)

    def trajectory(self, table: dict, path: str, duration: float, dt: float) -> tuple[Trajectory, Trajectory, Trajectory]:
        """Per axis x, y, z the segments {kind, until, …}: consecutive, each at least one time
        step ``dt`` long (a shorter one is a step, and its quintic or sine derivatives overflow)."""
        self.keys(table, AXES, path)
        out = []
        for ax in AXES:
            pieces = table.get(ax, [])
            apath = f"{path}{ax}"
            if not isinstance(pieces, list):
                self.fail(apath, "a list of segments {kind, until, to}", pieces)
            parsed, t_prev = [], 0.0
            for i, seg in enumerate(pieces):
                spath = f"{apath}[{i}]."
                if not isinstance(seg, dict):
                    self.fail(f"{apath}[{i}]", "a segment table {kind, until, to}", seg)
                kind = self.string(seg, "kind", spath, choices=SEGMENT_KINDS)
                allowed = {"hold": ("kind", "until"), "linear": ("kind", "until", "to"),
                           "quintic": ("kind", "until", "to"),
                           "sine": ("kind", "until", "amplitude", "frequency")}[kind]
                self.keys(seg, allowed, spath)
                until = self.number(seg, "until", spath)
                if until <= t_prev or until - t_prev < dt * (1.0 - 1e-9):
                    self.fail(f"{spath}until", f"a time >= {t_prev + dt:g} (segments are consecutive and "
                                               f"last at least dt = {dt:g} s)", until)
                if until > duration + 1e-12:
                    self.fail(f"{spath}until", f"a time <= duration ({duration})", until)
                to = self.number(seg, "to", spath) if "to" in allowed else 0.0
                amp = self.number(seg, "amplitude", spath) if kind == "sine" else 0.0
                freq = self.number(seg, "frequency", spath, positive=True) if kind == "sine" else 0.0
                parsed.append((kind, until, to, amp, freq))
                t_prev = until
            out.append(Trajectory.from_pieces(parsed))
        return tuple(out)  # type: ignore[return-value]
