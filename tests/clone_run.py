"""Run the ``wbc`` command line from a git clone with this interpreter, without installing it:
``python tests/clone_run.py CLONE ARGS...``.

The current environment may have ``wbc`` installed in editable mode from another checkout; its
import hook is removed so that ``wbc``, ``controllers``, ``scenarios`` and ``wbc.models``
(the package-dir mapping of pyproject.toml) all come from CLONE, and the run fails if any does
not. Entry points (controller plugins) are read from the installed metadata; they name modules
by import path, so they resolve to CLONE too.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path


def use_clone(clone: Path) -> None:
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in getattr(f, "__module__", "")
                        and "editable" not in repr(f)]
    for name in [m for m in sys.modules if m.split(".")[0] in ("wbc", "controllers", "scenarios")]:
        del sys.modules[name]
    sys.path.insert(0, str(clone))
    import wbc

    spec = importlib.util.spec_from_file_location("wbc.models", clone / "models" / "__init__.py",
                                                  submodule_search_locations=[str(clone / "models")])
    module = importlib.util.module_from_spec(spec)
    sys.modules["wbc.models"] = module
    spec.loader.exec_module(module)
    wbc.models = module
    import controllers
    import scenarios

    for mod in (wbc, controllers, scenarios, module):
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
