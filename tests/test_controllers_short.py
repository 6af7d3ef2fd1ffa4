"""A short closed-loop run of every shipped controller that loads here (both CI venvs: pin 4.x and
3.8.0; a plugin installed beside them is not this suite's business).

``hand-force-step`` cut to 1 s: welded feet, the wall force steps 0 → 2 N at 0.5 s. Every
controller must stand (status ok, CoM within 2 mm, feet in their welds) and every controller that
controls the hand force must bring it near 2 N by 1 s (pd-hold does not, by design).
"""

from __future__ import annotations

import pytest

from tests.conftest import shipped_loaded, short_variant
from wbc.sim.runner import run

LOADED = shipped_loaded()


@pytest.mark.parametrize("name", LOADED)
def test_short_run(name):
    r = run(short_variant("hand-force-step", 1.0), name)
    s = r.summary
    assert r.status == "ok", r.reason
    assert s["com_err_max"] < 2e-3
    assert s["foot_drift_max"] < 1e-4
    if name != "pd-hold":
        assert abs(s["right_hand.force_err_final"]) < 0.2, s["right_hand.force_err_final"]
