"""Scripted slave-side motions for tests and demonstrations (no operator, no delay).

A :class:`Script` remembers each arm's current target and moves it along minimum-jerk paths
(orientation by slerp), stepping the world and calling an optional observer after every step.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from telescale.operator.motion import slerp
from telescale.world import World

__all__ = ["Script", "min_jerk", "slerp"]


def min_jerk(s: float) -> float:
    """Minimum-jerk time scaling: 10 s^3 - 15 s^4 + 6 s^5 for s in [0, 1]."""
    s = min(1.0, max(0.0, s))
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


class Script:
    """Drive both arms of a :class:`World` along scripted minimum-jerk paths."""

    def __init__(self, world: World, observer: Callable[[World], None] | None = None) -> None:
        self.world = world
        self.observer = observer
        self.target: dict[str, tuple[np.ndarray, np.ndarray, float]] = {}
        for arm, pos in zip(world.arm_names, world.home_positions(), strict=True):
            self.target[arm] = (pos.copy(), world.down_quat(), world.arms[arm].jaw_cmd)

    def move(
        self,
        arm: str,
        pos: np.ndarray | None = None,
        quat: np.ndarray | None = None,
        jaw: float | None = None,
        duration: float = 1.0,
    ) -> None:
        """Move one arm's tip to pos/quat and jaw in ``duration`` seconds; the other arm holds."""
        p0, q0, j0 = self.target[arm]
        p1 = p0 if pos is None else np.asarray(pos, dtype=float)
        q1 = q0 if quat is None else np.asarray(quat, dtype=float)
        j1 = j0 if jaw is None else float(jaw)
        n = max(1, round(duration / self.world.config.timestep))
        for k in range(1, n + 1):
            s = min_jerk(k / n)
            self.world.set_tip_target(arm, p0 + (p1 - p0) * s, slerp(q0, q1, s))
            self.world.set_jaw(arm, j0 + (j1 - j0) * s)
            self._step()
        self.target[arm] = (p1.copy(), q1.copy(), j1)

    def hold(self, duration: float) -> None:
        """Keep every target and step for ``duration`` seconds."""
        n = max(1, round(duration / self.world.config.timestep))
        for _ in range(n):
            self._step()

    def _step(self) -> None:
        self.world.step()
        if self.observer is not None:
            self.observer(self.world)


# -- task primitives: a perfect, undelayed operator acting directly on the slave -------------------

APPROACH_HEIGHT = 0.012  # above the grasp pose before descending [m]
JAW_OPEN = 0.22  # narrow enough to fit between ring and peg [rad]
JAW_RELEASE = 0.25  # just past the grasp assist's release: the inner jaw barely moves [rad]
JAW_CLOSED = -0.3  # squeeze [rad]


def grasp(script: Script, arm: str, ring: str) -> np.ndarray:
    """Hover over the ring's grasp point at the arm's side, descend, close; return the grasp tip."""
    from telescale.task import grasp_point, grasp_pose

    point, radial = grasp_point(script.world.ring_points(ring), arm)
    tip, quat = grasp_pose(point, radial)
    script.move(arm, tip + [0.0, 0.0, APPROACH_HEIGHT], quat, jaw=JAW_OPEN, duration=0.8)
    script.move(arm, tip, duration=0.5)
    script.move(arm, jaw=JAW_CLOSED, duration=0.3)
    return tip


def pick(script: Script, arm: str, ring: str, lift: float = 0.03) -> None:
    """Grasp ``ring`` at the arm's side (from above, tilted) and lift it by ``lift`` metres."""
    tip = grasp(script, arm, ring)
    script.move(arm, tip + [0.0, 0.0, lift], duration=0.8)


def handoff(script: Script, giver: str, taker: str, ring: str, where: np.ndarray) -> None:
    """Carry the ring held by ``giver`` to ``where`` (its centre), let ``taker`` grasp it there and
    release it from ``giver``."""
    w = script.world
    centre = w.ring_points(ring).mean(axis=0)
    tip = script.target[giver][0]
    script.move(giver, tip + (np.asarray(where) - centre), duration=1.0)
    script.hold(0.3)
    grasp(script, taker, ring)
    script.move(giver, jaw=JAW_OPEN, duration=0.3)
    retreat = script.target[giver][0] + [0.0, -0.01, 0.015]
    script.move(giver, retreat, duration=0.6)


def place(script: Script, arm: str, ring: str, peg: str, drop_height: float = 0.008) -> None:
    """Carry the held ring over ``peg``, lower it until its centre is ``drop_height`` above the
    board (threaded), release it and retreat upward."""
    from telescale import board as B

    w = script.world
    px, py = B.PEG_XY[peg]
    for z in (B.PEG_HEIGHT + 0.008, drop_height):
        centre = w.ring_points(ring).mean(axis=0)
        tip = script.target[arm][0]
        script.move(arm, tip + (np.array([px, py, z]) - centre), duration=1.0 if z > 0.01 else 0.8)
        script.hold(0.2)
    script.move(arm, jaw=JAW_RELEASE, duration=0.3)
    tip = script.target[arm][0]
    away = tip[:2] - np.array([px, py])
    away = 0.002 * away / np.linalg.norm(away)
    script.move(arm, tip + [away[0], away[1], 0.0], duration=0.3)  # back off the peg, then up
    script.move(arm, tip + [away[0], away[1], 0.02], duration=0.6)
