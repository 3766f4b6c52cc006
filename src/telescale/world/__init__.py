"""The MuJoCo world (:class:`~telescale.world.world.World`): two dVRK PSMs over the peg board.

Rooms: :mod:`~telescale.world.config` (settings, scene file), :mod:`~telescale.world.parts` (the
arms', pegs' and rings' bookkeeping), :mod:`~telescale.world.contacts` (contact log),
:mod:`~telescale.world.grasp` (grasp assist) and :mod:`~telescale.world.world` (the world).
"""

from telescale.world.config import ASSETS, DEFAULT_SCENE, WorldConfig, scene_path
from telescale.world.contacts import (
    KIND_BOARD,
    KIND_INSTRUMENT,
    KIND_OTHER,
    KIND_PAD,
    KIND_PEG,
    KIND_RING,
    Contact,
)
from telescale.world.grasp import JAW_REGION
from telescale.world.world import World

__all__ = [
    "ASSETS",
    "DEFAULT_SCENE",
    "JAW_REGION",
    "KIND_BOARD",
    "KIND_INSTRUMENT",
    "KIND_OTHER",
    "KIND_PAD",
    "KIND_PEG",
    "KIND_RING",
    "Contact",
    "World",
    "WorldConfig",
    "scene_path",
]
