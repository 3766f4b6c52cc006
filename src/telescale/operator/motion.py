"""Hand motion primitives: minimum-jerk submovements and physiological tremor."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "MIN_JERK_PEAK",
    "MIN_JERK_SQ",
    "Submovement",
    "Tremor",
    "min_jerk",
    "min_jerk_many",
    "slerp",
    "slerp_many",
]

MIN_JERK_PEAK = 1.875  # peak speed of a minimum-jerk move = 1.875 * distance / duration
MIN_JERK_SQ = 900.0 / 630.0  # integral of the normalised speed squared (= 10/7)


def min_jerk(s: float) -> float:
    """Minimum-jerk position profile 10 s^3 - 15 s^4 + 6 s^5 on [0, 1]."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def min_jerk_many(s: np.ndarray) -> np.ndarray:
    """:func:`min_jerk` of every element (the same arithmetic, so the same bits)."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def slerp_many(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """:func:`slerp` at every progress of s (n,): (n, 4). Sines come from ``math`` (the
    platform's libm), one per sample, like the scalar form."""
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    dot = float(q0 @ q1)
    if dot < 0:
        q1, dot = -q1, -dot
    s = np.asarray(s, dtype=float)
    if dot > 0.9995:
        q = q0[None] + s[:, None] * (q1 - q0)[None]
        return q / np.sqrt(q[:, 0] * q[:, 0] + q[:, 1] * q[:, 1] + q[:, 2] * q[:, 2] + q[:, 3] * q[:, 3])[:, None]
    th = math.acos(dot)
    a = np.array([math.sin((1 - v) * th) for v in s.tolist()])
    b = np.array([math.sin(v * th) for v in s.tolist()])
    return (a[:, None] * q0[None] + b[:, None] * q1[None]) / math.sin(th)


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

    def at_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`at` at every time of t (n,): positions (n, 3), jaws (n,), progress (n,)."""
        if self.duration > 0:
            s = min_jerk_many((t - self.t0) / self.duration)
        else:
            s = np.ones(len(t))
        return (
            self.p0[None] + self._dp[None] * s[:, None],
            self.jaw0 + (self.jaw1 - self.jaw0) * s,
            s,
        )


class Tremor:
    """Physiological tremor: a sum of sinusoids between 8 and 12 Hz per axis with a given RMS [m].

    Evaluated at any time t, so it is deterministic whatever the sampling. Samples on a fixed grid
    t = k dt (the control loop's) are evaluated ``BLOCK`` at a time by the angle-addition formula
    from sines and cosines of ``math`` (libm), with plain IEEE arithmetic in between, so a block
    costs a few array operations and gives the same bits on every machine with the same libm.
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
        self._cos_sin: tuple[np.ndarray, np.ndarray] | None = None  # of omega j dt, j < BLOCK

    def _direct(self, t: float) -> np.ndarray:
        """Tremor (3,) at one time, each sine from libm."""
        out = np.zeros(3)
        for i in range(self.freq.shape[0]):
            for j in range(3):
                out[j] += self.amp[i, j] * math.sin(self._omega[i, j] * t + self.phase[i, j])
        return out

    def _fill(self, k: int) -> None:
        """Evaluate the block of samples k .. k + BLOCK - 1."""
        if self._cos_sin is None:
            w = [float(v) for v in self._omega.ravel()]
            steps = [j * self._dt for j in range(self.BLOCK)]
            c = np.array([[math.cos(om * x) for om in w] for x in steps])
            s = np.array([[math.sin(om * x) for om in w] for x in steps])
            self._cos_sin = (c, s)
        c, s = self._cos_sin
        t0 = k * self._dt
        ang = [float(v) for v in (self._omega * t0 + self.phase).ravel()]
        sa = np.array([math.sin(a) for a in ang])
        ca = np.array([math.cos(a) for a in ang])
        terms = (sa[None] * c + ca[None] * s) * self.amp.ravel()[None]  # (BLOCK, comps * 3)
        terms = terms.reshape(self.BLOCK, -1, 3)
        total = terms[:, 0]
        for i in range(1, terms.shape[1]):
            total = total + terms[:, i]
        self._k0, self._block = k, total

    def at(self, t: float) -> np.ndarray:
        """Tremor displacement (3,) at time t."""
        last, self._t = self._t, t
        if self._dt == 0.0:
            if last is not None and t > last:
                self._dt = t - last
            return self._direct(t)
        k = round(t / self._dt)
        if abs(k * self._dt - t) > 1e-9 * max(1.0, abs(t)):
            return self._direct(t)  # off the sampling grid
        i = k - self._k0
        if self._block is None or not 0 <= i < self.BLOCK:
            self._fill(k)
            i = 0
        return self._block[i]

    def at_many(self, t: np.ndarray) -> np.ndarray:
        """:meth:`at` at consecutive times t (n,): (n, 3)."""
        if len(t) == 0:
            return np.zeros((0, 3))
        if self._dt == 0.0 or len(t) < 2:
            return np.array([self.at(float(v)) for v in t.tolist()])
        k0 = round(float(t[0]) / self._dt)
        if abs(k0 * self._dt - float(t[0])) > 1e-9 * max(1.0, abs(float(t[0]))) or abs(
            (float(t[-1]) - float(t[0])) - (len(t) - 1) * self._dt
        ) > 1e-9 * max(1.0, abs(float(t[-1]))):
            return np.array([self.at(float(v)) for v in t.tolist()])
        self._t = float(t[-1])
        out = []
        k, n = k0, len(t)
        while n > 0:
            i = k - self._k0
            if self._block is None or not 0 <= i < self.BLOCK:
                self._fill(k)
                i = 0
            take = min(n, self.BLOCK - i)
            out.append(self._block[i : i + take])
            k, n = k + take, n - take
        return out[0] if len(out) == 1 else np.concatenate(out)
