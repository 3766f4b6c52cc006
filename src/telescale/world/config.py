"""The world's settings and its scene file."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from telescale.errors import require, require_positive

# The assets ship inside the package (the repository's assets/ is a link to them), so an installed
# wheel finds them from any working directory.
ASSETS = Path(__file__).resolve().parents[1] / "assets"
DEFAULT_SCENE = ASSETS / "pegboard" / "scene.xml"


def scene_path() -> Path:
    """The scene file: $TELESCALE_SCENE if set, else the package's assets/pegboard/scene.xml."""
    env = os.environ.get("TELESCALE_SCENE")
    return Path(env) if env else DEFAULT_SCENE


@dataclass(frozen=True, kw_only=True)
class WorldConfig:
    """Physics settings of a :class:`World`.

    Attributes:
        timestep: physics step [s] (1 kHz by default).
        grasp_close: jaw command [rad] below which touching pads grasp.
        grasp_open: jaw command [rad] above which a grasp releases.
        slip_force: force [N] through the grasp weld beyond which the ring slips out.
        peg_break_force: force [N] through a peg's weld beyond which it breaks.
        sleep: let resting bodies sleep (MuJoCo's island sleeping); they wake when touched.
    """

    timestep: float = 0.001
    grasp_close: float = 0.1
    grasp_open: float = 0.2
    slip_force: float = 2.0
    peg_break_force: float = 4.0
    sleep: bool = True

    def __post_init__(self) -> None:
        require_positive("timestep", self.timestep)
        require(self.timestep <= 0.005, "timestep", self.timestep, "<= 0.005 s")
        require_positive("slip_force", self.slip_force)
        require_positive("peg_break_force", self.peg_break_force)
        require(
            self.grasp_close < self.grasp_open,
            "grasp_close",
            self.grasp_close,
            f"< grasp_open={self.grasp_open}",
        )
