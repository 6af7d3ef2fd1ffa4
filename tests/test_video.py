"""Videos of run folders (wbc.render.video), the live stepping of ``wbc view`` (wbc.render.viewer), their CLI."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from tests.conftest import scenario_variant
from wbc.errors import ConfigError, WbcError
from wbc.sim.runner import Run, run, write_results


def _gl_backend() -> str:
    from wbc.render.gl_backend import BACKENDS, INSTALL_HINT, probe_backend

    reasons = {b: probe_backend(b) for b in BACKENDS}
    working = [b for b, why in reasons.items() if not why]
    if not working:
        pytest.skip("no offscreen OpenGL back end works ("
                    + "; ".join(f"{b}: {why}" for b, why in reasons.items()) + f"); {INSTALL_HINT}")
    return working[0]


def _pushed_stand(duration: float = 1.0):
    """``stand`` shortened to ``duration`` with a lateral push on the base (so the robot moves)."""
    def mutate(raw):
        raw["duration"] = duration
        raw.setdefault("disturbances", {})["pushes"] = [
            {"start": 0.2, "duration": min(0.2, duration - 0.2), "force": [0.0, 4.0, 0.0]}]   # inside the run
    return scenario_variant("stand", mutate, source="stand-pushed")


@pytest.fixture(scope="module")
def stand_run_dir(tmp_path_factory):
    result = run(_pushed_stand(), "pd-hold")
    assert result.status == "ok"
    return write_results(result, tmp_path_factory.mktemp("results"))


@pytest.fixture(scope="module")
def stand_video(stand_run_dir):
    from wbc.render.video import render_run

    backend = _gl_backend()
    return render_run(stand_run_dir, backend=backend)


def _read_frames(path) -> list[np.ndarray]:
    import imageio.v2 as iio

    with iio.get_reader(path, format="FFMPEG") as reader:
        return [np.asarray(f) for f in reader]


def test_log_has_qpos_for_replay(stand_run_dir):
    log = pd.read_parquet(stand_run_dir / "log.parquet")
    cols = [c for c in log if c.startswith("qpos_")]
    assert len(cols) == 27                             # free joint (7) + 20 hinges
    q = log[cols].to_numpy()
    assert np.allclose(np.linalg.norm(q[:, 3:7], axis=1), 1.0)          # unit base quaternion
    assert (stand_run_dir / "scenario.json").exists()


def test_one_second_of_stand_gives_the_expected_frames(stand_video):
    frames = _read_frames(stand_video.video)
    assert stand_video.frames == 31                    # t = 0, 1/30, …, 1 s
    assert len(frames) == 31
    assert all(f.shape == (480, 640, 3) for f in frames)
    # frames differ, and not only in the time text: the pushed robot moves in the centre
    assert any(not np.array_equal(a, b) for a, b in itertools.pairwise(frames))
    centre = (slice(120, 360), slice(160, 480))
    moved = np.abs(frames[0][centre].astype(int) - frames[15][centre].astype(int)).max(axis=2) > 30
    assert moved.sum() > 200


def test_robot_is_visible_in_the_frame_centre(stand_video):
    frame = _read_frames(stand_video.video)[0].astype(int)
    sky = np.median(frame[2, 280:360], axis=0)          # top edge: background above the floor
    floor = np.median(frame[-2, 280:360], axis=0)      # bottom edge: the floor
    centre = frame[160:320, 213:427]
    robot = ((np.abs(centre - sky).max(axis=2) > 40) & (np.abs(centre - floor).max(axis=2) > 40))
    assert robot.mean() > 0.15, robot.mean()


def test_poster_is_a_frame_sized_png(stand_video):
    import imageio.v3 as iio

    poster = iio.imread(stand_video.poster)
    assert poster.shape == (480, 640, 3) and poster.std() > 10


def test_render_options_are_checked():
    from wbc.render.video import RenderOptions

    for bad in ({"width": 641}, {"height": 8}, {"fps": 0.0}, {"fps": float("nan")}, {"msaa": 3}):
        with pytest.raises(ConfigError):
            RenderOptions(**bad).validate()


def test_overlay_text_is_cut_at_the_frame_edges():
    """At the smallest allowed sizes the texts are wider than the frame: they are cut, the frame
    keeps its size and gets light text pixels (no broadcasting error)."""
    import numpy as np

    from wbc.render.video import Overlay

    for w, h in ((16, 16), (64, 48), (640, 480)):
        ov = Overlay(w, h, "paper-wipe | rns | fell at 1.234 s", "hand force on the spring wall: red, green",
                     "CoM yellow, support polygon blue")
        frame = np.zeros((h, w, 3), dtype=np.uint8)
        out = ov.draw(frame, 9.876)
        assert out.shape == (h, w, 3) and out.max() > 100       # text pixels (antialiased, light)


def test_log_without_qpos_is_one_line_error(stand_run_dir, tmp_path):
    import shutil

    from wbc.render.video import render_run

    _gl_backend()
    old = tmp_path / "stand" / "old"
    shutil.copytree(stand_run_dir, old)
    log = pd.read_parquet(old / "log.parquet")
    log.drop(columns=[c for c in log if c.startswith("qpos_")]).to_parquet(old / "log.parquet")
    with pytest.raises(WbcError, match="no qpos_0") as exc:
        render_run(old)
    assert "\n" not in str(exc.value)
    (old / "log.parquet").write_bytes(b"not parquet")
    with pytest.raises(WbcError, match="log.parquet: not a readable parquet file"):
        render_run(old)


@pytest.mark.slow
def test_cli_video_size_and_fps(stand_run_dir, tmp_path):
    _gl_backend()
    out = tmp_path / "v" / "stand.mp4"
    p = subprocess.run([sys.executable, "-m", "wbc.cli", "video", str(stand_run_dir), "--fps", "10", "--size",
                        "320x240", "--msaa", "0", "-o", str(out)], capture_output=True, text=True, timeout=300, check=False)
    assert p.returncode == 0, p.stderr
    frames = _read_frames(out)
    assert len(frames) == 11 and frames[0].shape == (240, 320, 3)
    assert out.with_suffix(".png").is_file()                      # the poster beside the video
    bad = subprocess.run([sys.executable, "-m", "wbc.cli", "video", str(stand_run_dir), "--size", "321x240"],
                         capture_output=True, text=True, timeout=300, check=False)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "even" in bad.stderr


def test_live_stepping_matches_the_recorded_run():
    """``wbc view`` steps the run with the engine of ``wbc run``: stepped one physics step at a
    time as the window does, it gives the same log bit for bit (timings aside) and the same status."""
    from wbc.render.viewer import LiveRun

    sc = _pushed_stand(0.3)
    recorded = run(sc, "rns")
    live = LiveRun(Run(sc, "rns"))
    qpos = []
    while True:
        if live.step_index % sc.control_every == 0:
            qpos.append(live.d.qpos.copy())
        if not live.step():
            break
    result = live.result()
    assert live.status == recorded.status == result.status == "ok"
    assert list(result.log.columns) == list(recorded.log.columns)
    cols = [c for c in recorded.log.columns if not c.startswith("time_")]
    np.testing.assert_array_equal(result.log[cols].to_numpy(), recorded.log[cols].to_numpy())
    np.testing.assert_array_equal(np.array(qpos), recorded.log[[f"qpos_{i}" for i in range(27)]].to_numpy())
    assert result.summary["com_err_max"] == recorded.summary["com_err_max"]


def test_view_without_display_is_one_line_error():
    from wbc.cli.main import cli
    from wbc.render.viewer import NO_DISPLAY

    result = CliRunner().invoke(cli, ["view", "stand", "-c", "pd-hold"], env={"DISPLAY": None, "WAYLAND_DISPLAY": None})
    assert result.exit_code != 0
    assert isinstance(result.exception, WbcError) and str(result.exception) == NO_DISPLAY
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    p = subprocess.run([sys.executable, "-m", "wbc.cli", "view", "stand", "-c", "pd-hold"], env=env,
                       capture_output=True, text=True, timeout=120, check=False)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [f"wbc: error: {NO_DISPLAY}"]
    assert "wbc video" in NO_DISPLAY


def test_view_loop_steps_and_draws_forces(monkeypatch):
    """The viewer loop with MuJoCo's window replaced by a stand-in (no display here): the run
    advances in step with the clock and the hand-force arrows and the support polygon (both soles:
    an 8-corner hull at most, 4 at least) are drawn into the user scene."""
    import mujoco
    import mujoco.viewer

    from wbc.render import viewer
    class FakeHandle:
        def __init__(self, m, d, **_):
            self.cam = mujoco.MjvCamera()
            self.user_scn = mujoco.MjvScene(m, maxgeom=50)
            self.syncs, self.max_arrows, self.polygon_edges = 0, 0, 0

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def is_running(self):          # "closed" once both arrows were seen (or after 3000 frames)
            return self.max_arrows < 2 and self.syncs < 3000

        def lock(self):
            import contextlib
            return contextlib.nullcontext()

        def sync(self):
            self.syncs += 1
            types = [self.user_scn.geoms[k].type for k in range(self.user_scn.ngeom)]
            self.max_arrows = max(self.max_arrows, types.count(mujoco.mjtGeom.mjGEOM_ARROW))
            self.polygon_edges = types.count(mujoco.mjtGeom.mjGEOM_CAPSULE)

    handles = []
    monkeypatch.setattr(mujoco.viewer, "launch_passive",
                        lambda m, d, **kw: handles.append(FakeHandle(m, d)) or handles[-1])

    def mutate(raw):          # paper-wipe, 0.3 s, the wall force rising to 1 N
        raw["duration"] = 0.3
        raw["tasks"]["hands"]["right_hand"]["force"] = {"x": [{"kind": "linear", "until": 0.3, "to": 1.0}]}
        raw["tasks"]["hands"]["right_hand"]["position"] = {}
        raw.pop("switch", None)
    sc = scenario_variant("paper-wipe", mutate)
    live = viewer.view(sc, "rns", speed=20.0, env={"DISPLAY": ":0"})
    (h,) = handles
    assert h.max_arrows == 2 and h.syncs > 1               # commanded + measured arrow of the wall hand
    assert 4 <= h.polygon_edges <= 8                        # the hull of both soles, on the floor
    assert live.t > 0.0 and h.cam.distance > 0


def test_decorated_model_keeps_ids_and_kinematics(stand_run_dir):
    """The sky/grid/see-through model is visual only: same bodies, geoms, sites and the same
    kinematics for the same qpos as the plant model."""
    import mujoco

    from wbc.model import Robot
    from wbc.sim.plant import Plant
    from wbc.render.replay import load_replay
    from wbc.render.overlay import support_polygon

    rp = load_replay(stand_run_dir)
    sc = rp.plant.scenario
    robot = Robot(sc.robot)
    plant_model = Plant(sc, robot, robot.configuration(sc.initial.joints)).model       # undecorated
    m = rp.plant.model
    assert (m.nbody, m.ngeom, m.nsite, m.nq) == (plant_model.nbody, plant_model.ngeom, plant_model.nsite, plant_model.nq)
    d, d0 = mujoco.MjData(m), mujoco.MjData(plant_model)
    d.qpos[:] = d0.qpos[:] = rp.qpos[-1]
    mujoco.mj_kinematics(m, d)
    mujoco.mj_kinematics(plant_model, d0)
    np.testing.assert_array_equal(d.site_xpos, d0.site_xpos)
    assert mujoco.mjtTexture.mjTEXTURE_SKYBOX in m.tex_type and plant_model.ntex == 0
    assert np.all(m.geom_rgba[m.geom_bodyid != 0, 3] < 1.0)              # the robot is see-through
    # support polygon: the hull of both soles (area >= the two soles), the standing CoM inside it
    mujoco.mj_comPos(m, d)
    poly = support_polygon(d, rp.plant.foot_sites, rp.soles, 0.0)
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    assert area >= sum(a * b for a, b in rp.soles) * (1 - 1e-9)
    com = d.subtree_com[rp.plant.base_body][:2]
    edges = np.roll(poly[:, :2], -1, axis=0) - poly[:, :2]
    cross = edges[:, 0] * (com[1] - poly[:, 1]) - edges[:, 1] * (com[0] - poly[:, 0])
    assert np.all(cross > 0) or np.all(cross < 0)


@pytest.mark.slow
def test_side_by_side_panels_are_the_single_run_frames(stand_run_dir, tmp_path):
    """Panel i of the side-by-side video at t is the frame of run i at t (same renderer, in sync)."""
    _gl_backend()
    out = tmp_path / "side.mp4"
    p = subprocess.run([sys.executable, "-m", "wbc.cli", "video", str(stand_run_dir), str(stand_run_dir),
                        "--fps", "10", "--size", "160x120", "--msaa", "0", "-o", str(out)],
                       capture_output=True, text=True, timeout=300, check=False)
    assert p.returncode == 0, p.stderr
    frames = _read_frames(out)
    assert frames[0].shape == (120, 320, 3)
    left, right = frames[-1][:, :160].astype(int), frames[-1][:, 160:].astype(int)
    assert np.abs(left - right).mean() < 2.0          # the same run twice: equal up to H.264 noise
