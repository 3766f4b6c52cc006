"""Named scaling presets: the one table the CLI, the study and the benchmarks take names from.

The paper's five scenarios (``c=0.3``, ``c=0.2``, ``c=0.1``, ``positional``, ``velocity``; Eq. 5 with
the speed as displacement per 1 ms sample, the project's reading) and the extra readings of Eq. 5
that the study can add (``velocity si``: the paper's v2 = 100 read literally in s/m; ``velocity
cap=X``: that SI reading with the scale bounded at X). ``c=X`` and ``velocity cap=X`` take any X > 0
(X >= v1 for the cap). Beyond the paper: ``positional-arms`` (the other
tool counts as an obstacle, as the paper's discussion asks) and ``velocity-positional`` (Eq. 5 on
the master side, Eq. 3 on the slave side).
"""

from __future__ import annotations

from collections.abc import Callable

from telescale.errors import ConfigError
from telescale.policies import is_policy_spec, make_policy, policy_side
from telescale.scaling import (
    ArmAwarePositionalScaling,
    ConstantScaling,
    PositionalScaling,
    Scaling,
    VelocityScaling,
)

__all__ = ["PRESETS", "SCENARIOS", "VELOCITY_READINGS", "policy_scaling", "preset"]

# The paper's positional scenario: the c = 0.2 master scale, then Eqs. 3, 4 on the slave side.
PRESETS: dict[str, Callable[[], Scaling]] = {
    "c=0.3": lambda: Scaling(ConstantScaling(scale=0.3)),
    "c=0.2": lambda: Scaling(ConstantScaling(scale=0.2)),
    "c=0.1": lambda: Scaling(ConstantScaling(scale=0.1)),
    "positional": lambda: Scaling(ConstantScaling(scale=0.2), PositionalScaling()),
    "velocity": lambda: Scaling(VelocityScaling()),
    # Beyond the paper: the other tool counts as an obstacle; Eq. 5 and Eq. 3 together.
    "positional-arms": lambda: Scaling(ConstantScaling(scale=0.2), ArmAwarePositionalScaling()),
    "velocity-positional": lambda: Scaling(VelocityScaling(), PositionalScaling()),
    "velocity si": lambda: Scaling(VelocityScaling(velocity_unit="si")),
    "velocity cap=0.3": lambda: Scaling(VelocityScaling(velocity_unit="si", max_scale=0.3)),
    "velocity cap=0.2": lambda: Scaling(VelocityScaling(velocity_unit="si", max_scale=0.2)),
}

SCENARIOS = ("c=0.3", "c=0.2", "c=0.1", "positional", "velocity")  # the paper's, in its order
VELOCITY_READINGS = ("si", "cap=0.3", "cap=0.2")


def _number(text: str) -> float | None:
    try:
        x = float(text)
    except ValueError:
        return None
    return x if x > 0 and x < float("inf") else None


def policy_scaling(spec: str, **params) -> Scaling:
    """The Scaling of a plug-in policy spec (:mod:`telescale.policies`): a master policy with the
    identity on the slave side, or a slave policy after the paper's c = 0.2 master scale."""
    policy = make_policy(spec, **params)
    if policy_side(policy) == "master":
        return Scaling(policy)
    return Scaling(ConstantScaling(scale=0.2), policy)


def preset(name: str) -> Scaling:
    """The Scaling a preset names: a key of :data:`PRESETS`, ``c=X``, ``velocity cap=X``, or a
    plug-in policy spec (``package.module:Name[(params)]`` or a ``telescale.policies`` entry
    point)."""
    if name in PRESETS:
        return PRESETS[name]()
    if is_policy_spec(name):
        return policy_scaling(name)
    if isinstance(name, str) and name.startswith("c=") and _number(name[2:]) is not None:
        return Scaling(ConstantScaling(scale=float(name[2:])))
    if isinstance(name, str) and name.startswith("velocity cap="):
        cap = _number(name[len("velocity cap=") :])
        if cap is not None and cap >= VelocityScaling().v1:
            return Scaling(VelocityScaling(velocity_unit="si", max_scale=cap))
    raise ConfigError(
        f"preset {name!r} is invalid: expected one of {', '.join(PRESETS)}, c=X (X > 0), "
        f"'velocity cap=X' (X >= {VelocityScaling().v1:g}) or a policy package.module:Name"
    )
