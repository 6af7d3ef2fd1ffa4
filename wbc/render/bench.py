"""``wbc timing --render``: frames per second of the offscreen renderer per back end and variant."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from wbc.render.gl_backend import BACKENDS, backend_env, probe_backend
from wbc.render.video import FrameRenderer, RenderOptions
from wbc.render.replay import frame_times, load_replay

BENCH_VARIANTS = {
    "msaa off (--msaa 0)": {"msaa": 0},
    "msaa 4x (default)": {"msaa": 4},
    "msaa 4x + shadows + reflections": {"msaa": 4, "shadows": True, "reflections": True},
}


def _cpu_s() -> float:
    """CPU time [s] of this process (all threads, e.g. llvmpipe's) and its finished children (ffmpeg)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def bench_worker(argv: list[str]) -> int:
    """``RUN_DIR N_FRAMES WIDTH HEIGHT``: per variant, frames/s of wall time of (a) scene + render,
    (b) + text, (c) + H.264 encoding, and the CPU time per frame of (c); prints JSON. Runs with
    the back end of $MUJOCO_GL."""
    import imageio_ffmpeg

    run_dir, n, w, h = argv[0], int(argv[1]), int(argv[2]), int(argv[3])
    replay = load_replay(run_dir)
    times = frame_times(float(replay.t[-1]), 30.0)
    times = [float(times[k % len(times)]) for k in range(n)]
    out = {}
    for name, kw in BENCH_VARIANTS.items():
        fr = FrameRenderer(replay, RenderOptions(width=w, height=h, **kw).validate())
        for t in times[:5]:
            fr.frame(t)
        row = {}
        for label, text in (("render", False), ("render+text", True)):
            t0 = time.perf_counter()
            for t in times:
                fr.frame(t, text=text)
            row[f"{label} [fps]"] = n / (time.perf_counter() - t0)
        path = Path(os.environ.get("TMPDIR", "/tmp")) / f"wbc-bench-{os.getpid()}.mp4"
        t0, c0 = time.perf_counter(), _cpu_s()
        writer = imageio_ffmpeg.write_frames(str(path), (w, h), fps=30, codec="libx264", quality=None,
                                             macro_block_size=1, ffmpeg_log_level="error",
                                             output_params=["-preset", "veryfast", "-crf", "23"])
        writer.send(None)
        for t in times:
            writer.send(fr.frame(t).tobytes())
        writer.close()
        row["render+text+encode [fps]"] = n / (time.perf_counter() - t0)
        row["cpu per frame [ms]"] = (_cpu_s() - c0) / n * 1e3
        path.unlink(missing_ok=True)
        fr.close()
        out[name] = row
    print(json.dumps(out))
    return 0


def bench_render(run_dir, n_frames: int = 150, width: int = 640, height: int = 480) -> str:
    """Markdown table of rendering rates [frames/s of wall time] per available back end (each
    measured in its own subprocess), with the CPU time per frame (load-independent)."""
    import pandas as pd

    from wbc.results.tables import to_markdown

    rows = []
    for b in BACKENDS:
        why = probe_backend(b)
        if why:
            rows.append({"backend": b, "variant": "unavailable: " + why[:80]})
            continue
        cmd = [sys.executable, "-c", "import sys; from wbc.render.bench import bench_worker; sys.exit(bench_worker(sys.argv[1:]))",
               str(run_dir), str(n_frames), str(width), str(height)]
        p = subprocess.run(cmd, env=backend_env(b), capture_output=True, text=True, check=False)
        if p.returncode != 0:
            lines = p.stderr.strip().splitlines()
            rows.append({"backend": b, "variant": "failed: " + (lines[-1] if lines else "?")[:80]})
            continue
        for variant, r in json.loads(p.stdout.strip().splitlines()[-1]).items():
            rows.append({"backend": b, "variant": variant, **r})
    return f"rendering {n_frames} frames at {width}x{height} of {run_dir}\n" + to_markdown(pd.DataFrame(rows))
