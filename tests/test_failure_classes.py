"""A failed run says what happened: a push that tips the robot over is ``fell`` (with the lost
support named), a numerically exploding controller stays ``diverged``."""

from __future__ import annotations

import pytest

from wbc.scenario import overrides
from wbc.sim.runner import run

PUSH = {"duration": 1.0, "disturbances.pushes.0.start": 0.5, "disturbances.pushes.0.force.0": 28.0,
        "disturbances.pushes.0.duration": 0.2}


@pytest.mark.parametrize("controller", ["qp", "rns", "rns-ns"])
def test_a_push_that_tips_the_robot_over_is_a_fall_with_its_cause(controller):
    # measured: the soles tip over their edge or lift 20-90 ms before a joint passes 100 rad/s
    # (t_end 0.606 s for qp, 0.693 s for rns, 0.565 s for rns-ns, whose joints pass 10 rad/s before
    # its soles lift: hence the 20 rad/s bound), long before the base reaches 45 degrees
    r = run(overrides.load("push-recovery", PUSH), controller)
    assert r.status == "fell" and r.summary["status"] == "fell", r.reason
    assert 0.5 < r.t_end < 0.8
    assert r.reason.startswith("lost foot support (") and r.reason.endswith("then joint speed above 100.0 rad/s")
    assert any(f"{foot} " in r.reason for foot in ("left_foot", "right_foot")), r.reason


def test_a_numerical_divergence_on_the_floor_stays_diverged():
    # stand on the floor with absurd joint gains: the joints explode at once, feet flat and loaded
    sc = overrides.load("stand", {"duration": 0.1, "feet.mode": "contact", "controllers.pd-hold.kp": 1e7})
    r = run(sc, "pd-hold")
    assert r.status == "diverged" and r.reason == "joint speed above 100.0 rad/s" and r.t_end < 0.05
