"""telescale: a MuJoCo testbed for motion scaling in surgical teleoperation under delay."""

from telescale.delay import DelayLine, one_way_samples
from telescale.errors import ConfigError, SimulationError, TelescaleError
from telescale.link import Link
from telescale.presets import PRESETS, preset
from telescale.scaling import (
    ConstantScaling,
    PositionalScaling,
    Scaling,
    VelocityFilter,
    VelocityScaling,
    fit_peg_plane,
)
from telescale.teleop import ArmTeleop, SlaveCommand, map_master_trajectory

__version__ = "0.1.0"

__all__ = [
    "ArmTeleop",
    "ConfigError",
    "ConstantScaling",
    "DelayLine",
    "PositionalScaling",
    "Link",
    "PRESETS",
    "Scaling",
    "SimulationError",
    "SlaveCommand",
    "TelescaleError",
    "VelocityFilter",
    "VelocityScaling",
    "__version__",
    "fit_peg_plane",
    "map_master_trajectory",
    "one_way_samples",
    "preset",
]
