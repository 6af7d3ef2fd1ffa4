"""``wbc view SCENARIO -c NAME``: MuJoCo's interactive viewer (passive mode), controller stepped live.

:class:`LiveRun` is the step engine of ``wbc run`` (:class:`wbc.sim.engine.StepEngine`: measure →
model update → tasks → controller every ``control_every`` steps, torques held in between, the
same recording and failure checks), advanced as the wall clock allows, so what the window shows
is the run ``wbc run`` records (tests/test_video.py compares the two logs). The window
shows the fixed camera of ``wbc video`` (the mouse moves it), the commanded (red) and
measured (green) hand forces as arrows, the support polygon of the active soles and the swing
references of a scenario whose contacts change (:class:`wbc.render.overlay.ContactMarks`).
"""

from __future__ import annotations

import os
import time

import numpy as np

from wbc.sim.engine import StepEngine
from wbc.errors import WbcError

NO_DISPLAY = ("no display: DISPLAY and WAYLAND_DISPLAY are unset, and `wbc view` needs a window; "
              "render the run offscreen instead: wbc run SCENARIO -c NAME --video (or wbc video RUN_DIR)")


def has_display(env=None) -> bool:
    env = os.environ if env is None else env
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


class LiveRun(StepEngine):
    """The engine of ``wbc run`` (:class:`wbc.sim.engine.StepEngine`), stepped by the window's clock:
    one physics step per :meth:`step`; ``status`` leaves "running" when the run ends or fails.
    It records as ``wbc run`` does, so :meth:`result` is the result that run would give."""

    def result(self):
        """The :class:`wbc.sim.runner.RunResult` of the steps taken so far (once the run has ended)."""
        return self.run.result(self)


def view(scenario, controller: str, speed: float = 1.0, env=None) -> LiveRun:
    """Open the passive viewer and step ``controller`` on ``scenario`` at ``speed`` × real time
    until the window is closed; returns the :class:`LiveRun` (where the run got to)."""
    if not has_display(env):
        raise WbcError(NO_DISPLAY)
    if not (speed > 0 and np.isfinite(speed)):
        raise WbcError(f"speed: expected a positive number of simulated seconds per second, got {speed!r}")
    import mujoco
    import mujoco.viewer

    from wbc.sim.runner import Run
    from wbc.scenario.load import load_scenario
    from wbc.scenario.spec import Scenario
    from wbc.render.scene import add_hand_forces, arrow_style, frame_camera

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    live = LiveRun(Run(sc, controller))
    m, d, plant = live.m, live.d, live.run.plant
    cam = frame_camera(m, d, plant.wall_normal, d.site_xpos[plant.hand_sites[plant.wall_hand]], d.xpos[plant.base_body])
    arrows = arrow_style(m, d)
    from wbc.render.overlay import ContactMarks, add_segment, support_polygon, SUPPORT_RGBA

    feet = sc.robot.feet
    contacts = ContactMarks(sc, [f.name for f in feet], d, plant.foot_sites)
    soles = tuple(f.sole for f in feet)
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    floor_z = float(m.geom_pos[floor][2]) + 1e-3 if floor >= 0 else 0.0
    try:
        handle = mujoco.viewer.launch_passive(m, d, show_left_ui=False, show_right_ui=False)
    except Exception as exc:  # noqa: BLE001 - no GLFW window: one line, not a traceback
        raise WbcError(f"cannot open the MuJoCo viewer ({type(exc).__name__}: {exc}); "
                       "render offscreen instead: wbc video RUN_DIR") from None
    reported = False
    with handle as v:
        v.cam.lookat[:], v.cam.distance = cam.lookat, cam.distance
        v.cam.azimuth, v.cam.elevation = cam.azimuth, cam.elevation
        wall0, sim0 = time.perf_counter(), live.t
        while v.is_running():
            target = sim0 + speed * (time.perf_counter() - wall0)
            deadline = time.perf_counter() + 1 / 60           # keep the window responsive
            while live.t < target and time.perf_counter() < deadline and live.step():
                pass
            if live.status != "running" and not reported:
                print(f"{sc.name}/{controller}: {live.status} at t = {live.t:.3f} s"
                      + (f" ({live.reason})" if live.reason else "") + "; close the window to quit")
                reported = True
            with v.lock():
                v.user_scn.ngeom = 0
                for pos, f_des, f in live.hand_forces():
                    add_hand_forces(v.user_scn, pos, f_des, f, arrows)
                polygon = support_polygon(d, plant.foot_sites, soles, floor_z, contacts.active(live.t))
                for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
                    add_segment(v.user_scn, a, b, 0.003, SUPPORT_RGBA)
                contacts.add(v.user_scn, live.t)
            v.sync()
            if live.t >= target or live.status != "running":
                time.sleep(1 / 120)
    return live
