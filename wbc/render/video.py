"""Videos of run folders: the logged run replayed offscreen with ``mujoco.Renderer``.

``render_run(run_dir)`` writes ``run_dir/video.mp4`` (H.264, yuv420p, through the ffmpeg binary
of the pip package ``imageio-ffmpeg``) and ``run_dir/poster.png``.

Replay, not re-simulation: the log holds the plant's MuJoCo ``qpos`` at every control step
(``qpos_<i>`` columns, :mod:`wbc.sim.recorder`); the world is rebuilt from the run's
``scenario.json`` (or its source file / shipped scenario, if its hash matches the run's).
Frame k shows the last logged row at or before t_k = k / fps, k = 0 … floor(t_end · fps), so a
run of T seconds gives floor(T · fps) + 1 frames, the first at t = 0 and the last at the end.
Each frame shows the fixed camera of :func:`wbc.render.scene.frame_camera`, the wall geom, the
commanded hand force (red arrow, log columns ``<hand>.force_des_*``) and the measured hand
force (green, parallel just below it, ``<hand>.force_*``), both forces on the environment at
5 cm/N, a sky and a floor grid, the CoM (yellow sphere and its ground projection), the support
polygon (blue), the wall hand's reference line (magenta) (:mod:`wbc.render.overlay`), and overlaid
text (scenario, controller, status if not ok, time, legend). :func:`render_side_by_side` puts
several runs next to each other, in sync.

OpenGL back end: :mod:`wbc.render.gl_backend` (probed once each, egl then osmesa); rendering runs in
this process when its ``mujoco`` allows it, else in a worker subprocess (:func:`start_render`, which
also lets a caller simulate the next run while the previous one renders).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from wbc.errors import ConfigError, WbcError
from wbc.render.gl_backend import _can_render_here, backend_env, choose_backend, process_backend
from wbc.render.replay import Replay, frame_times, load_replay

VIDEO_NAME, POSTER_NAME = "video.mp4", "poster.png"

# -- options ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RenderOptions:
    """Frame rate [1/s], size [px] and the quality switches that cost software-rendering time.

    ``msaa``: multisample anti-aliasing samples of the offscreen buffer; 4 by default (smooth
    edges; with llvmpipe about twice the CPU time per frame of 0, ``wbc timing --render``).
    Shadows and reflections are off by default (the HOAP-2 model has no lights casting shadows
    anyway).
    """

    fps: float = 30.0
    width: int = 640
    height: int = 480
    msaa: int = 4
    shadows: bool = False
    reflections: bool = False

    def validate(self, source: str = "render options") -> RenderOptions:
        if not (isinstance(self.fps, (int, float)) and 0 < self.fps <= 240 and math.isfinite(self.fps)):
            raise ConfigError(source, "fps", "a frame rate in (0, 240] [1/s]", self.fps)
        for key in ("width", "height"):
            v = getattr(self, key)
            if not (isinstance(v, int) and 16 <= v <= 4096 and v % 2 == 0):
                raise ConfigError(source, key, "an even number of pixels in [16, 4096] (H.264 yuv420p)", v)
        if self.msaa not in (0, 2, 4, 8, 16):
            raise ConfigError(source, "msaa", "one of 0, 2, 4, 8, 16", self.msaa)
        return self


# -- drawing ------------------------------------------------------------------------------------
class Overlay:
    """Text on frames: title top-left, time bottom-left, legends bottom-right and top-right (white,
    black outline).

    Each text is rasterised once by Pillow into coverage masks and blended into the frame's
    pixels in place (the time text, which changes, is rasterised per frame; it is small).
    """

    STROKE = 2      # [px] outline width

    def __init__(self, width: int, height: int, title: str, legend: str, legend2: str = ""):
        from PIL import ImageFont

        size = max(10, round(height / 28))
        try:
            self.font = ImageFont.load_default(size=size)
            self.small = ImageFont.load_default(size=max(9, round(size * 0.75)))
        except TypeError:                                    # Pillow without FreeType: bitmap font
            self.font = self.small = ImageFont.load_default()
        self.width, self.height = width, height
        self.pad = max(4, size // 2)
        self.fixed = [self._place(self._stamp(title, self.font), "top-left")]
        if legend:
            self.fixed.append(self._place(self._stamp(legend, self.small), "bottom-right"))
        if legend2:
            self.fixed.append(self._place(self._stamp(legend2, self.small), "top-right"))

    def _stamp(self, text: str, font):
        """(coverage of text + outline, coverage of the text fill), float arrays in [0, 1]."""
        import numpy as np
        from PIL import Image, ImageDraw

        s = self.STROKE
        x0, y0, x1, y1 = font.getbbox(text, stroke_width=s)
        w, h = max(1, x1 - x0), max(1, y1 - y0)
        masks = []
        for stroke in (s, 0):
            img = Image.new("L", (w, h), 0)
            ImageDraw.Draw(img).text((-x0, -y0), text, fill=255, font=font, stroke_width=stroke, stroke_fill=255)
            masks.append(np.asarray(img, dtype=np.float32)[:, :, None] / 255.0)
        return masks

    def _place(self, stamp, corner: str):
        cover, fill = stamp
        h, w = cover.shape[:2]
        h, w = min(h, self.height), min(w, self.width)
        y = self.pad if corner.startswith("top") else self.height - self.pad - h
        x = self.pad if corner.endswith("left") else self.width - self.pad - w
        return max(0, y), max(0, x), cover[:h, :w], fill[:h, :w]

    @staticmethod
    def _blend(frame, placed) -> None:
        y, x, cover, fill = placed
        h, w = cover.shape[:2]
        region = frame[y:y + h, x:x + w]                     # cut at the frame's edges
        rh, rw = region.shape[:2]
        cover, fill = cover[:rh, :rw], fill[:rh, :rw]
        region[:] = (region * (1.0 - cover) + 255.0 * fill + 0.5).astype(frame.dtype)

    def draw(self, frame, t: float):
        """Blend the texts into ``frame`` (H, W, 3 uint8) in place and return it."""
        for placed in self.fixed:
            self._blend(frame, placed)
        self._blend(frame, self._place(self._stamp(f"t = {t:6.3f} s", self.font), "bottom-left"))
        return frame


class FrameRenderer:
    """Draws frames of a :class:`Replay` at times t (call :meth:`frame`); owns a mujoco.Renderer."""

    def __init__(self, replay: Replay, opts: RenderOptions):
        import mujoco
        import numpy as np

        from wbc.render.scene import arrow_style, frame_camera

        self.replay, self.opts = replay, opts
        plant = replay.plant
        m, d = plant.model, plant.data
        m.vis.global_.offwidth = max(m.vis.global_.offwidth, opts.width)
        m.vis.global_.offheight = max(m.vis.global_.offheight, opts.height)
        m.vis.quality.offsamples = opts.msaa
        self.m, self.d = m, d
        self.renderer = mujoco.Renderer(m, opts.height, opts.width)
        flags = self.renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(opts.shadows)
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = int(opts.reflections)
        self._set(0)
        mujoco.mj_comPos(m, d)
        self.arrows = arrow_style(m, d)
        wall = plant.scenario.wall
        self.camera = frame_camera(m, d, plant.wall_normal, d.site_xpos[plant.hand_sites[plant.wall_hand]],
                                   d.xpos[plant.base_body], opts.width / opts.height)
        self.option = mujoco.MjvOption()
        self.buffer = np.empty((opts.height, opts.width, 3), dtype=np.uint8)
        has_force = any(np.any(f != 0) for f in replay.force_des.values()) or \
            any(np.any(f != 0) for f in replay.force.values())
        title = f"{replay.scenario} | {replay.controller}"
        if replay.status != "ok":
            title += f" | {replay.status} at {replay.t_end:.3f} s"
        legend = (f"hand force on the {wall.kind} wall ({self.arrows[0] * 100:.2g} cm/N): "
                  "red commanded, green measured") if has_force else ""
        from wbc.render.overlay import ContactMarks, reference_path

        self.contacts = ContactMarks(plant.scenario, [f.name for f in plant.scenario.robot.feet], d, plant.foot_sites)
        legend2 = "CoM yellow, support polygon blue, hand reference magenta"
        if self.contacts.paths:            # a foot swings: its reference in the free corner, else short
            if legend:
                legend2 = "CoM yellow, support blue, hand ref. magenta, swing ref. teal"
            else:
                legend = "swing reference teal: the sole path and its current target"
        self.overlay = Overlay(opts.width, opts.height, title, legend, legend2)

        self.path = reference_path(replay.hand_des) if replay.hand_des is not None else None
        floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self.floor_z = float(m.geom_pos[floor][2]) + 1e-3 if floor >= 0 else 0.0
        self.soles = replay.soles

    def _set(self, row: int) -> None:
        import mujoco

        self.d.qpos[:] = self.replay.qpos[row]
        mujoco.mj_kinematics(self.m, self.d)
        mujoco.mj_comPos(self.m, self.d)             # subtree_com (the CoM marker)
        mujoco.mj_camlight(self.m, self.d)

    def row_at(self, t: float) -> int:
        import numpy as np

        return max(0, int(np.searchsorted(self.replay.t, t + 1e-9, side="right")) - 1)

    def frame(self, t: float, text: bool = True):
        from wbc.render.scene import add_hand_forces

        row = self.row_at(t)
        self._set(row)
        r = self.renderer
        r.update_scene(self.d, camera=self.camera, scene_option=self.option)
        sites = self.replay.plant.hand_sites
        rp = self.replay
        for i in sorted(set(rp.force) | set(rp.force_des)):
            add_hand_forces(r.scene, self.d.site_xpos[sites[i]],
                            rp.force_des[i][row] if i in rp.force_des else None,
                            rp.force[i][row] if i in rp.force else None, self.arrows)
        from wbc.render.overlay import add_markers, support_polygon

        plant = rp.plant
        t_row = float(rp.t[row])
        add_markers(r.scene, self.d.subtree_com[plant.base_body].copy(),
                    support_polygon(self.d, plant.foot_sites, self.soles, self.floor_z, self.contacts.active(t_row)),
                    self.path, rp.hand_des[row] if rp.hand_des is not None else None, self.floor_z)
        self.contacts.add(r.scene, t_row)
        img = r.render(out=self.buffer)
        return self.overlay.draw(img, t) if text else img

    def poster_time(self) -> float:
        """End of a failed run; else the time of the largest commanded force; else the end."""
        import numpy as np

        rp = self.replay
        if rp.status == "ok" and rp.force_des:
            norm = sum(np.linalg.norm(f, axis=1) for f in rp.force_des.values())
            if norm.max() > 0:
                return float(rp.t[int(np.argmax(norm))])
        return float(rp.t[-1])

    def close(self) -> None:
        self.renderer.close()


@dataclass
class VideoResult:
    video: str
    poster: str
    frames: int
    seconds: float             # wall time of loading + rendering + encoding [s]
    render_fps: float          # frames per second of wall time, whole pipeline
    backend: str


def counted(frames, total: int, on_frame):
    """``frames`` passed through, calling ``on_frame(done, total)`` after each (None: as given)."""
    if on_frame is None:
        yield from frames
        return
    for done, item in enumerate(frames, 1):
        yield item
        on_frame(done, total)


def render_here(run_dir: Path | str, opts: RenderOptions | None = None, out_dir: Path | str | None = None,
                backend: str | None = None, on_frame=None) -> VideoResult:
    """Render in this process (its ``mujoco`` must use an offscreen back end): MP4 + poster PNG.
    ``on_frame(done, total)`` is called after each encoded frame (a progress bar)."""
    opts = (opts or RenderOptions()).validate()
    t0 = time.perf_counter()
    replay = load_replay(run_dir)
    out = Path(run_dir) if out_dir is None else Path(out_dir)
    if out.suffix.lower() == ".mp4":            # a file name: the poster is written beside it (.png)
        video, poster = out, out.with_suffix(".png")
    else:
        video, poster = out / VIDEO_NAME, out / POSTER_NAME
    fr = FrameRenderer(replay, opts)
    try:
        times = frame_times(float(replay.t[-1]), opts.fps)
        t_poster = times[min(len(times) - 1, round(fr.poster_time() * opts.fps))]
        encode(counted(((t, fr.frame(float(t))) for t in times), len(times), on_frame),
               (opts.width, opts.height), opts.fps, video, poster, lambda t: t == t_poster)
    finally:
        fr.close()
    seconds = time.perf_counter() - t0
    return VideoResult(str(video), str(poster), len(times), seconds, len(times) / seconds,
                       backend or process_backend() or "?")


def encode(frames, size: tuple[int, int], fps: float, video: Path, poster: Path, is_poster) -> None:
    """Encode ``frames`` = iterable of (t, (H, W, 3) uint8) to ``video`` (H.264, yuv420p) and write
    the frame with ``is_poster(t)`` (else the last) to ``poster``, both through temporary files
    and ``os.replace``."""
    from wbc.results.outputs import owned_temp

    video.parent.mkdir(parents=True, exist_ok=True)
    with owned_temp(video) as tmp_video, owned_temp(poster) as tmp_poster:   # names clean-up may remove
        _encode(frames, size, fps, video, poster, is_poster, tmp_video, tmp_poster)


def _encode(frames, size, fps, video: Path, poster: Path, is_poster, tmp_video: Path, tmp_poster: Path) -> None:
    import imageio.v3 as iio
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(
        str(tmp_video), size, fps=fps, codec="libx264", quality=None, macro_block_size=1, ffmpeg_log_level="error",
        output_params=["-preset", "veryfast", "-crf", "23", "-movflags", "+faststart",
                       *(["-threads", os.environ["WBC_RENDER_THREADS"]] if "WBC_RENDER_THREADS" in os.environ else [])])
    try:
        writer.send(None)
        img, posted = None, False
        for t, img in frames:
            writer.send(img.tobytes())
            if not posted and is_poster(t):
                iio.imwrite(tmp_poster, img)
                posted = True
        if not posted and img is not None:
            iio.imwrite(tmp_poster, img)
        writer.close()
        os.replace(tmp_video, video)
        os.replace(tmp_poster, poster)
    except BaseException:
        writer.close()
        tmp_video.unlink(missing_ok=True)
        tmp_poster.unlink(missing_ok=True)
        raise


def _worker_cmd(run_dir, opts: RenderOptions, out_dir, backend: str) -> list[str]:
    cmd = [sys.executable, "-c", "import sys; from wbc.render.video import worker_main; sys.exit(worker_main(sys.argv[1:]))",
           str(run_dir), "--backend", backend, "--json", json.dumps(asdict(opts))]
    if out_dir is not None:
        cmd += ["--out", str(out_dir)]
    return cmd


class RenderJob:
    """A render running in a worker subprocess; :meth:`wait` returns its :class:`VideoResult`.

    ``background=True``: the worker runs at the lowest CPU priority (nice 19) with one llvmpipe
    thread and one encoder thread. Only for a render that must not compete with timed work: at
    nice 19 on a loaded machine it gets next to no CPU (0.1 frames/s), and its priority cannot be
    raised again. ``run --video`` and ``compare --video`` therefore render after the runs, at
    normal priority.
    """

    def __init__(self, run_dir, opts: RenderOptions, out_dir, backend: str, background: bool = False):
        self.run_dir = Path(run_dir)
        env = backend_env(backend)
        if background:
            env.update(LP_NUM_THREADS="1", WBC_RENDER_THREADS="1", WBC_RENDER_NICE="19")
        self.proc = subprocess.Popen(_worker_cmd(run_dir, opts, out_dir, backend), env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def wait(self, on_frame=None) -> VideoResult:
        """The worker's result; ``on_frame(done, total)`` follows its ``frame DONE TOTAL`` lines."""
        err = []
        for line in self.proc.stderr:                  # stdout carries one JSON line at the end
            parts = line.split()
            if len(parts) == 3 and parts[0] == PROGRESS_TAG and parts[1].isdigit() and parts[2].isdigit():
                if on_frame is not None:
                    on_frame(int(parts[1]), int(parts[2]))
            else:
                err.append(line)
        out = self.proc.stdout.read()
        self.proc.wait()
        err = "".join(err)
        if self.proc.returncode != 0:
            lines = [ln for ln in err.strip().splitlines() if ln.strip()]
            raise WbcError(lines[-1].removeprefix("wbc: error: ") if lines else
                           f"{self.run_dir}: render worker exited with status {self.proc.returncode}")
        return VideoResult(**json.loads(out.strip().splitlines()[-1]))


PROGRESS_TAG = "wbc-render-frame"     # worker stderr lines "wbc-render-frame DONE TOTAL"


def start_render(run_dir, opts: RenderOptions | None = None, out_dir=None, backend: str | None = None,
                 background: bool = False) -> RenderJob:
    """Start rendering ``run_dir`` in a worker subprocess (normal priority unless ``background``)
    and return at once."""
    opts = (opts or RenderOptions()).validate()
    return RenderJob(run_dir, opts, out_dir, choose_backend(backend), background)


def render_run(run_dir, opts: RenderOptions | None = None, out_dir=None, backend: str | None = None,
               on_frame=None) -> VideoResult:
    """Write ``video.mp4`` and ``poster.png`` of a run folder (in this process if it can, else in a
    worker at normal priority); ``on_frame(done, total)`` after each frame."""
    from wbc.results.store import read_run

    opts = (opts or RenderOptions()).validate()
    read_run(run_dir, log=False)              # a corrupt folder is one line here, not in the worker
    b = choose_backend(backend)
    if _can_render_here(b):
        return render_here(run_dir, opts, out_dir, b, on_frame)
    return RenderJob(run_dir, opts, out_dir, b).wait(on_frame)


def worker_main(argv: list[str]) -> int:
    """Worker subprocess: ``RUN_DIR --backend B --json OPTIONS [--out DIR]``; prints a JSON VideoResult."""
    import argparse

    p = argparse.ArgumentParser(prog="wbc-render-worker")
    p.add_argument("run_dir")
    p.add_argument("--backend", required=True)
    p.add_argument("--json", required=True)
    p.add_argument("--out")
    a = p.parse_args(argv)
    os.environ["MUJOCO_GL"] = os.environ["PYOPENGL_PLATFORM"] = a.backend
    if os.environ.get("WBC_RENDER_NICE"):
        os.nice(int(os.environ["WBC_RENDER_NICE"]))
    try:
        res = render_here(a.run_dir, RenderOptions(**json.loads(a.json)), a.out, a.backend,
                          lambda done, total: print(PROGRESS_TAG, done, total, file=sys.stderr, flush=True))
    except WbcError as exc:
        print(f"wbc: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(asdict(res)))
    return 0
