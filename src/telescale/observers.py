"""Observers of a :class:`~telescale.env.TeleopEnv` run: the time-series log, a per-frame
callback (live rendering) and a progress display."""

from __future__ import annotations

import json
from collections.abc import Callable

import numpy as np

from telescale.env import Observer, Outcome, TeleopEnv

__all__ = ["FRAME_FIELDS", "LOG_FIELDS", "FrameCallback", "Progress", "TimeSeriesLog"]

LOG_FIELDS = (
    "t",
    "master_left",
    "master_right",
    "slave_target_left",
    "slave_target_right",
    "tip_left",
    "tip_right",
    "jaw_left",
    "jaw_right",
    "scale_left",
    "scale_right",
    "strain_front",
    "strain_back",
)

FRAME_FIELDS = ("frame_t", "frame_qpos", "frame_scale", "frame_errors", "frame_seen")


class TimeSeriesLog(Observer):
    """Fills ``log`` (a dict) with arrays: ``LOG_FIELDS`` at ``log_hz``, and at every camera frame
    ``FRAME_FIELDS``, enough to redraw it (see :class:`telescale.render.StateLog`), and with a
    predictive display ``frame_ghost`` (frames, arms, 3); at the end also ``feedback_frames``
    (h_fb) and ``episodes`` (JSON)."""

    def __init__(self, log: dict) -> None:
        self.log = log
        self.rows: dict[str, list] = {k: [] for k in LOG_FIELDS + FRAME_FIELDS}

    def on_reset(self, env: TeleopEnv) -> None:
        self.rows = {k: [] for k in LOG_FIELDS + FRAME_FIELDS}
        self._frame_row(env)

    def on_frame(self, env: TeleopEnv) -> None:
        self._frame_row(env)

    def _frame_row(self, env: TeleopEnv) -> None:
        w, rows = env.world, self.rows
        scales = env.scales()
        rows["frame_t"].append(w.time)
        rows["frame_qpos"].append(w.data.qpos.copy())
        rows["frame_scale"].append([scales[a][0] * scales[a][1] for a in w.arm_names])
        rows["frame_errors"].append(env.scorer.weighted_error)
        rows["frame_seen"].append(env.frames.shown_index)  # on the operator's screen
        ghosts = env.ghosts()
        if ghosts is not None:  # a predictive display's ghost tips, drawn over the frame
            rows.setdefault("frame_ghost", []).append([ghosts[a] for a in w.arm_names])

    def on_log(self, env: TeleopEnv, k: int) -> None:
        w, rows, block = env.world, self.rows, env.block
        scales = env.scales()
        rows["t"].append(env.n * env.dt)
        for arm in w.arm_names:
            rows[f"master_{arm}"].append(np.array(block.commands[arm].position[k]))
            rows[f"slave_target_{arm}"].append(np.array(block.sent[arm][k]))  # as sent
            rows[f"tip_{arm}"].append(w.tip_pose(arm)[0])
            rows[f"jaw_{arm}"].append(w.jaw_angle(arm))
            sm, ss = scales[arm]
            rows[f"scale_{arm}"].append(sm * ss)
        rows["strain_front"].append(w.ring_strain("ring_front"))
        rows["strain_back"].append(w.ring_strain("ring_back"))

    def on_end(self, env: TeleopEnv, outcome: Outcome) -> None:
        for k, v in self.rows.items():
            self.log[k] = np.asarray(v)
        self.log["feedback_frames"] = np.asarray(env.link.frame_lag)
        self.log["episodes"] = np.asarray(json.dumps([e.to_dict() for e in outcome.episodes]))


class FrameCallback(Observer):
    """Calls ``hook(world, true percept, operator percept, frame index)`` at every camera frame
    after the first (for rendering while running)."""

    def __init__(self, hook: Callable[[object, object, object, int], None]) -> None:
        self.hook = hook

    def on_frame(self, env: TeleopEnv) -> None:
        f = env.frames
        self.hook(env.world, f.newest(), f.seen(), f.captured - 1)


class Progress(Observer):
    """Calls ``show(sim time, phase, errors so far)`` about once per simulated second; ``phase``
    is asked of a callable (the operator's)."""

    def __init__(self, show: Callable[[float, str, int], None], phase: Callable[[], str]) -> None:
        self.show, self.phase = show, phase
        self._last = -1.0

    def on_reset(self, env: TeleopEnv) -> None:
        self._last = -1.0

    def on_observe(self, env: TeleopEnv) -> None:
        t = env.n * env.dt
        if t - self._last >= 1.0:
            self._last = t
            self.show(t, self.phase(), env.scorer.weighted_error)
