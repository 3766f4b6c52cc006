"""telescale: a MuJoCo testbed for motion scaling in surgical teleoperation under delay."""

from telescale._gl import choose_backend as _choose_backend

_choose_backend()

from telescale.delay import DelayLine, one_way_samples  # noqa: E402
from telescale.errors import ConfigError, SimulationError, TelescaleError  # noqa: E402
from telescale.scaling import (  # noqa: E402
    ConstantScaling,
    PositionalScaling,
    VelocityFilter,
    VelocityScaling,
    fit_peg_plane,
)
from telescale.teleop import ArmTeleop, ScalingConfig, SlaveCommand, map_master_trajectory  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "ArmTeleop",
    "ConfigError",
    "ConstantScaling",
    "DelayLine",
    "PositionalScaling",
    "ScalingConfig",
    "SimulationError",
    "SlaveCommand",
    "TelescaleError",
    "VelocityFilter",
    "VelocityScaling",
    "__version__",
    "fit_peg_plane",
    "map_master_trajectory",
    "one_way_samples",
]
