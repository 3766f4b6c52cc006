"""Offscreen rendering on the CPU: GL backend selection and still frames of a World."""

from __future__ import annotations

import os

import numpy as np

from telescale.errors import TelescaleError

__all__ = ["GLUnavailable", "ensure_gl", "render_still"]

_BACKENDS = ("egl", "osmesa")
_APT_HINT = "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri (egl) or libosmesa6 (osmesa)"


class GLUnavailable(TelescaleError, RuntimeError):
    """No offscreen OpenGL backend works on this machine."""


_checked: str | None = None


def ensure_gl() -> str:
    """Check that offscreen rendering works with the backend chosen at import (egl, then osmesa);
    raise GLUnavailable naming the apt packages when it does not."""
    global _checked
    if _checked:
        return _checked
    backend = os.environ.get("MUJOCO_GL", "")
    if backend not in _BACKENDS + ("glfw", "glx"):
        raise GLUnavailable(
            f"no offscreen OpenGL backend found (MUJOCO_GL={backend!r}; tried egl, osmesa): {_APT_HINT}"
        )
    import mujoco

    try:
        m = mujoco.MjModel.from_xml_string(
            "<mujoco><worldbody><geom size='1'/></worldbody></mujoco>"
        )
        r = mujoco.Renderer(m, 8, 8)
        r.render()
        r.close()
    except Exception as e:  # noqa: BLE001 - any GL failure means the same thing to the user
        raise GLUnavailable(
            f"offscreen rendering with MUJOCO_GL={backend} failed ({e}): {_APT_HINT}"
        ) from None
    _checked = backend
    return backend


def render_still(
    world, camera: str = "endoscope", width: int = 1280, height: int = 720
) -> np.ndarray:
    """One RGB frame (height, width, 3) of the world's current state from a named camera."""
    ensure_gl()
    import mujoco

    renderer = mujoco.Renderer(world.model, height, width)
    try:
        renderer.update_scene(world.data, camera)
        return renderer.render().copy()
    finally:
        renderer.close()
