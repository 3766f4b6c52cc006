"""The communication link between the master console and the slave: both directions, one delay.

A round trip of ``d`` seconds is split evenly (Richter, Orosco, Yip, Sec. III):

- **commands** (master -> slave): per arm, a bounded in-flight queue of
  ``h = round(d * rate / 2)`` control samples (a :class:`~telescale.delay.DelayLine`); the slave
  applies at tick ``n`` what the master side sent at tick ``n - h``;
- **camera frames** (slave -> operator): a bounded in-flight queue of the last
  ``h_fb + 1 = round(d * fps / 2) + 1`` frames; the operator sees the oldest, captured ``h_fb``
  frames ago (at 750 ms and 30 FPS: 11 frames, 367 ms).

The link is the one place that knows the delay: the environment asks it for the command channels
and for what the operator sees; the operator's own sense of the delay is the link's round trip.
Channels with jitter or loss replace these two queues.
"""

from __future__ import annotations

from collections import deque
from typing import Generic, TypeVar

import numpy as np

from telescale.delay import DelayLine, one_way_samples
from telescale.errors import require

__all__ = ["FrameQueue", "Link"]

F = TypeVar("F")


class FrameQueue(Generic[F]):
    """Camera frames in flight to the operator: the last ``lag + 1`` captured, oldest first.

    Before ``lag`` frames have been captured since the first, the first stands in for the
    missing ones (the operator sees the scene as it was when teleoperation began).
    """

    def __init__(self, lag: int, first: F) -> None:
        require(isinstance(lag, int) and lag >= 0, "lag", lag, "an integer >= 0")
        self.lag = lag
        self._q: deque[F] = deque([first] * (lag + 1), maxlen=lag + 1)
        self.captured = 1  # frames captured so far, the first included

    def push(self, frame: F) -> None:
        """A frame was captured: it enters the link, the oldest in flight reaches the operator."""
        self._q.append(frame)
        self.captured += 1

    def seen(self, ahead: int = 0) -> F:
        """What the operator sees now (``ahead=0``), or after ``ahead`` more captures (<= lag):
        frames already in flight, so known now."""
        return self._q[ahead]

    def newest(self) -> F:
        """The frame captured last (the live scene at its capture)."""
        return self._q[-1]


class Link:
    """Both directions of the channel for a round trip ``delay_s`` [s].

    Args:
        delay_s: round-trip delay d [s].
        rate_hz: control rate of the command channel [Hz].
        camera_fps: frame rate of the camera feedback [Hz].
    """

    def __init__(self, delay_s: float, rate_hz: float, camera_fps: float) -> None:
        self.delay_s = float(delay_s)
        self.command_samples = one_way_samples(delay_s, rate_hz)
        self.frame_lag = one_way_samples(delay_s, camera_fps)
        self.frames: FrameQueue | None = None

    def command_channel(self, initial: np.ndarray) -> DelayLine:
        """A fresh command queue for one arm, holding ``initial`` until the first command
        arrives (the slave stays where it is)."""
        return DelayLine(self.command_samples, initial)

    def open_feedback(self, first: F) -> FrameQueue[F]:
        """Start the feedback direction with the first frame; return its queue."""
        self.frames = FrameQueue(self.frame_lag, first)
        return self.frames
