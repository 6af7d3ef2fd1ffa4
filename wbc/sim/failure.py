"""What ended a failed run: a joint-speed divergence that follows a loss of foot support is a fall.

A robot standing on the floor that is pushed over first tips over a sole edge, lifts or slides a
foot, and only then, flailing, trips the joint-speed check (``MAX_JOINT_SPEED``) before its base
reaches the 45° / height fall check. :func:`classify` reads the plant's log (never the
controller's) over the ``SUPPORT_WINDOW`` before the joint speeds left the physically plausible
range (the last step with every |q̇_j| < ``PLAUSIBLE_JOINT_SPEED``; never before the plant's
start-up, :data:`wbc.sim.metrics.STARTUP_WINDOW`, when the soles settle with their CoP on an edge
whatever the controller does), and reports ``fell`` with
the cause when, on floor contact (``feet.mode = "contact"``), in that window

* a sole carried less than :data:`wbc.tasks.contact_wrench.MIN_SOLE_LOAD` (lifted off; its CoP
  is undefined),
* a sole's CoP came within ``EDGE_MARGIN`` of its edge or beyond (tipping about the edge),
* a sole slid more than ``FOOT_SLIP`` from where it started, or
* the base sank by more than ``BASE_SAG`` of its initial height.

Otherwise (welded feet, or the speeds diverged with the feet flat and still) the run stays
``diverged``: a numerical divergence.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from wbc.sim.metrics import STARTUP_WINDOW
from wbc.tasks.base import AXES

PLAUSIBLE_JOINT_SPEED = 20.0   # [rad/s] faster only while flailing or diverging (measured: 20 -> 100 rad/s in ~12 ms)
SUPPORT_WINDOW = 0.1           # [s] before the speeds left the plausible range
EDGE_MARGIN = 1e-3             # [m] CoP this close to a sole edge (or outside): the foot tips
FOOT_SLIP = 5e-3               # [m] a sole this far from its start has slid or lifted
BASE_SAG = 0.10                # [-] base height loss, as a fraction of its initial height


def classify(status: str, reason: str, log: pd.DataFrame, scenario, robot) -> tuple[str, str]:
    """(status, reason) of a run: a joint-speed ``diverged`` that follows a loss of foot
    support becomes ``fell`` with the cause; everything else is returned unchanged."""
    if (status != "diverged" or not reason.startswith("joint speed") or scenario.feet.mode != "contact"
            or log.empty):
        return status, reason
    t = log["t"].to_numpy()
    speed = np.max(np.abs(log[[f"dq.{j}" for j in robot.joint_names]].to_numpy()), axis=1)
    plausible = np.nonzero(speed < PLAUSIBLE_JOINT_SPEED)[0]
    if len(plausible) == 0:
        return status, reason
    t_last = t[plausible[-1]]
    window = (t >= max(STARTUP_WINDOW, t_last - SUPPORT_WINDOW)) & (t <= t_last + 1e-12)
    if not window.any():
        return status, reason
    causes = support_lost(log[window], robot, float(log["base_z"].iloc[0]))
    if not causes:
        return status, reason
    return "fell", f"lost foot support ({'; '.join(causes)}), then {reason}"


def support_lost(log: pd.DataFrame, robot, base_z0: float) -> list[str]:
    """The signs of lost support in ``log`` (rows of the plant's log; ``base_z0`` the initial
    base height [m]), one phrase each."""
    t = log["t"].to_numpy()
    causes = []
    for foot in robot.foot_names:
        margin = log[f"{foot}.cop_margin"].to_numpy()
        lifted = ~np.isfinite(margin)
        if lifted.any():
            causes.append(f"{foot} unloaded at {t[np.argmax(lifted)]:.3f} s")
        elif np.min(margin) < EDGE_MARGIN:
            i = int(np.argmax(margin < EDGE_MARGIN))
            causes.append(f"{foot} CoP {_edge(margin[i])} at {t[i]:.3f} s")
        slip = np.linalg.norm(log[[f"{foot}.drift_{a}" for a in AXES]].to_numpy(), axis=1)
        if np.max(slip) > FOOT_SLIP:
            causes.append(f"{foot} moved {np.max(slip) * 1e3:.0f} mm")
    z = np.min(log["base_z"].to_numpy())
    return causes + ([f"base sank {100 * (1 - z / base_z0):.0f} %"]
                     if base_z0 > 0 and z < (1 - BASE_SAG) * base_z0 else [])


def _edge(margin: float) -> str:
    mm = margin * 1e3
    if abs(mm) < 0.05:
        return "on its sole edge"
    return f"{abs(mm):.1f} mm {'inside' if mm > 0 else 'outside'} its sole edge"
