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
        return q / np.array([math.sqrt(r.dot(r)) for r in q])[:, None]  # as slerp, row by row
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

    Evaluated at any time t, so it is deterministic whatever the sampling; consecutive samples at a
    fixed step advance rotating phasors instead of recomputing every sine (renormalised every 1000
    samples). :meth:`at_many` advances them over a span of samples at once, with the same
    multiplications in the same order, so the same bits as sample by sample.
    """

    def __init__(self, rms: float, rng: np.random.Generator, components: int = 4) -> None:
        self.freq = rng.uniform(8.0, 12.0, size=(components, 3))
        self.phase = rng.uniform(0.0, 2 * math.pi, size=(components, 3))
        amp = rng.uniform(0.5, 1.0, size=(components, 3))
        # RMS of a sum of sinusoids = sqrt(sum(a^2) / 2) per axis; scale the 3-D RMS to `rms`.
        per_axis = np.sqrt(np.sum(amp**2, axis=0) / 2.0)
        self.amp = amp / per_axis * (rms / math.sqrt(3.0)) if rms > 0 else amp * 0.0
        self._omega = 2 * math.pi * self.freq
        self._t: float | None = None
        self._dt = 0.0
        self._z = np.zeros_like(self.freq, dtype=complex)
        self._step = np.ones_like(self._z)

    def _steps_on(self, t: float) -> bool:
        return self._t is not None and abs((t - self._t) - self._dt) < 1e-12 and self._dt > 0

    def at(self, t: float) -> np.ndarray:
        """Tremor displacement (3,) at time t."""
        if self._steps_on(t):
            self._z *= self._step
            self._t = t
            if round(t / self._dt) % 1000 == 0:  # renormalise against round-off drift
                self._z = np.exp(1j * (self._omega * t + self.phase))
        else:
            if self._t is not None and t > self._t:
                self._dt = t - self._t
                self._step = np.exp(1j * self._omega * self._dt)
            self._z = np.exp(1j * (self._omega * t + self.phase))
            self._t = t
        return np.add.reduce(self.amp * self._z.imag, axis=0)  # np.sum without its wrapper

    def at_many(self, t: np.ndarray) -> np.ndarray:
        """:meth:`at` at each time of t (n,) in turn: (n, 3)."""
        tl = t.tolist()
        out = np.empty((len(tl), 3))
        i = 0
        while i < len(tl):
            if not self._steps_on(tl[i]):
                out[i] = self.at(tl[i])
                i += 1
                continue
            # A run of steps up to (and including) the next renormalisation or the end.
            j = i
            while j < len(tl):
                if j > i and abs((tl[j] - tl[j - 1]) - self._dt) >= 1e-12:
                    break
                j += 1
                if round(tl[j - 1] / self._dt) % 1000 == 0:
                    break
            n = j - i
            zs = np.empty((n, *self._z.shape), dtype=complex)
            z, step = self._z, self._step
            for k in range(n):  # z *= step in turn (a ufunc accumulate rounds differently)
                z = z * step
                zs[k] = z
            last = tl[j - 1]
            if round(last / self._dt) % 1000 == 0:
                zs[-1] = np.exp(1j * (self._omega * last + self.phase))
            self._z, self._t = zs[-1].copy(), last
            out[i:j] = np.add.reduce(self.amp[None] * zs.imag, axis=1)
            i = j
        return out
