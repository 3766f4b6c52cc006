"""telescale: a MuJoCo testbed for motion scaling in surgical teleoperation under delay.

The public API: a trial's configuration (:class:`TrialConfig`) run headless and scored
(:func:`run_trial`), the environment underneath it (:class:`TeleopEnv`) for an own operator loop,
the scaling policies (:class:`Scaling` and the paper's :class:`ConstantScaling`,
:class:`VelocityScaling`, :class:`PositionalScaling`), the named presets (:func:`preset`) and an
own policy by its import path (:func:`policy_scaling`, :mod:`telescale.policies`). The Gymnasium
environment is ``telescale/ScalingPolicy-v0`` (:mod:`telescale.gym`).
"""

from telescale._version import __version__
from telescale.config import TrialConfig
from telescale.delay import DelayLine, ms_to_s, one_way_samples
from telescale.env import TeleopEnv
from telescale.errors import ConfigError, SimulationError, TelescaleError
from telescale.link import Link
from telescale.policies import make_policy
from telescale.presets import PRESETS, policy_scaling, preset
from telescale.scaling import (
    ArmAwarePositionalScaling,
    ConstantScaling,
    PositionalScaling,
    Scaling,
    VelocityFilter,
    VelocityScaling,
    fit_peg_plane,
)
from telescale.teleop import ArmTeleop, SlaveCommand, map_master_trajectory
from telescale.trial import TrialResult, run_trial

__all__ = [
    "ArmAwarePositionalScaling",
    "ArmTeleop",
    "ConfigError",
    "ConstantScaling",
    "DelayLine",
    "Link",
    "PRESETS",
    "PositionalScaling",
    "Scaling",
    "SimulationError",
    "SlaveCommand",
    "TelescaleError",
    "TeleopEnv",
    "TrialConfig",
    "TrialResult",
    "VelocityFilter",
    "VelocityScaling",
    "__version__",
    "fit_peg_plane",
    "make_policy",
    "map_master_trajectory",
    "ms_to_s",
    "one_way_samples",
    "policy_scaling",
    "preset",
    "run_trial",
]
