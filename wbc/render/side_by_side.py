"""Several runs side by side in one video, in sync: frame k shows every run at t_k = k / fps
(a run that ended earlier stays on its last logged state), panels left to right in the given
order, each with its own title, time and legends (:class:`wbc.render.video.FrameRenderer`)."""

from __future__ import annotations

import time
from pathlib import Path

from wbc.errors import WbcError
from wbc.render.gl_backend import _can_render_here, choose_backend, process_backend
from wbc.render.video import FrameRenderer, RenderOptions, VideoResult, counted, encode
from wbc.render.replay import frame_times, load_replay


def render_side_by_side(run_dirs: list[Path | str], output: Path | str, opts: RenderOptions | None = None,
                        backend: str | None = None, on_frame=None) -> VideoResult:
    """Write ``output`` (.mp4, ``len(run_dirs)`` panels of ``opts.width`` × ``opts.height``) and
    its poster ``output.png`` (the frame at the end of the longest run); ``on_frame(done, total)``
    after each frame."""
    import numpy as np

    if len(run_dirs) < 2:
        raise WbcError("side by side needs at least two run folders")
    output = Path(output)
    if output.suffix.lower() != ".mp4":
        raise WbcError(f"{output}: the side-by-side video must be an .mp4 file")
    opts = (opts or RenderOptions()).validate()
    b = choose_backend(backend)
    if not _can_render_here(b):
        raise WbcError(f"this process already uses OpenGL back end {process_backend()!r}, not {b!r}; "
                       "run `wbc video` in a fresh process")
    t0 = time.perf_counter()
    renderers = [FrameRenderer(load_replay(d), opts) for d in run_dirs]
    try:
        times = frame_times(max(float(fr.replay.t[-1]) for fr in renderers), opts.fps)
        frames = ((t, np.concatenate([fr.frame(float(t)).copy() for fr in renderers], axis=1)) for t in times)
        encode(counted(frames, len(times), on_frame), (opts.width * len(renderers), opts.height), opts.fps, output, output.with_suffix(".png"),
               lambda t: False)                                   # poster: the last frame
    finally:
        for fr in renderers:
            fr.close()
    seconds = time.perf_counter() - t0
    return VideoResult(str(output), str(output.with_suffix(".png")), len(times), seconds, len(times) / seconds, b)
