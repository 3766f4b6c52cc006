"""Test session setup: choose the offscreen GL backend before any test imports mujoco.

Importing telescale leaves the environment alone; the scripts call ``telescale.render.ensure_gl``
before they simulate. Tests import mujoco through many modules, so the choice is made here once.
"""

from telescale._gl import choose_backend

choose_backend()
