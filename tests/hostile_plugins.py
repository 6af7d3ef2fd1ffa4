"""Controllers that misbehave on purpose, as one module a test can register in-process or install
as a temporary entry-point package (``install``) for pool workers and subprocesses.

Each is pd-hold until its first control step after ``AT`` [s], then: ``exit-*`` raise a
``BaseException`` (SystemExit(0), KeyboardInterrupt, GeneratorExit, a custom subclass), ``hang``
sleeps forever, ``hang-stubborn`` too but swallows the first interruption (as a careless
``except BaseException`` would), ``hang-reset`` never returns from ``reset``; ``exit-reset``
raises SystemExit in reset.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from wbc.controllers.pd_hold import PDHoldController

AT = 0.005      # [s] simulated time of the misbehaviour


class PluginQuit(BaseException):
    """A custom BaseException subclass, as a plugin might define."""


RAISES = {"exit-systemexit": lambda: SystemExit(0), "exit-keyboard": KeyboardInterrupt,
          "exit-generator": GeneratorExit, "exit-custom": lambda: PluginQuit("plugin gave up")}


class Hostile(PDHoldController):
    version = "1"

    def __init__(self, name: str):
        self.name = name

    def reset(self, context, tasks, config):
        if self.name == "exit-reset":
            raise SystemExit(3)
        if self.name == "hang-reset":
            _sleep_forever()
        super().reset(context, tasks, config)

    def compute(self, state, t):
        if t >= AT:
            if self.name in RAISES:
                raise RAISES[self.name]()
            if self.name == "hang":
                while True:
                    time.sleep(3600)
            if self.name == "hang-stubborn":
                _sleep_forever()
        return super().compute(state, t)


def _sleep_forever() -> None:
    try:
        while True:
            time.sleep(3600)
    except BaseException:  # noqa: BLE001 - swallows the first interruption, on purpose
        pass
    while True:
        time.sleep(3600)


NAMES = (*RAISES, "exit-reset", "hang", "hang-stubborn", "hang-reset")


def factory(name: str):
    return lambda: Hostile(name)


for _name in NAMES:                     # entry points name module attributes
    setattr(sys.modules[__name__], _name.replace("-", "_"), factory(_name))


def install(root: Path) -> Path:
    """A package directory holding this module as ``hostile_plugins_ep`` with every controller
    as a ``wbc.controllers`` entry point; put it on PYTHONPATH."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "hostile_plugins_ep.py").write_text(Path(__file__).read_text())
    info = root / "hostile_plugins_ep-0.1.dist-info"
    info.mkdir(exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: hostile-plugins-ep\nVersion: 0.1\n")
    entries = "".join(f"{n} = hostile_plugins_ep:{n.replace('-', '_')}\n" for n in NAMES)
    (info / "entry_points.txt").write_text(f"[wbc.controllers]\n{entries}")
    return root
