"""Which source code decides a run's numbers, and its hash (part of the benchmark's cache key).

A run depends on the harness (every module of the ``wbc`` package but the shipped controllers,
scenarios and models: plant, runner, tasks, metrics) and on the controller: its class and every
base class, the modules that define them, and — transitively — every project module those
import, at module level or inside a function. Imports are read from the source with :mod:`ast`
(nothing is executed), so an edit of ``wbc.controllers.rns`` changes the key of ``rns-ns``, which
builds on it, and not the key of ``qp``. The robot description enters the key through the
scenario hash (:mod:`wbc.scenario` hashes the resolved robot files).
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import inspect
import threading
from pathlib import Path

import wbc

PROJECT_PACKAGES = ("wbc",)
# Installed inside ``wbc`` (package-dir mappings) but not part of the harness: a controller's
# own modules enter its key through controller_modules, data files through the scenario hash.
NOT_HARNESS = ("controllers", "scenarios", "models")


def _module_file(name: str) -> Path | None:
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return None
    return Path(spec.origin)


def _imported_names(path: Path, module: str) -> frozenset[str]:
    """Absolute names of the modules ``path`` (module ``module``) imports, and of ``pkg.name``
    for every ``from pkg import name`` (a submodule or not: the caller keeps what exists).
    Parsed once per file version (path, size, mtime)."""
    try:
        st = path.stat()
    except OSError:
        return frozenset()
    return _parsed_imports(str(path), module, st.st_size, st.st_mtime_ns)


_PARSE_LOCK = threading.Lock()


def _parse(source: bytes, filename: str) -> ast.Module:
    """``ast.parse``, safe beside other threads. CPython 3.11 keeps the AST converter's
    recursion counter per interpreter, not per thread: a parse that overlaps another thread's
    (e.g. a Dask worker's event loop reading its configuration with ``ast.literal_eval`` while
    a run starts) can fail with ``SystemError: AST constructor recursion depth mismatch``.
    Our own parses are serialised by a lock; an overlap with a foreign thread is retried (the
    counter is reset at each parse, so a retry is exact)."""
    for attempt in range(8):
        try:
            with _PARSE_LOCK:
                return ast.parse(source, filename=filename)
        except SystemError as exc:
            if "recursion depth mismatch" not in str(exc) or attempt == 7:
                raise
    raise AssertionError("unreachable")


@functools.lru_cache(maxsize=1024)
def _parsed_imports(path: str, module: str, size: int, mtime_ns: int) -> frozenset[str]:
    try:
        tree = _parse(Path(path).read_bytes(), path)
    except (OSError, SyntaxError, ValueError):
        return frozenset()
    package = module if Path(path).name == "__init__.py" else module.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[:len(parts) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            else:
                base = node.module or ""
            names.add(base)
            names.update(f"{base}.{alias.name}" for alias in node.names)
    return frozenset(names)


def controller_modules(controller) -> dict[str, Path]:
    """Module name → source file of the controller's class hierarchy and of every project module
    they import, transitively (project = ``wbc`` and the packages the controller's classes
    live in)."""
    start = [cls.__module__ for cls in type(controller).__mro__ if cls.__module__ != "builtins"]
    roots = set(PROJECT_PACKAGES) | {name.split(".")[0] for name in start}
    found: dict[str, Path] = {}
    todo = list(start)
    while todo:
        name = todo.pop()
        if name in found or name.split(".")[0] not in roots:
            continue
        path = _module_file(name)
        if path is None:
            continue
        found[name] = path
        todo.extend(_parents(name))           # importing a.b.c runs a/__init__ and a/b/__init__
        todo.extend(_imported_names(path, name))
    return dict(sorted(found.items()))


def _parents(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def code_hash(controller) -> str:
    """16 hex digits of SHA-256 over the ``wbc`` package's sources and
    :func:`controller_modules` (names and bytes)."""
    h = hashlib.sha256(_wbc_source_digest())
    modules = controller_modules(controller)
    if not modules:                           # a class without a source file (defined at run time)
        h.update(repr(type(controller)).encode())
        try:
            h.update(inspect.getsource(type(controller)).encode())
        except (OSError, TypeError):
            pass
    for name, path in modules.items():
        h.update(name.encode())
        h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()[:16]


def harness_files(root: Path) -> list[Path]:
    """The ``*.py`` files below the ``wbc`` package folder ``root`` that make the harness: all but
    :data:`NOT_HARNESS` (which a wheel installs there, an editable install elsewhere)."""
    return sorted(path for path in root.rglob("*.py")
                  if path.relative_to(root).parts[0] not in NOT_HARNESS)


@functools.cache
def _wbc_source_digest() -> bytes:
    h = hashlib.sha256()
    root = Path(wbc.__file__).parent
    for path in harness_files(root):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.digest()
