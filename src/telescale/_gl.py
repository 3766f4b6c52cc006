"""Choose MuJoCo's offscreen GL backend before mujoco is imported (it reads MUJOCO_GL once)."""

from __future__ import annotations

import ctypes.util
import os


def choose_backend() -> str | None:
    """Set MUJOCO_GL, unless it is set already: egl, else osmesa, by which libraries exist (all
    telescale renders offscreen, on a desktop too), else glfw when there is a display."""
    if os.environ.get("MUJOCO_GL"):
        return os.environ["MUJOCO_GL"]
    for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(lib):
            os.environ["MUJOCO_GL"] = backend
            os.environ.setdefault("PYOPENGL_PLATFORM", backend)
            return backend
    if os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "glfw"
        return "glfw"
    return None
