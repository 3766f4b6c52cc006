"""Registers ``telescale/ScalingPolicy-v0`` with Gymnasium the first time Gymnasium is imported,
so that ``gymnasium.make("telescale/ScalingPolicy-v0")`` works after ``pip install telescale``
without importing telescale first.

Gymnasium 1.x dropped the ``gymnasium.envs`` entry-point plugins that Gym 0.2x had, so the wheel
ships ``telescale-gym.pth``, which imports this small module at interpreter start. It imports
nothing but the standard library: it puts a finder on ``sys.meta_path`` that, when ``gymnasium``
is first imported, lets Gymnasium load as usual and then registers the environment by its entry
point string (``telescale.gym:ScalingPolicyEnv``, imported only when the environment is made).
It never raises into Gymnasium's import.
"""

import sys
from importlib.machinery import PathFinder

ENV_ID = "telescale/ScalingPolicy-v0"
ENTRY_POINT = "telescale.gym:ScalingPolicyEnv"


def register(gymnasium) -> None:
    """Register the environment with an imported ``gymnasium`` module, once."""
    try:
        if ENV_ID not in gymnasium.registry:
            gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT)
    except Exception:  # a Gymnasium this was not written for: leave it be
        pass


class _Hook:
    """A meta path finder for ``gymnasium`` alone, removed at its first use."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        spec = PathFinder.find_spec(name, path)
        loader = getattr(spec, "loader", None)
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        exec_module = loader.exec_module

        def exec_and_register(module):
            exec_module(module)
            register(module)

        loader.exec_module = exec_and_register
        return spec


def install() -> None:
    """Register now if Gymnasium is already imported, else when it is."""
    if "gymnasium" in sys.modules:
        register(sys.modules["gymnasium"])
    elif not any(isinstance(f, _Hook) for f in sys.meta_path):
        sys.meta_path.insert(0, _Hook())
