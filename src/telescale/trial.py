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
from dataclasses import asdict, dataclass, field, fields
from typing import Literal

import numpy as np

from telescale import __version__
from telescale.channel import ChannelModel
from telescale.delay import one_way_samples
from telescale.env import Observer, Outcome, TeleopEnv
from telescale.errors import require, require_choice, require_positive
from telescale.io import atomic_path, write_json_atomic
from telescale.observers import FRAME_FIELDS, LOG_FIELDS, FrameCallback, Progress, TimeSeriesLog
from telescale.operator import Operator, Participant, Percept, ReplayOperator, SyntheticOperator
from telescale.population import sample_participant
from telescale.safety import SafetyLimits
from telescale.scaling import Scaling
from telescale.scoring import Episode
from telescale.task import DIRECTIONS

__all__ = [
    "FORMAT_VERSION",
    "FRAME_FIELDS",
    "LOG_FIELDS",
    "TrialConfig",
    "TrialResult",
    "host",
    "run_trial",
    "write_json_atomic",
]

OPERATORS = ("synthetic", "replay", "network")
DISPLAYS = ("delayed", "predictive")
FORMAT_VERSION = 1  # of a trial's JSON (TrialResult.to_dict)
Status = Literal["completed", "time_limit", "incomplete", "diverged"]


@dataclass(frozen=True, kw_only=True)
class TrialConfig:
    """Everything that defines a trial (SI units; the CLI converts ms).

    Attributes:
        scaling: the scaling policies (see telescale.presets for the paper's).
        delay_s: round-trip delay d [s].
        rate_hz: control and physics rate [Hz].
        seed: seed of the trial's random generator (operator noise).
        participant_seed: seed that draws the synthetic participant; None: the median participant.
        participant: explicit participant parameters (overrides participant_seed).
        operator: "synthetic", "replay" or "network" (a person: telescale.live).
        master_file: CSV for the replay operator.
        direction: "left-to-right" or "right-to-left".
        time_limit: simulated seconds before the trial is stopped.
        camera_fps: camera frame rate of the feedback [Hz].
        observe_hz: scoring observation rate [Hz].
        log_hz: rate of the time-series log [Hz].
        safety: the slave's safety limits (workspace, tip and jaw speed; see telescale.safety).
        channel: the network's jitter and loss, both directions (telescale.channel; default
            the ideal link).
        display: "delayed" (the camera feed as it arrives) or "predictive" (with a ghost of each
            tool where the commands sent so far will put it).
    """

    scaling: Scaling = field(default_factory=Scaling)
    delay_s: float = 0.0
    rate_hz: float = 1000.0
    seed: int = 0
    participant_seed: int | None = None
    participant: Participant | None = None
    operator: Literal["synthetic", "replay", "network"] = "synthetic"
    master_file: str | None = None
    direction: Literal["left-to-right", "right-to-left"] = "left-to-right"
    time_limit: float = 300.0
    camera_fps: float = 30.0
    observe_hz: float = 100.0
    log_hz: float = 100.0
    safety: SafetyLimits = field(default_factory=SafetyLimits)
    channel: ChannelModel = field(default_factory=ChannelModel)
    display: Literal["delayed", "predictive"] = "delayed"

    def __post_init__(self) -> None:
        require(isinstance(self.scaling, Scaling), "scaling", self.scaling, "a Scaling")
        one_way_samples(self.delay_s, 1.0)  # validates the delay
        require(self.delay_s <= 10.0, "delay", self.delay_s, "at most 10 s round trip (10000 ms)")
        require_positive("rate_hz", self.rate_hz)
        require(200 <= self.rate_hz <= 5000, "rate_hz", self.rate_hz, "between 200 and 5000 Hz")
        require(isinstance(self.seed, int) and self.seed >= 0, "seed", self.seed, "an integer >= 0")
        if self.participant_seed is not None:
            require(
                isinstance(self.participant_seed, int) and self.participant_seed >= 0,
                "participant_seed",
                self.participant_seed,
                "None or an integer >= 0",
            )
        require_choice("operator", self.operator, OPERATORS)
        require_choice("direction", self.direction, DIRECTIONS)
        if self.operator == "replay":
            require(
                self.master_file is not None,
                "master_file",
                None,
                "a CSV path with operator='replay'",
            )
        require_positive("time_limit", self.time_limit)
        require(
            self.time_limit <= 3600.0,
            "time_limit",
            self.time_limit,
            "at most 3600 simulated seconds",
        )
        require_positive("camera_fps", self.camera_fps)
        require_positive("observe_hz", self.observe_hz)
        require_positive("log_hz", self.log_hz)
        require(isinstance(self.channel, ChannelModel), "channel", self.channel, "a ChannelModel")
        require_choice("display", self.display, DISPLAYS)

    def resolved_participant(self) -> Participant:
        """The participant this trial uses."""
        if self.participant is not None:
            return self.participant
        if self.participant_seed is None:
            from telescale.population import default_population

            return default_population().typical()
        return sample_participant(np.random.default_rng(self.participant_seed))

    def to_dict(self) -> dict:
        """A JSON-ready dict of the full configuration (delay also in ms)."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["scaling"] = self.scaling.to_dict()
        d["safety"] = asdict(self.safety)
        d["channel"] = self.channel.to_dict()
        d["delay_ms"] = self.delay_s * 1000.0
        d["participant"] = (
            self.resolved_participant().to_dict() if self.operator == "synthetic" else None
        )
        return d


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


def make_operator(config: TrialConfig, world, delay_s: float | None = None) -> Operator:
    """The operator a config asks for, seeded from the trial seed. ``delay_s`` is the round trip
    the operator experiences (the link's; default the config's)."""
    quats = {a: world.down_quat() for a in world.arm_names}
    if config.operator == "replay":
        return ReplayOperator(config.master_file, initial_quat=quats)
    if config.operator == "network":
        from telescale.live import NetworkOperator

        return NetworkOperator(initial_quat=quats)
    return SyntheticOperator(
        config.resolved_participant(),
        config.scaling,
        delay_s=config.delay_s if delay_s is None else delay_s,
        rng=np.random.default_rng(config.seed),
        direction=config.direction,
        initial_quat=quats,
        predictive=config.display == "predictive",
        rate_hz=config.rate_hz,
    )


def run_trial(
    config: TrialConfig,
    *,
    progress: Callable[[float, str, int], None] | None = None,
    log: dict | None = None,
    frame_hook: Callable[[object, Percept, Percept, int], None] | None = None,
    observers: list[Observer] | None = None,
) -> TrialResult:
    """Run one trial headless and score it.

    Args:
        config: the trial.
        progress: called about once per simulated second with (sim time, phase, errors so far).
        log: if given, filled with time-series arrays (see ``LOG_FIELDS``) at ``log_hz``.
        frame_hook: called at every camera frame with (world, true percept, operator percept,
            frame index), for rendering while running.
        observers: more watchers of the loop (:class:`telescale.env.Observer`).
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
    op = operator["op"] = make_operator(config, env.world, delay_s=env.link.delay_s)
    env.engage(op.reset(seen))
    status, reason = None, ""
    while True:
        ts, schedule = env.plan_block()
        _, commands = op.act_block(ts, schedule)
        _, _, terminated, truncated, _ = env.step_block(commands)
        if terminated:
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
