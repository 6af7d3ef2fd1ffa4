"""The code hash of a run's cache key: a controller's class hierarchy and the project modules it
imports (transitively, lazy imports included), plus the whole harness."""

from __future__ import annotations

import importlib
import sys
import textwrap

import pytest

from wbc import controller as registry
from wbc.results.code_identity import code_hash, controller_modules, harness_files
from wbc.sweep import benchmark

PARENT = """
from wbc.controller import Command
from {pkg} import helpers

GAIN = {gain}


class Parent:
    name, version = "parent", "1"

    def reset(self, context, tasks, config):
        self.nj = context.robot.nj

    def compute(self, state, t):
        from {pkg} import lazy        # imported inside a function: still part of the code
        return Command(tau=lazy.zeros(self.nj) * GAIN)
"""
CHILD = """
from {pkg}.parent import Parent


class Child(Parent):
    name = "child"
"""


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """A package ``codeid_pkg`` outside the project: parent.py, child.py (subclass), helpers.py
    (imported at module level), lazy.py (imported in a function), unrelated.py (not imported)."""
    pkg = "codeid_pkg"
    root = tmp_path / pkg
    root.mkdir()
    (root / "__init__.py").write_text("")
    (root / "parent.py").write_text(PARENT.format(pkg=pkg, gain=1.0))
    (root / "child.py").write_text(CHILD.format(pkg=pkg))
    (root / "helpers.py").write_text("X = 1\n")
    (root / "lazy.py").write_text("import numpy as np\n\n\ndef zeros(n):\n    return np.zeros(n)\n")
    (root / "unrelated.py").write_text("Y = 2\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    child = importlib.import_module(f"{pkg}.child")
    yield root, child.Child()
    for name in [m for m in sys.modules if m == pkg or m.startswith(pkg + ".")]:
        del sys.modules[name]


def test_the_hierarchy_and_its_imports_are_covered(plugin):
    root, child = plugin
    mods = controller_modules(child)
    assert {"codeid_pkg.child", "codeid_pkg.parent", "codeid_pkg.helpers", "codeid_pkg.lazy",
            "wbc.controller"} <= set(mods)
    assert "codeid_pkg.unrelated" not in mods
    assert mods["codeid_pkg.parent"] == root / "parent.py"


@pytest.mark.parametrize("edited, changes", [
    ("parent.py", True), ("helpers.py", True), ("lazy.py", True), ("unrelated.py", False)])
def test_editing_a_parent_or_an_import_changes_the_child_key(plugin, edited, changes):
    root, child = plugin
    before = code_hash(child)
    path = root / edited
    path.write_text(path.read_text() + "\nEDITED = True\n")
    assert (code_hash(child) != before) is changes


def test_shipped_rns_ns_depends_on_rns():
    """rns-ns builds on rns: an edit of controllers/rns.py must invalidate cached rns-ns runs."""
    mods = controller_modules(registry.create("rns-ns"))
    assert {"wbc.controllers.rns", "wbc.controllers.rns_ns"} <= set(mods)
    qp = controller_modules(registry.create("qp"))
    assert {"wbc.controllers.qp.problem", "wbc.controllers.qp.solvers", "wbc.controllers.qp.layout"} <= set(qp)
    assert "wbc.controllers.rns" not in qp


def test_the_harness_digest_leaves_out_the_shipped_controllers(tmp_path):
    """A wheel installs controllers/, scenarios/ and models/ inside the wbc folder: an edit of
    one controller there must not change every other controller's key."""
    for rel in ("__init__.py", "sim/plant.py", "controllers/rns.py", "controllers/qp/problem.py",
                "scenarios/__init__.py", "models/__init__.py"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("")
    assert [p.relative_to(tmp_path).as_posix() for p in harness_files(tmp_path)] == [
        "__init__.py", "sim/plant.py"]


def test_a_parent_edit_reruns_the_child_in_the_benchmark(plugin, tmp_path):
    """The benchmark's resume key (benchmark.plan) sees the parent's edit."""
    root, child = plugin
    registry.register("child", type(child))
    try:
        sc = tmp_path / "short.toml"
        sc.write_text(textwrap.dedent("""
            name = "codeid-stand"
            robot = "hoap2"
            duration = 0.01
            dt = 0.001
        """))
        pairs = [benchmark.Pair(str(sc), "child")]
        results = tmp_path / "runs"
        df = benchmark.run_suite(pairs, results, jobs=1)
        assert list(df["status"]) == ["ok"], df["reason"].tolist()
        assert benchmark.plan(pairs, results)[0] == []                 # current: nothing to run
        (root / "parent.py").write_text(PARENT.format(pkg="codeid_pkg", gain=2.0))
        assert benchmark.plan(pairs, results)[0] == pairs              # the parent changed
    finally:
        registry.unregister("child")


def test_an_ast_parse_overlapping_a_foreign_thread_is_retried(tmp_path, monkeypatch):
    """CPython 3.11's AST converter shares its recursion counter between threads: a parse that
    overlaps another thread's raises ``SystemError`` once. The import scan retries it and still
    finds every import; any other SystemError is not swallowed."""
    import ast

    from wbc.results import code_identity

    src = tmp_path / "mod_retry.py"
    src.write_text("import json\nfrom os import path\n")
    real, failures = ast.parse, []

    def flaky(*args, **kwargs):
        if len(failures) < 2:
            failures.append(1)
            raise SystemError("AST constructor recursion depth mismatch (before=66, after=65)")
        return real(*args, **kwargs)

    monkeypatch.setattr(code_identity.ast, "parse", flaky)
    names = code_identity._imported_names(src, "mod_retry")
    assert len(failures) == 2 and {"json", "os", "os.path"} <= names

    def broken(*args, **kwargs):
        raise SystemError("something else")

    monkeypatch.setattr(code_identity.ast, "parse", broken)
    src.write_text("import sys\n")
    with pytest.raises(SystemError, match="something else"):
        code_identity._imported_names(src, "mod_retry")
