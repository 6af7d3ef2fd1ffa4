"""Run the ``wbc`` command line from a git clone with this interpreter, without installing it:
``python tests/clone_run.py CLONE ARGS...``.

The current environment may have ``wbc`` installed in editable mode from another checkout; its
import hook is removed so that ``wbc`` and ``wbc.models``, ``wbc.controllers``, ``wbc.scenarios``
(the package-dir mappings of pyproject.toml) all come from CLONE, and the run fails if any does
not. Entry points (controller plugins) are read from the installed metadata; they name modules
by import path, so they resolve to CLONE too.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path


MAPPED = {"wbc.models": "models", "wbc.controllers": "controllers", "wbc.scenarios": "scenarios"}


def use_clone(clone: Path) -> None:
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in getattr(f, "__module__", "")
                        and "editable" not in repr(f)]
    for name in [m for m in sys.modules if m.split(".")[0] == "wbc"]:
        del sys.modules[name]
    sys.path.insert(0, str(clone))
    import wbc

    modules = [wbc]
    for name, folder in MAPPED.items():
        spec = importlib.util.spec_from_file_location(name, clone / folder / "__init__.py",
                                                      submodule_search_locations=[str(clone / folder)])
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        setattr(wbc, name.split(".")[1], module)
        modules.append(module)

    for mod in modules:
        where = Path(mod.__file__).resolve()
        if clone.resolve() not in where.parents:
            raise SystemExit(f"{mod.__name__} imported from {where}, not from the clone {clone}")


if __name__ == "__main__":
    clone = Path(sys.argv[1]).resolve()
    os.chdir(clone)
    use_clone(clone)
    from wbc.cli import main

    sys.argv = ["wbc", *sys.argv[2:]]
    main()
