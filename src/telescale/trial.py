"""One trial of the peg transfer: an operator driving a :class:`~telescale.env.TeleopEnv`.

The loop runs at ``rate_hz`` (one physics step per control step). The camera captures the scene at
``camera_fps``; a frame reaches the operator ``h_fb = round(d * fps / 2)`` frames later (at 750 ms and
30 FPS: 11 frames, 367 ms). The operator's commands travel ``h = round(d * rate / 2)`` samples the
other way. Both directions are the :class:`~telescale.link.Link`'s. Scoring observes the true state
at ``observe_hz`` (contacts in between are accumulated, none are lost).

A trial ends when both rings are threaded on their target pegs, released, and both tools are clear
above the pegs (``completed``); when the operator gives up or finishes without that
(``incomplete``); when the physics diverges (``diverged``); or at the time limit (``time_limit``).
"""

from __future__ import annotations

import functools
import json
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Literal

import numpy as np

from telescale import interrupt
from telescale._version import __version__
from telescale.config import TrialConfig
from telescale.env import Observer, Outcome, TeleopEnv
from telescale.io import atomic_path, write_json_atomic
from telescale.observers import FRAME_FIELDS, LOG_FIELDS, FrameCallback, Progress, TimeSeriesLog
from telescale.operator import Operator, Percept
from telescale.operator.registry import make_operator
from telescale.scoring import Episode

__all__ = [
    "FORMAT_VERSION",
    "FRAME_FIELDS",
    "LOG_FIELDS",
    "TrialConfig",
    "TrialResult",
    "host",
    "make_operator",
    "run_trial",
    "write_json_atomic",
]

FORMAT_VERSION = 1  # of a trial's JSON (TrialResult.to_dict)
Status = Literal["completed", "time_limit", "incomplete", "diverged", "interrupted"]


@dataclass(frozen=True)
class TrialResult:
    """What a trial produced. ``wall_seconds`` is the only field that varies between reruns."""

    config: dict
    status: Status
    completed: bool
    time_s: float
    weighted_error: int  # -1 for a diverged trial
    counts: dict[str, int]
    episodes: list[Episode]
    limits: dict[str, dict[str, int]]  # per arm: samples each safety limit was active
    sim_seconds: float
    wall_seconds: float
    reason: str = ""
    link: dict = field(default_factory=dict)  # what an imperfect network did (telescale.channel)
    hands: dict = field(default_factory=dict)  # master hand-speed statistics (telescale.hands)
    version: str = __version__
    format_version: int = FORMAT_VERSION

    def to_dict(self) -> dict:
        """A JSON-ready dict (episodes as dicts)."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["episodes"] = [e.to_dict() for e in self.episodes]
        return d

    def summary(self) -> str:
        """A few human-readable lines."""
        kinds = ", ".join(f"{k} {v}" for k, v in self.counts.items() if v) or "none"
        cfg = self.config
        s = cfg["scaling"]
        mode = s["mode"] if s["mode"] != "constant" else f"constant c={s['scale']:g}"
        hit = [
            f"{arm} {kind} {n} samples"
            for arm, c in self.limits.items()
            for kind, n in c.items()
            if n
        ]
        return (
            f"{mode}, delay {cfg['delay_ms']:g} ms, seed {cfg['seed']}: "
            f"{'completed' if self.completed else self.status} in {self.time_s:.1f} s\n"
            f"weighted error {self.weighted_error} (errors: {kinds})\n"
            f"safety limits: {', '.join(hit) if hit else 'never reached'}\n"
            f"{self.sim_seconds:.1f} s simulated in {self.wall_seconds:.1f} s wall "
            f"({self.sim_seconds / max(self.wall_seconds, 1e-9):.1f}x real time)"
        )


def run_trial(
    config: TrialConfig,
    *,
    progress: Callable[[float, str, int], None] | None = None,
    log: dict | None = None,
    frame_hook: Callable[[object, Percept, Percept, int], None] | None = None,
    observers: list[Observer] | None = None,
    wrap: Callable[[Operator], Operator] | None = None,
) -> TrialResult:
    """Run one trial headless and score it.

    Args:
        config: the trial.
        progress: called about once per simulated second with (sim time, phase, errors so far).
        log: if given, filled with time-series arrays (see ``LOG_FIELDS``) at ``log_hz``.
        frame_hook: called at every camera frame with (world, true percept, operator percept,
            frame index), for rendering while running.
        observers: more watchers of the loop (:class:`telescale.env.Observer`).
        wrap: a wrapper around the operator the config names (for example
            :class:`telescale.operator.recording.RecordingOperator`, which keeps its commands).
    """
    wall0 = time.perf_counter()
    watch: list[Observer] = []
    if log is not None:
        watch.append(TimeSeriesLog(log))
    if frame_hook is not None:
        watch.append(FrameCallback(frame_hook))
    operator: dict[str, Operator] = {}  # made once the world exists (it needs the tools' pose)
    if progress is not None:
        watch.append(Progress(progress, lambda: operator["op"].phase))
    env = TeleopEnv(config, [*watch, *(observers or [])])
    seen, _ = env.reset(seed=config.seed)
    op = operator["op"] = make_operator(config, env)
    if wrap is not None:
        op = operator["op"] = wrap(op)
    env.engage(op.reset(seen))
    status, reason = None, ""
    while True:
        ts, schedule = env.plan_block()
        _, commands = op.act_block(ts, schedule)
        _, _, terminated, truncated, _ = env.step_block(commands)
        if terminated:
            break
        if (signal_name := interrupt.requested()) is not None:
            status, reason = "interrupted", f"stopped by {signal_name} at the tick reached"
            break
        if op.done():
            status, reason = "incomplete", "the operator finished without completing the task"
            if getattr(op, "gave_up", False):
                reason = "the operator gave up (a target peg is down or too many retries)"
            break
        if truncated:
            break
    return result_of(config, env.end(status, reason), time.perf_counter() - wall0)


def result_of(config: TrialConfig, out: Outcome, wall_seconds: float) -> TrialResult:
    """The TrialResult of an environment run's outcome."""
    return TrialResult(
        config=config.to_dict(),
        status=out.status,
        completed=out.status == "completed",
        time_s=round(out.time_s, 6),
        weighted_error=out.weighted_error,
        counts=out.counts,
        episodes=out.episodes,
        limits=out.limits,
        link=out.link,
        hands=out.hands,
        sim_seconds=round(out.time_s, 6),
        wall_seconds=wall_seconds,
        reason=out.reason,
    )


def save_log_atomic(path: str, log: dict, config: TrialConfig) -> None:
    """Write a trial's time-series log as .npz through a temporary file and a rename."""
    with atomic_path(path, ".npz") as tmp:
        np.savez_compressed(tmp, config=np.asarray(json.dumps(config.to_dict())), **log)


def state_log(log: dict, config: TrialConfig):
    """A render.StateLog from an in-memory log filled by run_trial."""
    from telescale.render import StateLog

    return StateLog(
        log["frame_t"],
        log["frame_qpos"],
        log["frame_scale"],
        log["frame_errors"],
        config.to_dict(),
        json.loads(str(log["episodes"])),
        int(log["feedback_frames"]),
        log["frame_seen"],
        log.get("frame_ghost"),
    )


#: The fields of a trial's record that say how and where it was made, not what the trial did: its
#: wall time, its machine (:func:`host`, in protocol records) and its versions and machine
#: (:func:`environment`, in ``run_trial.py --out``). Rerun and refactor checks compare the rest.
NOT_RESULTS = ("wall_seconds", "host", "environment")

#: The instruction sets, widest first, that :func:`host` names as a machine's vector width.
SIMD_TIERS = ("avx512f", "avx2", "avx", "sse4_2", "asimd")


def host() -> dict:
    """The machine a trial ran on, as far as its bits depend on it: the processor, the widest
    vector instruction set it has (of :data:`SIMD_TIERS`, from ``/proc/cpuinfo``; ``""`` where
    that cannot be read), and the MuJoCo and numpy builds. A trial is the same bits on one
    machine; on another with a different vector width a contact-rich one can drift apart after
    its first seconds of contact (``docs/design.md``), so each record says where it was made."""
    return dict(_host())


@functools.cache
def _host() -> tuple[tuple[str, str], ...]:
    import mujoco

    cpu, flags = platform.processor() or platform.machine(), set()
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                key, _, value = line.partition(":")
                key = key.strip()
                if key == "model name" and value.strip():
                    cpu = value.strip()
                elif key in ("flags", "Features"):
                    flags = set(value.split())
                    break
    except OSError:
        pass
    simd = next((t for t in SIMD_TIERS if t in flags), "")
    return (("cpu", cpu), ("simd", simd), ("mujoco", mujoco.__version__), ("numpy", np.__version__))


def machine(h: dict) -> str:
    """A machine as reports name it, from a :func:`host` (or :func:`environment`) dict: the
    processor and its vector width."""
    return f"{h.get('cpu', 'a machine it does not name')} ({h.get('simd', '?')})"


def environment() -> dict:
    """Versions that a result depends on, and the machine (:func:`host`)."""
    return {
        "telescale": __version__,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        **host(),
    }
