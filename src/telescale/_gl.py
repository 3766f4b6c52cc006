"""Choose MuJoCo's offscreen GL backend before mujoco is imported (it reads MUJOCO_GL once)."""

from __future__ import annotations

import ctypes.util
import os


def choose_backend() -> str | None:
    """Set MUJOCO_GL to egl, else osmesa, by which libraries exist, unless it is set already."""
    if os.environ.get("MUJOCO_GL"):
        return os.environ["MUJOCO_GL"]
    if os.environ.get("DISPLAY"):
        return None  # a desktop: let mujoco use its default (glfw)
    for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(lib):
            os.environ["MUJOCO_GL"] = backend
            os.environ.setdefault("PYOPENGL_PLATFORM", backend)
            return backend
    return None
