"""Hand motion primitives: minimum-jerk submovements and physiological tremor."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MIN_JERK_PEAK", "MIN_JERK_SQ", "Submovement", "Tremor", "min_jerk", "slerp"]

MIN_JERK_PEAK = 1.875  # peak speed of a minimum-jerk move = 1.875 * distance / duration
MIN_JERK_SQ = 900.0 / 630.0  # integral of the normalised speed squared (= 10/7)


def min_jerk(s: float) -> float:
    """Minimum-jerk position profile 10 s^3 - 15 s^4 + 6 s^5 on [0, 1]."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Spherical interpolation between unit quaternions (w, x, y, z), s in [0, 1]."""
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    dot = float(q0 @ q1)
    if dot < 0:
        q1, dot = -q1, -dot
    if dot > 0.9995:
        q = q0 + s * (q1 - q0)
        return q / math.sqrt(q.dot(q))  # np.linalg.norm's own arithmetic, without its overhead
    th = math.acos(dot)
    return (math.sin((1 - s) * th) * q0 + math.sin(s * th) * q1) / math.sin(th)


@dataclass
class Submovement:
    """A minimum-jerk hand move from p0 to p1 over [t0, t0 + duration] (with jaw and clutch)."""

    t0: float
    duration: float
    p0: np.ndarray
    p1: np.ndarray
    jaw0: float
    jaw1: float
    clutch: bool = False

    def __post_init__(self) -> None:
        self._dp = self.p1 - self.p0

    @property
    def t1(self) -> float:
        """End time [s]."""
        return self.t0 + self.duration

    def at(self, t: float) -> tuple[np.ndarray, float, float]:
        """(position, jaw, progress s in [0, 1]) at time t."""
        s = min_jerk((t - self.t0) / self.duration) if self.duration > 0 else 1.0
        return self.p0 + self._dp * s, self.jaw0 + (self.jaw1 - self.jaw0) * s, s


class Tremor:
    """Physiological tremor: a sum of sinusoids between 8 and 12 Hz per axis with a given RMS [m].

    Evaluated at any time t, so it is deterministic whatever the sampling. Samples at a fixed step
    (the control loop's) are evaluated a block of ``BLOCK`` at a time, each sine computed directly
    (no accumulated phasor round-off); a time off that grid is evaluated on its own.
    """

    BLOCK = 512

    def __init__(self, rms: float, rng: np.random.Generator, components: int = 4) -> None:
        self.freq = rng.uniform(8.0, 12.0, size=(components, 3))
        self.phase = rng.uniform(0.0, 2 * math.pi, size=(components, 3))
        amp = rng.uniform(0.5, 1.0, size=(components, 3))
        # RMS of a sum of sinusoids = sqrt(sum(a^2) / 2) per axis; scale the 3-D RMS to `rms`.
        per_axis = np.sqrt(np.sum(amp**2, axis=0) / 2.0)
        self.amp = amp / per_axis * (rms / math.sqrt(3.0)) if rms > 0 else amp * 0.0
        self._omega = 2 * math.pi * self.freq
        self._t: float | None = None  # the last time asked for
        self._dt = 0.0  # the sampling step, once two consecutive times have shown it
        self._k0 = 0  # the block covers sample indices k0 .. k0 + BLOCK - 1 of t = k dt
        self._block: np.ndarray | None = None

    def _eval(self, t: np.ndarray) -> np.ndarray:
        """Tremor at the times t (n,): (n, 3)."""
        arg = self._omega[None] * t[:, None, None] + self.phase[None]
        return np.add.reduce(self.amp[None] * np.sin(arg), axis=1)

    def at(self, t: float) -> np.ndarray:
        """Tremor displacement (3,) at time t."""
        last, self._t = self._t, t
        if self._dt == 0.0:
            if last is not None and t > last:
                self._dt = t - last
            return self._eval(np.array([t]))[0]
        k = round(t / self._dt)
        if abs(k * self._dt - t) > 1e-9 * max(1.0, abs(t)):
            return self._eval(np.array([t]))[0]  # off the sampling grid
        i = k - self._k0
        if self._block is None or not 0 <= i < self.BLOCK:
            self._k0, i = k, 0
            self._block = self._eval(np.arange(k, k + self.BLOCK) * self._dt)
        return self._block[i]
