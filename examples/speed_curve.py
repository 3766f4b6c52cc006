"""Two scaling policies written outside telescale, as a researcher brings them.

``SigmoidSpeedScaling`` (master side): a pointer-acceleration style transfer function, the gain
rising smoothly from ``low`` for slow, precise hand motion to ``high`` for fast transport moves
(cf. Casiez, Vogel, Balakrishnan & Cockburn 2008 on pointer acceleration). ``PegProximitySlowdown``
(slave side): the tool slows linearly to ``min_scale`` within ``radius`` of the nearest peg top.

Run one in a trial, a study, the tuner or the Gym environment::

    telescale trial --policy examples.speed_curve:SigmoidSpeedScaling --delay 750
    telescale study --scenarios c=0.2 "examples.speed_curve:SigmoidSpeedScaling(high=0.3)" ...
    telescale tune --policy examples.speed_curve:SigmoidSpeedScaling --delay 750 ...
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from telescale.board import peg_tops

PEG_TOPS = np.asarray(peg_tops())  # the pegs' top centres on the board [m]


@dataclass(frozen=True, kw_only=True)
class SigmoidSpeedScaling:
    """scale_m = low + (high - low) / (1 + exp(-(speed - v_mid) / width)), speed in m/s."""

    low: float = field(default=0.1, metadata={"bounds": (0.03, 0.3)})
    high: float = field(default=0.3, metadata={"bounds": (0.1, 0.6)})
    v_mid: float = field(default=0.05, metadata={"bounds": (0.005, 0.2)})
    width: float = 0.015

    side: ClassVar[str] = "master"
    speed_dependent: ClassVar[bool] = True

    def __post_init__(self) -> None:
        if not (self.low > 0 and self.high > 0 and self.v_mid > 0 and self.width > 0):
            raise ValueError("expected low, high, v_mid and width > 0")

    def scale_at(self, speed: float) -> float:
        z = max(-50.0, min(50.0, (speed - self.v_mid) / self.width))
        return self.low + (self.high - self.low) / (1.0 + math.exp(-z))

    def scale_at_many(self, speeds: np.ndarray) -> np.ndarray:
        return np.array([self.scale_at(float(v)) for v in speeds])


@dataclass(frozen=True, kw_only=True)
class PegProximitySlowdown:
    """scale_s = max_scale, falling linearly to min_scale within ``radius`` of a peg top."""

    radius: float = field(default=0.02, metadata={"bounds": (0.005, 0.05)})
    min_scale: float = field(default=0.5, metadata={"bounds": (0.2, 1.0)})
    max_scale: float = 1.0

    side: ClassVar[str] = "slave"
    needs_other: ClassVar[bool] = False

    def scale_at(self, point: np.ndarray) -> float:
        d = float(np.min(np.linalg.norm(PEG_TOPS - np.asarray(point), axis=1)))
        f = min(d / self.radius, 1.0)
        return self.min_scale + (self.max_scale - self.min_scale) * f

    def scale_at_many(self, points: np.ndarray) -> np.ndarray:
        return np.array([self.scale_at(p) for p in np.asarray(points)])
