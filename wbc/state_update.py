"""Which state update a new :class:`wbc.model.Robot` uses: the environment variable
``WBC_STATE_UPDATE`` (read here, without importing Pinocchio, so the command line refuses a bad
value before anything runs)."""

from __future__ import annotations

import os

from wbc.errors import ConfigError

STATE_UPDATE_ENV = "WBC_STATE_UPDATE"
STATE_UPDATES = ("reference", "lean")     # the default first


def state_update_path() -> str:
    """``reference`` (default: the readable form, one call and one product per quantity) or
    ``lean`` (the copies planned once, one product for every J v: about 4 µs less per update,
    last bits different); both run the same Pinocchio algorithms and agree to 1e-12 relative per
    step (``tests/test_state_update_paths.py``). The lean path is not the default because a
    saturating closed loop amplifies its last bits (``docs/per-step-core.md``)."""
    value = os.environ.get(STATE_UPDATE_ENV, "").strip() or STATE_UPDATES[0]
    if value not in STATE_UPDATES:
        raise ConfigError("environment", STATE_UPDATE_ENV, f"one of {', '.join(STATE_UPDATES)}", value)
    return value
