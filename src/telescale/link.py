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
A :class:`~telescale.channel.ChannelModel` with jitter or loss replaces these two queues by packet
channels (:class:`~telescale.channel.CommandChannel` with the slave's watchdog,
:class:`~telescale.channel.FeedbackChannel`), with the same interfaces.
"""

from __future__ import annotations

from collections import deque
from typing import Generic, TypeVar

import numpy as np

from telescale.channel import (
    ChannelModel,
    CommandChannel,
    FeedbackChannel,
    command_counts,
    command_schedule,
)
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

    def push(self, frame: F, tick: int | None = None) -> None:
        """A frame was captured (at ``tick``, unused here): it enters the link, the oldest in
        flight reaches the operator."""
        self._q.append(frame)
        self.captured += 1

    def seen(self, ahead: int = 0) -> F:
        """What the operator sees now (``ahead=0``), or after ``ahead`` more captures (<= lag):
        frames already in flight, so known now."""
        return self._q[ahead]

    def newest(self) -> F:
        """The frame captured last (the live scene at its capture)."""
        return self._q[-1]

    @property
    def shown_index(self) -> int:
        """The index (from 0, the first frame) of the frame the operator sees now."""
        return max(0, self.captured - 1 - self.lag)


class Link:
    """Both directions of the channel for a round trip ``delay_s`` [s].

    Args:
        delay_s: round-trip delay d [s].
        rate_hz: control rate of the command channel [Hz].
        camera_fps: frame rate of the camera feedback [Hz].
        channel: jitter and loss of the network (default: the ideal link).
    """

    def __init__(
        self,
        delay_s: float,
        rate_hz: float,
        camera_fps: float,
        channel: ChannelModel | None = None,
    ) -> None:
        self.delay_s = float(delay_s)
        self.rate_hz = float(rate_hz)
        self.camera_fps = float(camera_fps)
        self.command_samples = one_way_samples(delay_s, rate_hz)
        self.frame_lag = one_way_samples(delay_s, camera_fps)
        self.channel = ChannelModel() if channel is None else channel
        require(isinstance(self.channel, ChannelModel), "channel", channel, "a ChannelModel")
        self.frames: FrameQueue | FeedbackChannel | None = None
        self._applied: np.ndarray | None = None
        self._arrive: np.ndarray | None = None
        self._seed = 0
        self._horizon = 0

    @property
    def ideal(self) -> bool:
        """True for fixed delays without jitter or loss."""
        return self.channel.ideal

    def open(self, seed: int, horizon: int) -> None:
        """Start a run of at most ``horizon`` ticks: draw the network's fate of every command
        packet from ``seed`` (nothing to draw for the ideal link)."""
        self._seed = int(seed)
        self._horizon = int(horizon)
        if self.ideal:
            return
        self._applied, self._arrive = command_schedule(
            self.channel, self._seed, int(horizon), self.command_samples, self.rate_hz
        )

    def command_channel(self, initial: np.ndarray) -> DelayLine | CommandChannel:
        """A fresh command queue for one arm, holding ``initial`` until the first command
        arrives (the slave stays where it is)."""
        if self.ideal:
            return DelayLine(self.command_samples, initial)
        if self._applied is None:
            raise RuntimeError("Link.open(seed, horizon) before the command channels")
        return CommandChannel(self._applied, self.command_samples, initial)

    def open_feedback(self, first: F, dt: float | None = None) -> FrameQueue[F] | FeedbackChannel:
        """Start the feedback direction with the first frame; return its queue. ``dt``: the
        control period [s], which a packet channel delivers on."""
        if self.ideal:
            self.frames = FrameQueue(self.frame_lag, first)
        else:
            dt = 1.0 / self.rate_hz if dt is None else dt
            self.frames = FeedbackChannel(
                self.channel,
                self._seed,
                self.frame_lag,
                self.camera_fps,
                dt,
                first,
                horizon_s=self._horizon * dt,
            )
        return self.frames

    def stats(self, ticks: int) -> dict:
        """What the network did in the first ``ticks`` ticks: per direction, packets sent, lost,
        stale (dropped as older than one already applied or shown), and for commands the
        watchdog's holds (:func:`~telescale.channel.command_counts`). Empty for the ideal link."""
        if self.ideal or self._applied is None:
            return {}
        frames = dict(self.frames.counts) if isinstance(self.frames, FeedbackChannel) else {}
        commands = command_counts(
            self._applied, self._arrive, ticks, self.command_samples, self.rate_hz
        )
        return {"commands": commands, "frames": frames}
