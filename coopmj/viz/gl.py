"""Choose MuJoCo's off-screen OpenGL backend: EGL by default, OSMesa as the fallback.

MuJoCo reads ``MUJOCO_GL`` once, while ``import mujoco`` runs, and PyOpenGL fixes its
platform the first time it is imported, so a backend cannot be tried and then swapped
in-process. Each candidate is therefore probed by a 32x32 render in a throw-away
subprocess (about a second), and only then is ``MUJOCO_GL`` set.

If ``mujoco`` was imported before (with ``MUJOCO_GL`` unset it picks GLFW, which needs a
display) and PyOpenGL is not loaded yet, the probed backend's context class is installed in
``mujoco.rendering.classic.gl_context``: that is where ``mujoco.Renderer`` looks it up.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys

__all__ = ["GLUnavailable", "probe", "require_backend", "select_backend"]

OFFSCREEN = ("egl", "osmesa")
_LIBRARY = {
    "egl": "libEGL (apt-get install libegl1 libgl1-mesa-dri)",
    "osmesa": "libOSMesa (apt-get install libosmesa6)",
}
_PROBE = r"""
import mujoco
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><light pos="0 0 2"/>'
    '<geom type="sphere" size=".5"/></worldbody></mujoco>')
d = mujoco.MjData(m); mujoco.mj_forward(m, d)
r = mujoco.Renderer(m, 32, 32); r.update_scene(d); img = r.render(); r.close()
assert img.shape == (32, 32, 3) and img.max() > 0, 'blank image'
print('OK')
"""
_state: dict[str, str] = {}  # "backend" once chosen, or "error"


class GLUnavailable(RuntimeError):
    """No off-screen OpenGL backend works; the message is one line naming what to install."""


def probe(name: str, timeout: float = 60.0) -> str | None:
    """Render 32x32 pixels with ``MUJOCO_GL=name`` in a subprocess: None if that works,
    else the last line of its error output."""
    env = dict(os.environ, MUJOCO_GL=name)
    env.pop("PYOPENGL_PLATFORM", None)  # mujoco.egl / mujoco.osmesa set it themselves
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return f"no image within {timeout:g} s"
    if proc.returncode == 0 and "OK" in proc.stdout:
        return None
    lines = proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"]
    return lines[-1][:160]


def _current_context() -> str | None:
    """Backend of the context class an already imported mujoco will use, if known."""
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:
        return None
    cls = getattr(gl_context, "GLContext", None)
    return getattr(cls, "__module__", "").rpartition(".")[2] or None


def _candidates() -> list[str]:
    user = os.environ.get("MUJOCO_GL", "").strip().lower()
    order = [user] if user else []
    order += [c for c in OFFSCREEN if c != user]
    if "mujoco" not in sys.modules:
        return order
    current = _current_context()
    if current in OFFSCREEN:
        return [current]  # PyOpenGL is loaded for that platform: no way back
    kept = [current] if current and current == user else []  # the user's window system
    if "OpenGL" in sys.modules:
        platform = os.environ.get("PYOPENGL_PLATFORM", "").lower()
        return kept + ([platform] if platform in OFFSCREEN else [])
    return kept + [c for c in order if c in OFFSCREEN]


def _install(name: str) -> None:
    if "mujoco" not in sys.modules:
        os.environ["MUJOCO_GL"] = name
        if name in OFFSCREEN and "OpenGL" not in sys.modules:
            os.environ.pop("PYOPENGL_PLATFORM", None)
        return
    if _current_context() == name:
        return
    os.environ["PYOPENGL_PLATFORM"] = name
    module = importlib.import_module(f"mujoco.{name}")
    from mujoco.rendering.classic import gl_context

    gl_context.GLContext = module.GLContext
    os.environ["MUJOCO_GL"] = name


def select_backend() -> str | None:
    """Pick a working backend (the user's ``MUJOCO_GL`` first, then egl, osmesa) and set it
    up; run this before ``import mujoco``. Returns its name, or None when none works (the
    reason is kept for :func:`require_backend`). The probes run once per process."""
    if "backend" in _state:
        return _state["backend"]
    if "error" in _state:
        return None
    failures = []
    for name in _candidates():
        reason = probe(name)
        if reason is None:
            _install(name)
            _state["backend"] = name
            return name
        failures.append(f"{name}: {reason}")
    if not failures:
        _state["error"] = (
            "mujoco was imported with a window-system OpenGL backend before "
            "coopmj.viz could choose one: set MUJOCO_GL=egl (or osmesa)"
        )
    else:
        needed = " or ".join(_LIBRARY[n] for n in OFFSCREEN)
        _state["error"] = (
            f"no off-screen OpenGL backend works ({'; '.join(failures)}); install {needed}"
        )
    return None


def require_backend() -> str:
    """The chosen backend; :class:`GLUnavailable` with a one-line reason if there is none."""
    name = select_backend()
    if name is None:
        raise GLUnavailable(_state["error"])
    return name
