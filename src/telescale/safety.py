"""Slave-side safety limits, applied to every command after scaling and delay, before the robot.

Like a real robot's controller, the slave refuses commands beyond its limits and does the nearest
safe thing instead, counting each time it had to:

- ``workspace``: the commanded tip position is clamped into the arm's box (board frame). Motion
  beyond a wall is discarded, not stored: the slave keeps the offset it had to take, so a command
  that comes back moves the tool at once (no wind-up; as after a clutch);
- ``tip_speed``: the commanded tip moves at most ``max_tip_speed`` per second (the target then
  follows the command at that speed until it catches up);
- ``jaw_speed``: the jaw command changes at most ``max_jaw_speed`` per second;
- ``joint_limits``: the IK clamps joints to the dVRK PSM limits (counted by the world).

Counts are command samples (at the control rate) during which a limit was active; a trial reports
them per arm and kind. Limits that do not bind leave a command bit for bit unchanged.

Defaults: a tip speed of 0.25 m/s sits above what constant scaling produces (a 0.7 m/s ballistic
hand at c = 0.3 gives 0.21 m/s) and near what the PSM's joint speeds allow at the tip (about 1 rad/s
on the outer yaw and pitch at 0.1-0.2 m from the remote centre); the jaw's 8 rad/s is its wrist
joints' speed. The boxes contain the board with a margin and stop the tip 3 mm into the board.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from telescale import board as B
from telescale.errors import ConfigError, require

__all__ = ["KINDS", "SafetyFilter", "SafetyLimits"]

KINDS = ("workspace", "tip_speed", "jaw_speed", "joint_limits")


@dataclass(frozen=True, kw_only=True)
class SafetyLimits:
    """Limits of the slave robot (SI units, board frame).

    Attributes:
        workspace: per arm, (lower corner, upper corner) of the box the tip must stay in.
        max_tip_speed: largest commanded tip speed [m/s].
        max_jaw_speed: largest commanded jaw speed [rad/s].
    """

    workspace: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = field(
        default_factory=lambda: dict(B.WORKSPACE)
    )
    max_tip_speed: float = 0.25
    max_jaw_speed: float = 8.0

    def __post_init__(self) -> None:
        for arm, box in self.workspace.items():
            try:
                lo, hi = (np.asarray(c, dtype=float) for c in box)
                ok = lo.shape == hi.shape == (3,) and np.all(np.isfinite(lo) & np.isfinite(hi))
                ok = ok and bool(np.all(lo < hi))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise ConfigError(
                    f"workspace[{arm!r}]={box!r} is invalid: expected ((x, y, z), (x, y, z)) "
                    "finite with lower < upper"
                )
        for name, top in (("max_tip_speed", MAX_TIP_SPEED), ("max_jaw_speed", MAX_JAW_SPEED)):
            v = getattr(self, name)
            require(
                isinstance(v, int | float) and math.isfinite(v) and 0 < v <= top,
                name,
                v,
                f"> 0 and at most {top:g} (what a PSM can do)",
            )


#: The largest limits that may be set: a PSM's tip moves well under 1 m/s and its jaws close in a
#: tenth of a second or more (about 15 rad/s), so a limit beyond these is no limit any real tool
#: needs (tests lift the speed limit to 10 m/s to watch the workspace wall alone).
MAX_TIP_SPEED = 10.0  # m/s
MAX_JAW_SPEED = 100.0  # rad/s


class SafetyFilter:
    """Applies :class:`SafetyLimits` to one arm's command stream and counts interventions."""

    def __init__(
        self,
        limits: SafetyLimits,
        arm: str,
        dt: float,
        initial_position: np.ndarray,
        initial_jaw: float,
    ) -> None:
        if arm not in limits.workspace:
            raise ConfigError(
                f"arm={arm!r} has no workspace box: expected one of {list(limits.workspace)}"
            )
        self.arm = arm
        lo, hi = limits.workspace[arm]
        self.lo = tuple(float(v) for v in lo)
        self.hi = tuple(float(v) for v in hi)
        self.max_step = limits.max_tip_speed * dt
        self.max_jaw_step = limits.max_jaw_speed * dt
        p0 = np.clip(np.asarray(initial_position, dtype=float), self.lo, self.hi)
        self._p = tuple(float(v) for v in p0)
        self.jaw = float(initial_jaw)
        self._off = (0.0, 0.0, 0.0)  # slave-side offset taken at the walls (zero until one binds)
        self._offset_zero = True
        self.counts = {"workspace": 0, "tip_speed": 0, "jaw_speed": 0}

    @property
    def position(self) -> np.ndarray:
        """The last position command passed to the robot."""
        return np.array(self._p)

    @property
    def offset(self) -> np.ndarray:
        """The offset the slave has taken at its workspace walls."""
        return np.array(self._off)

    def step(self, position: np.ndarray, jaw: float) -> tuple[np.ndarray, float]:
        """The command the robot may execute for a wanted (position, jaw). Plain floats on the
        hot path; a command within every limit is returned as the very same object."""
        out = position
        x, y, z = float(position[0]), float(position[1]), float(position[2])
        if not self._offset_zero:
            ox, oy, oz = self._off
            x, y, z = x + ox, y + oy, z + oz
            out = None
        lo, hi = self.lo, self.hi
        if x < lo[0] or y < lo[1] or z < lo[2] or x > hi[0] or y > hi[1] or z > hi[2]:
            cx = min(max(x, lo[0]), hi[0])
            cy = min(max(y, lo[1]), hi[1])
            cz = min(max(z, lo[2]), hi[2])
            self._off = (
                self._off[0] + cx - x,
                self._off[1] + cy - y,
                self._off[2] + cz - z,
            )
            self._offset_zero = False
            x, y, z = cx, cy, cz
            out = None
            self.counts["workspace"] += 1
        px, py, pz = self._p
        dx, dy, dz = x - px, y - py, z - pz
        d2 = dx * dx + dy * dy + dz * dz
        if d2 > self.max_step * self.max_step:
            k = self.max_step / math.sqrt(d2)
            x, y, z = px + dx * k, py + dy * k, pz + dz * k
            out = None
            self.counts["tip_speed"] += 1
        jaw = float(jaw)
        dj = jaw - self.jaw
        if abs(dj) > self.max_jaw_step:
            jaw = self.jaw + math.copysign(self.max_jaw_step, dj)
            self.counts["jaw_speed"] += 1
        self._p = (x, y, z)
        self.jaw = jaw
        return (np.array(self._p) if out is None else out), jaw

    def step_block(self, positions: np.ndarray, jaws: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` over consecutive samples (n, 3) and (n,). A span within every limit is
        returned as it is (the same arrays); otherwise it goes sample by sample."""
        n = len(positions)
        if n and self._offset_zero:
            lo, hi = self.lo, self.hi
            inside = bool((positions >= np.array(lo)).all() and (positions <= np.array(hi)).all())
            if inside:
                steps = np.diff(positions, axis=0, prepend=np.array([self._p]))
                d2 = (
                    steps[:, 0] * steps[:, 0]
                    + steps[:, 1] * steps[:, 1]
                    + steps[:, 2] * steps[:, 2]
                )
                dj = np.diff(jaws, prepend=self.jaw)
                if (d2 <= self.max_step * self.max_step).all() and (
                    np.abs(dj) <= self.max_jaw_step
                ).all():
                    self._p = tuple(positions[-1].tolist())
                    self.jaw = float(jaws[-1])
                    return positions, jaws
        out_p = np.empty((n, 3))
        out_j = np.empty(n)
        for k in range(n):
            p, j = self.step(positions[k], float(jaws[k]))
            out_p[k] = p
            out_j[k] = j
        return out_p, out_j
