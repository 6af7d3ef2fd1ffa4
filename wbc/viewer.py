"""``wbc view SCENARIO -c NAME``: MuJoCo's interactive viewer (passive mode), controller stepped live.

:class:`LiveRun` advances a :class:`wbc.runner.Run` one physics step at a time in the order of
:meth:`wbc.runner.Run.execute` (measure → model update → tasks → controller every
``control_every`` steps, torques held in between, the same failure checks), so what the window
shows is the run ``wbc run`` would record (tests/test_video.py compares the two). The window
shows the fixed camera of ``wbc video`` (the mouse moves it) and the commanded (red) and
measured (green) hand forces as arrows.
"""

from __future__ import annotations

import os
import time

import numpy as np

from wbc.controller import check_command
from wbc.errors import WbcError

NO_DISPLAY = ("no display: DISPLAY and WAYLAND_DISPLAY are unset, and `wbc view` needs a window; "
              "render the run offscreen instead: wbc run SCENARIO -c NAME --video (or wbc video RUN_DIR)")


def has_display(env=None) -> bool:
    env = os.environ if env is None else env
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


class LiveRun:
    """One physics step per :meth:`step`; ``status`` leaves "running" when the run ends or fails."""

    def __init__(self, run):
        import mujoco

        from wbc.runner import MAX_BASE_DROP, MAX_JOINT_SPEED, MIN_BASE_UPRIGHT

        self.run, self.sc = run, run.scenario
        self.m, self.d = run.plant.model, run.plant.data
        self._mujoco = mujoco
        self._limits = (MAX_JOINT_SPEED, MAX_BASE_DROP, MIN_BASE_UPRIGHT)
        self.base_z0 = float(self.d.xpos[run.plant.base_body][2])
        self.step_index = 0
        self.tau = np.zeros(run.robot.nj)
        self.f_true = np.zeros((len(run.robot.hand_names), 3))
        self.status, self.reason = "running", ""

    @property
    def t(self) -> float:
        return self.step_index * self.sc.dt

    def _control(self, t: float) -> None:
        from wbc.runner import failure_reason

        run = self.run
        q, v = run.measured_state()
        state = run.robot.update(q, v, t)
        self.f_true, f_meas = run.measured_forces()
        try:
            run.tasks.set_measured_forces(f_meas)
            run.tasks.update(t, state)
            self.tau, _ = check_command(run.controller.compute(state, t), run.robot.nj)
        except Exception as exc:  # noqa: BLE001 - a failing controller ends the run, as in execute()
            self.status, self.reason = "controller_error", failure_reason(exc)
            return
        d, plant = self.d, run.plant
        max_speed, max_drop, min_upright = self._limits
        base = plant.base_body
        if not (np.all(np.isfinite(self.tau)) and np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            self.status, self.reason = "diverged", "non-finite state or torque"
        elif np.max(np.abs(d.qvel[plant.bridge.mj_jv])) > max_speed:
            self.status, self.reason = "diverged", f"joint speed above {max_speed} rad/s"
        elif self.base_z0 - d.xpos[base][2] > max_drop * self.base_z0 or d.xmat[base][8] < min_upright:
            self.status, self.reason = "fell", "base dropped or tilted beyond 45 deg"

    def step(self) -> bool:
        """Advance one physics step (controlling first on control steps). False once ended."""
        if self.status != "running":
            return False
        step, sc = self.step_index, self.sc
        t = step * sc.dt
        if step % sc.control_every == 0:
            self._control(t)
            if self.status != "running":
                return False
        if step == sc.n_steps:
            self.status = "ok"
            return False
        self.run.plant.step(self.tau, t)
        self.step_index += 1
        if self.d.warning[self._mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            self.status, self.reason = "diverged", "MuJoCo reported a bad qacc"
            return False
        return True

    def hand_forces(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """(hand point, commanded force, measured force) on the environment [m, N] per hand."""
        plant, tasks = self.run.plant, self.run.tasks
        return [(self.d.site_xpos[plant.hand_sites[i]].copy(), np.asarray(h.force_des, dtype=float),
                 self.f_true[i]) for i, h in enumerate(tasks.of_kind("hand"))]


def view(scenario, controller: str, speed: float = 1.0, env=None) -> LiveRun:
    """Open the passive viewer and step ``controller`` on ``scenario`` at ``speed`` × real time
    until the window is closed; returns the :class:`LiveRun` (where the run got to)."""
    if not has_display(env):
        raise WbcError(NO_DISPLAY)
    if not (speed > 0 and np.isfinite(speed)):
        raise WbcError(f"speed: expected a positive number of simulated seconds per second, got {speed!r}")
    import mujoco
    import mujoco.viewer

    from wbc.runner import Run
    from wbc.scenario import Scenario, load_scenario
    from wbc.scene import add_hand_forces, arrow_style, frame_camera

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    live = LiveRun(Run(sc, controller))
    m, d, plant = live.m, live.d, live.run.plant
    cam = frame_camera(m, d, plant.wall_normal, d.site_xpos[plant.hand_sites[plant.wall_hand]], d.xpos[plant.base_body])
    arrows = arrow_style(m, d)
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
            v.sync()
            if live.t >= target or live.status != "running":
                time.sleep(1 / 120)
    return live
