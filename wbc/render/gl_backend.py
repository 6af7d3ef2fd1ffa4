"""The offscreen OpenGL back end of MuJoCo's renderer.

MuJoCo fixes it from ``MUJOCO_GL`` when ``mujoco`` is first imported. The back ends ``egl`` then
``osmesa`` are probed once each, in a subprocess; rendering runs in this process when its
``mujoco`` is not imported yet (the environment variable is set first) or already uses the chosen
back end, else in a worker subprocess (:func:`wbc.render.video.start_render`).
"""

from __future__ import annotations

import os
import subprocess
import sys

from wbc.errors import ConfigError, WbcError

BACKENDS = ("egl", "osmesa")
INSTALL_HINT = ("install an offscreen OpenGL library: apt-get install libegl1 libegl-mesa0 "
                "libgl1-mesa-dri (EGL) or libosmesa6 (OSMesa)")
PROBE_TIMEOUT_S = 120.0
_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"0.1\"/></worldbody></mujoco>')\n"
    "d = mujoco.MjData(m); mujoco.mj_forward(m, d)\n"
    "r = mujoco.Renderer(m, 16, 16); r.update_scene(d); r.render(); r.close()\n"
)
_probed: dict[str, str] = {}        # back end -> "" (works) or the reason it does not




def backend_env(backend: str, base: dict | None = None) -> dict:
    env = dict(os.environ if base is None else base)
    env["MUJOCO_GL"] = backend
    env["PYOPENGL_PLATFORM"] = backend
    return env


def probe_backend(backend: str) -> str:
    """'' if ``backend`` renders a frame (tried in a subprocess, cached), else why it does not."""
    if backend not in _probed:
        try:
            p = subprocess.run([sys.executable, "-c", _PROBE], env=backend_env(backend), capture_output=True,
                               text=True, timeout=PROBE_TIMEOUT_S, check=False)
            lines = [ln for ln in p.stderr.strip().splitlines() if ln.strip()]
            _probed[backend] = "" if p.returncode == 0 else (lines[-1] if lines else f"exit status {p.returncode}")
        except subprocess.TimeoutExpired:
            _probed[backend] = f"no frame within {PROBE_TIMEOUT_S:.0f} s"
    return _probed[backend]


def available_backends() -> list[str]:
    return [b for b in BACKENDS if not probe_backend(b)]


def choose_backend(requested: str | None = None) -> str:
    """The back end to render with: ``requested``, else ``$MUJOCO_GL`` if egl/osmesa, else the
    first of egl, osmesa that works. Raises a one-line :class:`WbcError` if none works."""
    if requested is not None:
        if requested not in BACKENDS:
            raise ConfigError("--backend", "backend", " or ".join(BACKENDS), requested)
        why = probe_backend(requested)
        if why:
            raise WbcError(f"OpenGL back end {requested!r} does not work ({why}); {INSTALL_HINT}")
        return requested
    env = os.environ.get("MUJOCO_GL", "").lower()
    order = ([env] if env in BACKENDS else []) + [b for b in BACKENDS if b != env]
    reasons = []
    for b in order:
        why = probe_backend(b)
        if not why:
            return b
        reasons.append(f"{b}: {why}")
    raise WbcError(f"no offscreen OpenGL back end works ({'; '.join(reasons)}); {INSTALL_HINT}")


def process_backend() -> str | None:
    """The GL back end of this process's ``mujoco`` (egl, osmesa, glfw, ...), None if not imported."""
    if "mujoco" not in sys.modules:
        return None
    mod = getattr(getattr(sys.modules["mujoco"], "GLContext", None), "__module__", "") or ""
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "mujoco" else "none"


def _can_render_here(backend: str) -> bool:
    current = process_backend()
    if current is None:
        platform = os.environ.get("PYOPENGL_PLATFORM")
        if "OpenGL" in sys.modules and platform not in (None, backend):
            return False
        os.environ["MUJOCO_GL"] = backend
        os.environ["PYOPENGL_PLATFORM"] = backend
        return True
    return current == backend

