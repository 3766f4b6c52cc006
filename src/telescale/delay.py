"""Fixed sample delay lines (Eq. 2): an in-flight queue of vectors in a preallocated ring buffer."""

from __future__ import annotations

import math

import numpy as np

from telescale.errors import as_vector, require, require_finite, require_positive

__all__ = ["DelayLine", "one_way_samples"]


def ms_to_s(ms: float) -> float:
    """Milliseconds, as people give delays, to the seconds everything inside works in: the one
    conversion, made where a delay enters (the command line, the study's and tuner's specs, the
    Gym environment's arguments)."""
    return ms / 1000.0


def one_way_samples(delay_s: float, rate_hz: float) -> int:
    """One-way delay in samples for a round trip ``delay_s`` [s] at ``rate_hz``: round(d * f / 2).

    Halves round up (750 ms at 30 FPS is 11.25 -> 11 frames; 25 ms at 1 kHz is 12.5 -> 13 samples).
    """
    require_finite("delay", delay_s, "a finite number of seconds >= 0")
    require(delay_s >= 0, "delay", delay_s, "a finite number of seconds >= 0")
    require_positive("rate_hz", rate_hz)
    return int(math.floor(delay_s * rate_hz / 2.0 + 0.5))


class DelayLine:
    """Delay a stream of fixed-size vectors by exactly ``samples`` steps, O(1) per sample.

    Until the first pushed sample comes out, :meth:`push` returns the initial value.
    """

    __slots__ = ("samples", "_buf", "_i")

    def __init__(self, samples: int, initial: np.ndarray) -> None:
        require(
            isinstance(samples, int | np.integer) and samples >= 0,
            "samples",
            samples,
            "an integer >= 0",
        )
        init = np.asarray(initial, dtype=float).ravel()
        as_vector("initial", init, init.size)
        self.samples = int(samples)
        self._buf = np.tile(init, (max(self.samples, 1), 1))
        self._i = 0

    @property
    def dim(self) -> int:
        """Length of each delayed vector."""
        return self._buf.shape[1]

    def push(self, x: np.ndarray) -> np.ndarray:
        """Insert x[n] and return x[n - samples] (a new array)."""
        if self.samples == 0:
            return np.array(x, dtype=float)
        i = self._i
        out = self._buf[i].copy()
        self._buf[i] = x
        self._i = i + 1 if i + 1 < self.samples else 0
        return out

    def push_many(self, xs: np.ndarray) -> np.ndarray:
        """:meth:`push` each row of xs (n, dim) in turn; return what comes out (n, dim)."""
        xs = np.asarray(xs, dtype=float)
        if self.samples == 0:
            return xs.copy()
        n, i = len(xs), self._i
        both = np.concatenate([self._buf[i:], self._buf[:i], xs])  # oldest first
        self._buf = both[n:].copy()  # the newest `samples`, oldest first
        self._i = 0
        return both[:n]

    def peek_oldest(self) -> np.ndarray:
        """Return the sample that the next push will emit, without pushing."""
        return self._buf[self._i].copy()
