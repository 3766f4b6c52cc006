"""Imperfect networks in both directions of the link: jitter, bursty loss, reordering, a watchdog.

The ideal link (:mod:`telescale.link`) delivers every command ``h = round(d f / 2)`` ticks and every
camera frame ``round(d fps / 2)`` frames after it was sent. A :class:`ChannelModel` with jitter or
loss replaces both queues by packet channels:

- **delay with jitter**: each packet's one-way delay is the ideal one plus ``jitter_s`` times a
  standard normal variate clipped to +-3 (a packet never arrives before it was sent). The variates
  form a stationary Gauss-Markov (AR(1)) process with correlation time ``jitter_corr_s``: 0 draws
  every packet's delay independently, the worst case, and queueing delay on real paths varies
  over tens of milliseconds or more. Commands go 1 ms apart, so jitter that changes faster than
  that **reorders** them (the paper cites a satellite link of 560.7 +- 16.5 ms);
- **bursty loss** (Gilbert 1960; Elliott 1963): a two-state Markov chain per direction, one step
  per packet; every packet sent in the *bad* state is lost, none in the *good* one. ``loss`` is the
  long-run fraction lost and ``burst_s`` the mean length of a bad spell in seconds, the same in
  both directions whatever their packet rates. ``burst_s`` shorter than one packet period gives
  independent (Bernoulli) losses;
- **the slave's watchdog** (commands): at each tick the slave applies the newest command that has
  arrived, *newest by sequence number*. A late packet older than one already applied is dropped
  (never applied after a newer one); while nothing newer arrives, through a loss burst, the slave
  holds the last command it applied. The safety filter after the chain then limits how fast the tip
  may catch up when commands return (``SafetyLimits.max_tip_speed``);
- **the operator's display** (frames): the newest frame that has arrived stays on screen; a lost
  or overtaken frame leaves the last image.

Draws come from generators seeded by the trial seed and the direction, so a trial is reproducible
bit for bit; the ideal channel draws nothing and leaves every result as it was.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import asdict, dataclass
from typing import Generic, TypeVar

import numpy as np

from telescale.errors import as_vector, require

__all__ = [
    "BOUNDS",
    "ChannelModel",
    "CommandChannel",
    "FeedbackChannel",
    "command_counts",
    "command_schedule",
]

F = TypeVar("F")
CLIP = 3.0  # jitter draws are clipped to +-CLIP standard deviations
_COMMANDS, _FRAMES = 0x434D44, 0x46524D  # stream ids of the two directions' generators
# Upper bounds of a ChannelModel's fields (each >= 0); the CLI states them in its own units.
BOUNDS = {"jitter_s": 1.0, "loss": 0.5, "burst_s": 10.0, "jitter_corr_s": 10.0}


@dataclass(frozen=True, kw_only=True)
class ChannelModel:
    """Imperfections of the network, the same model in both directions.

    Attributes:
        jitter_s: standard deviation of the one-way delay about its ideal value [s] (<= 1 s).
        loss: long-run fraction of packets lost, in [0, 0.5].
        burst_s: mean length of a loss burst [s] (0: independent losses).
        jitter_corr_s: correlation time of the jitter [s] (0: independent per packet).
    """

    jitter_s: float = 0.0
    loss: float = 0.0
    burst_s: float = 0.0
    jitter_corr_s: float = 0.0

    def __post_init__(self) -> None:
        for name, hi in BOUNDS.items():
            v = getattr(self, name)
            ok = isinstance(v, int | float) and math.isfinite(v) and 0 <= v <= hi
            require(ok, name, v, f"a number in [0, {hi:g}]")

    @property
    def ideal(self) -> bool:
        """True when every packet arrives, each exactly its ideal delay after it was sent."""
        return self.jitter_s == 0 and self.loss == 0

    def to_dict(self) -> dict:
        """A JSON-ready dict (the CLI's milliseconds too)."""
        return {**asdict(self), "jitter_ms": self.jitter_s * 1000.0}

    # -- draws ------------------------------------------------------------------------------------

    def lost(self, rng: np.random.Generator, count: int, rate_hz: float) -> np.ndarray:
        """Which of ``count`` consecutive packets, sent at ``rate_hz``, are lost (bool)."""
        if self.loss == 0:
            return np.zeros(count, dtype=bool)
        burst = self.burst_s * rate_hz  # mean bad spell, packets
        if burst <= 1.0:
            return rng.random(count) < self.loss
        r = 1.0 / burst  # bad -> good per packet
        p = r * self.loss / (1.0 - self.loss)  # good -> bad per packet
        out = np.zeros(count, dtype=bool)
        bad = bool(rng.random() < self.loss)  # the chain starts in its stationary law
        i = 0
        while i < count:
            # Spells alternate; their lengths are geometric (good: p, bad: r). In batches.
            good_spells, bad_spells = rng.geometric(p, size=32), rng.geometric(r, size=32)
            for g, b in zip(good_spells, bad_spells, strict=True):
                first, second = (b, g) if bad else (g, b)
                if bad:
                    out[i : i + first] = True
                else:
                    out[i + first : i + first + second] = True
                i += int(first + second)
                if i >= count:
                    break
        return out

    def jitter(self, rng: np.random.Generator, count: int, rate_hz: float) -> np.ndarray:
        """Per-packet delay offsets [s] about the ideal delay, for packets sent at ``rate_hz``."""
        if self.jitter_s == 0:
            return np.zeros(count)
        z = rng.standard_normal(count)
        if self.jitter_corr_s > 0 and count > 1:
            from scipy.signal import lfilter

            a = math.exp(-1.0 / (self.jitter_corr_s * rate_hz))
            tail = lfilter([math.sqrt(1.0 - a * a)], [1.0, -a], z[1:], zi=[a * z[0]])[0]
            z = np.concatenate([z[:1], tail])
        return self.jitter_s * np.clip(z, -CLIP, CLIP)


def _rng(seed: int, stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), stream]))


def command_schedule(
    model: ChannelModel, seed: int, count: int, samples: int, rate_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """The watchdog's decisions for ``count`` ticks of commands sent one per tick, ``samples``
    ticks of ideal one-way delay.

    Returns ``applied`` (count,): the sequence number (send tick, from 0) of the command the slave
    applies at each tick, -1 before any has arrived; and ``arrive`` (count,): each packet's arrival
    tick (-1: lost). Both arms' commands travel in the same packet, so one schedule serves both.
    """
    rng = _rng(seed, _COMMANDS)
    lost = model.lost(rng, count, rate_hz)
    offset = np.floor(model.jitter(rng, count, rate_hz) * rate_hz + 0.5).astype(np.int64)
    send = np.arange(count, dtype=np.int64)
    arrive = send + np.maximum(samples + offset, 0)
    arrive[lost] = -1
    ok = (arrive >= 0) & (arrive < count)
    newest = np.full(count, -1, dtype=np.int64)
    np.maximum.at(newest, arrive[ok], send[ok])
    return np.maximum.accumulate(newest), arrive


def command_counts(
    applied: np.ndarray, arrive: np.ndarray, ticks: int, samples: int, rate_hz: float
) -> dict:
    """What the command direction did in its first ``ticks`` ticks: packets ``sent``, ``lost``,
    ``stale`` (arrived after a newer one had been applied: dropped by the watchdog), ``reordered``
    (arrived after a newer one had arrived), the ticks the slave was ``held`` behind what the
    ideal link would have applied, and the ``longest_hold_ms`` the slave kept one command."""
    applied, arrive = applied[:ticks], arrive[:ticks]
    send = np.arange(len(arrive))
    ok = (arrive >= 0) & (arrive < ticks)
    stale = int(np.count_nonzero(send[ok] < applied[arrive[ok]]))
    order = np.lexsort((send[ok], arrive[ok]))  # by arrival, then sequence
    seq = send[ok][order]
    reordered = int(np.count_nonzero(seq < np.maximum.accumulate(seq))) if len(seq) else 0
    behind = applied < send - samples
    started = np.flatnonzero(applied >= 0)
    still = np.diff(applied[started[0] :]) == 0 if len(started) else np.zeros(0, dtype=bool)
    return {
        "sent": int(len(arrive)),
        "lost": int(np.count_nonzero(arrive < 0)),
        "stale": stale,
        "reordered": reordered,
        "held": int(np.count_nonzero(behind)),
        "longest_hold_ms": round(1000.0 * (_longest_run(still) + 1) / rate_hz, 3)
        if len(started)
        else 0.0,
    }


def _longest_run(mask: np.ndarray) -> int:
    """Length of the longest run of True in a bool array."""
    if not mask.any():
        return 0
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return int((edges[1::2] - edges[0::2]).max())


class CommandChannel:
    """One arm's command queue on a packet channel: the interface of
    :class:`~telescale.delay.DelayLine` (``push``, ``push_many``, ``samples``), with the slave's
    watchdog deciding what comes out (``applied`` from :func:`command_schedule`)."""

    __slots__ = ("samples", "_applied", "_buf", "_init", "_i")

    def __init__(self, applied: np.ndarray, samples: int, initial: np.ndarray) -> None:
        init = np.asarray(initial, dtype=float).ravel()
        as_vector("initial", init, init.size)
        self.samples = int(samples)  # the ideal delay, ticks
        self._applied = applied
        self._buf = np.empty((len(applied), init.size))
        self._init = init
        self._i = 0

    @property
    def dim(self) -> int:
        """Length of each command vector."""
        return self._init.size

    def push(self, x: np.ndarray) -> np.ndarray:
        """Send x at this tick; return what the slave applies at it (a new array)."""
        return self.push_many(np.asarray(x, dtype=float).reshape(1, -1))[0]

    def push_many(self, xs: np.ndarray) -> np.ndarray:
        """:meth:`push` each row of xs (n, dim) in turn; return what comes out (n, dim)."""
        xs = np.asarray(xs, dtype=float)
        i, n = self._i, len(xs)
        if i + n > len(self._applied):
            raise IndexError(
                f"command channel: {i + n} ticks sent past its horizon of {len(self._applied)}"
            )
        self._buf[i : i + n] = xs
        idx = self._applied[i : i + n]
        self._i = i + n
        out = self._buf[np.maximum(idx, 0)]
        out[idx < 0] = self._init
        return out


class FeedbackChannel(Generic[F]):
    """Camera frames on a packet channel: :class:`~telescale.link.FrameQueue`'s interface
    (``push``, ``seen``, ``newest``, ``captured``) plus delivery at any tick.

    Frame ``j`` is due on the operator's screen when frame ``j + lag`` is captured, as on the ideal
    link, plus its jitter; it shows from the first tick at or after that time, unless it is lost or
    a newer frame is already showing.
    """

    def __init__(
        self,
        model: ChannelModel,
        seed: int,
        lag: int,
        fps: float,
        dt: float,
        first: F,
        horizon_s: float,
    ) -> None:
        self.model, self.lag, self.fps, self.dt = model, int(lag), float(fps), float(dt)
        self._rng = _rng(seed, _FRAMES)
        count = int(math.ceil(horizon_s * self.fps)) + 2  # every frame the run can capture
        self._lost = model.lost(self._rng, count, self.fps)
        self._jit = model.jitter(self._rng, count, self.fps)
        self._heap: list[tuple[int, int, F]] = []  # (arrival tick, frame index, frame)
        self._shown, self._shown_j = first, 0
        self._newest = first
        self.captured = 1
        self.counts = {"sent": 0, "lost": 0, "stale": 0}

    def _draw(self, j: int) -> tuple[bool, float]:
        """Frame j's fate (lost, jitter [s]), drawn for the whole run at the start."""
        return bool(self._lost[j]), float(self._jit[j])

    def due_tick(self, j: int, jitter: float, captured_at: int) -> int:
        """The tick frame j shows at if it is not lost (not before its capture)."""
        t = (j + self.lag) / self.fps + jitter
        n = max(captured_at, int(math.floor((t - 1e-9) / self.dt)) - 1)
        while n * self.dt + 1e-9 < t:  # the camera's test for a frame's tick (env.frame_tick)
            n += 1
        return n

    def earliest(self, j: int, captured_at: int) -> int:
        """The earliest tick a frame j not yet captured (due at ``captured_at``) could show."""
        return self.due_tick(j, -CLIP * self.model.jitter_s, captured_at)

    def push(self, frame: F, tick: int) -> None:
        """Frame ``captured`` was captured at ``tick``: it enters the channel; deliver."""
        j = self.captured
        self.captured += 1
        self._newest = frame
        self.counts["sent"] += 1
        lost, jitter = self._draw(j)
        if lost:
            self.counts["lost"] += 1
        else:
            heapq.heappush(self._heap, (self.due_tick(j, jitter, tick), j, frame))
        self.deliver(tick)

    @property
    def next_arrival(self) -> float:
        """The tick of the next frame in flight to arrive (inf: none in flight)."""
        return self._heap[0][0] if self._heap else math.inf

    def deliver(self, tick: int) -> bool:
        """Show the newest frame that has arrived by ``tick``; True if the screen changed."""
        changed = False
        heap = self._heap
        while heap and heap[0][0] <= tick:
            _, j, frame = heapq.heappop(heap)
            if j > self._shown_j:
                self._shown, self._shown_j = frame, j
                changed = True
            else:
                self.counts["stale"] += 1
        return changed

    def seen(self) -> F:
        """What the operator sees now."""
        return self._shown

    def newest(self) -> F:
        """The frame captured last (the live scene at its capture)."""
        return self._newest

    @property
    def shown_index(self) -> int:
        """The index (from 0, the first frame) of the frame the operator sees now."""
        return self._shown_j

    def in_flight(self, after: int, before: int) -> list[tuple[int, F]]:
        """What the screen changes to at ticks in (after, before): [(tick, frame)], from the
        frames already in flight (their fate is drawn when they are sent, so known now). ``after``
        is the current tick, through which every frame due has been delivered."""
        out, shown = [], self._shown_j
        for tick, j, frame in sorted(self._heap):
            if tick >= before:
                break
            if j > shown:
                out.append((tick, frame))
                shown = j
        return out
