"""The layers of docs/architecture.md hold: each package of ``wbc`` (and the shipped
controllers) imports only the packages it may, at module level or inside a function, and no
two project modules import each other in a circle. Imports are read from the source (ast)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASE = {"errors", "linalg", "textfile", "interrupts", "time_limit", "state_update", "__init__"}
ALLOWED = {                        # docs/architecture.md, "may import"
    "model": set(), "tasks": set(), "gait": set(), "results": {"model"},
    "controller": {"model", "tasks", "results"}, "controllers": {"controller", "model", "tasks"},
    "scenario": {"controller", "model", "tasks", "results", "gait"},
    "report": {"scenario", "tasks", "results"},
    "sim": {"scenario", "controller", "model", "tasks", "results", "report", "gait"},
    "render": {"sim", "scenario", "model", "results"},
    "sweep": {"sim", "scenario", "controller", "results", "report"},
    "errors": set(), "linalg": set(), "interrupts": set(), "time_limit": set(), "state_update": {"errors"}, "__init__": set(),
}


def _modules() -> dict[str, Path]:
    """Module name → file of every project module (controllers/ is installed as wbc.controllers)."""
    out = {}
    for folder, package in (("wbc", "wbc"), ("controllers", "wbc.controllers")):
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = path.relative_to(ROOT / folder).with_suffix("").parts
            name = ".".join((package, *parts)).removesuffix(".__init__")
            out[name] = path
    return out


def _imports(path: Path, name: str) -> set[str]:
    """Project modules ``path`` imports (``from a import b`` counts a.b when it is a module)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1] + [base]).strip(".")
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)
    return {m for m in found if m == "wbc" or m.startswith("wbc.")}


def _layer(module: str) -> str:
    parts = module.split(".")
    return "__init__" if len(parts) == 1 else parts[1]


def test_every_package_imports_only_its_layers():
    mods = _modules()
    wrong = []
    for name, path in mods.items():
        own = _layer(name)
        if own == "cli":
            continue
        for target in _imports(path, name):
            other = _layer(target)
            if other != own and other not in BASE and other not in ALLOWED[own]:
                wrong.append(f"{path.relative_to(ROOT)}: imports {target} ({own} -> {other})")
    assert not wrong, "\n".join(wrong)


def test_no_import_circles():
    mods = _modules()
    # a module's own packages run before it whatever it imports: no edge to them
    graph = {name: {t for t in _imports(path, name) if t in mods and not (name + ".").startswith(t + ".")}
             for name, path in mods.items()}
    state: dict[str, int] = {}
    circles = []

    def visit(node, stack):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                circles.append(" -> ".join(stack[stack.index(nxt):] + [nxt]))
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2
    for name in sorted(graph):
        if name not in state:
            visit(name, [])
    assert not circles, "\n".join(circles)
