"""One trial of the peg transfer: operator -> scaling -> delay -> PSMs -> physics -> scoring.

The loop runs at ``rate_hz`` (one physics step per control step). The camera captures the scene at
``camera_fps``; a frame reaches the operator ``h_fb = round(d * fps / 2)`` frames later (at 750 ms and
30 FPS: 11 frames, 367 ms). The operator's commands travel ``h = round(d * rate / 2)`` samples the
other way inside each arm's :class:`~telescale.teleop.ArmTeleop`. Scoring observes the true state at
``observe_hz`` (contacts in between are accumulated, none are lost).

A trial ends when both rings are threaded on their target pegs, released, and both tools are clear
above the pegs (``completed``); when the operator gives up or finishes without that; or at the time
limit.
"""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Literal

import numpy as np

from telescale import __version__
from telescale import board as B
from telescale.delay import one_way_samples
from telescale.errors import SimulationError, require, require_choice, require_positive
from telescale.io import atomic_path, write_json_atomic
from telescale.operator import (
    Operator,
    Participant,
    Percept,
    ReplayOperator,
    SyntheticOperator,
)
from telescale.population import sample_participant
from telescale.safety import SafetyFilter, SafetyLimits
from telescale.scoring import Scorer
from telescale.task import transfers
from telescale.teleop import ArmTeleop, ScalingConfig

__all__ = ["TrialConfig", "TrialResult", "run_trial", "write_json_atomic"]

OPERATORS = ("synthetic", "replay")
DIRECTIONS = ("left-to-right", "right-to-left")


@dataclass(frozen=True, kw_only=True)
class TrialConfig:
    """Everything that defines a trial (SI units; the CLI converts ms).

    Attributes:
        scaling: the scaling policy and its parameters.
        delay_s: round-trip delay d [s].
        rate_hz: control and physics rate [Hz].
        seed: seed of the trial's random generator (operator noise).
        participant_seed: seed that draws the synthetic participant; None: the median participant.
        participant: explicit participant parameters (overrides participant_seed).
        operator: "synthetic" or "replay".
        master_file: CSV for the replay operator.
        direction: "left-to-right" or "right-to-left".
        time_limit: simulated seconds before the trial is stopped.
        camera_fps: camera frame rate of the feedback [Hz].
        observe_hz: scoring observation rate [Hz].
        log_hz: rate of the time-series log [Hz].
        safety: the slave's safety limits (workspace, tip and jaw speed; see telescale.safety).
    """

    scaling: ScalingConfig = field(default_factory=ScalingConfig)
    delay_s: float = 0.0
    rate_hz: float = 1000.0
    seed: int = 0
    participant_seed: int | None = None
    participant: Participant | None = None
    operator: Literal["synthetic", "replay"] = "synthetic"
    master_file: str | None = None
    direction: Literal["left-to-right", "right-to-left"] = "left-to-right"
    time_limit: float = 300.0
    camera_fps: float = 30.0
    observe_hz: float = 100.0
    log_hz: float = 100.0
    safety: SafetyLimits = field(default_factory=SafetyLimits)

    def __post_init__(self) -> None:
        require(isinstance(self.scaling, ScalingConfig), "scaling", self.scaling, "a ScalingConfig")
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
        if self.scaling.mode == "positional" and self.scaling.peg_tops is None:
            object.__setattr__(self, "scaling", _with_pegs(self.scaling))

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
        d = asdict(self)
        d["scaling"] = asdict(self.scaling)
        d["delay_ms"] = self.delay_s * 1000.0
        d["participant"] = (
            self.resolved_participant().to_dict() if self.operator == "synthetic" else None
        )
        return d


def _with_pegs(s: ScalingConfig) -> ScalingConfig:
    from dataclasses import replace

    return replace(s, peg_tops=tuple(map(tuple, B.peg_tops())))


@dataclass(frozen=True)
class TrialResult:
    """What a trial produced. ``wall_seconds`` is the only field that varies between reruns."""

    config: dict
    status: str  # completed | time_limit | incomplete | diverged
    completed: bool
    time_s: float
    weighted_error: int
    counts: dict[str, int]
    episodes: list[dict]
    limits: dict[str, dict[str, int]]  # per arm: samples each safety limit was active
    sim_seconds: float
    wall_seconds: float
    reason: str = ""
    version: str = __version__

    def to_dict(self) -> dict:
        """A JSON-ready dict."""
        return asdict(self)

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


def _percept(world) -> Percept:
    """The true scene at one camera frame (the operator adds its own perception noise)."""
    from telescale.sensing import ring_view

    views = {r: ring_view(world, r, strain=False) for r in world.ring_names}
    rings = {r: v[0] for r, v in views.items()}
    tilts, _ = world.peg_arrays()
    down = math.radians(45)
    return Percept(
        time=world.time,
        tips={a: world.tip_pose(a)[0] for a in world.arm_names},
        jaws={a: world.jaw_angle(a) for a in world.arm_names},
        rings=rings,
        holders={r: world.holders(r) for r in world.ring_names},
        threaded={r: v[2] for r, v in views.items()},
        pegs_down=frozenset(
            p
            for p, tilt in zip(world.peg_names, tilts, strict=True)
            if world.pegs[p].broken or tilt > down
        ),
    )


def _task_done(obs, direction: str) -> bool:
    """Both rings threaded on their targets and released, tools clear above the pegs."""
    targets = {t.ring: t.target for t in transfers(direction)}
    for r in obs.rings:
        if r.holders or r.threaded_on != targets[r.name]:
            return False
    return True


def make_operator(config: TrialConfig, world) -> Operator:
    """The operator a config asks for, seeded from the trial seed."""
    quats = {a: world.down_quat() for a in world.arm_names}
    if config.operator == "replay":
        return ReplayOperator(config.master_file, initial_quat=quats)
    return SyntheticOperator(
        config.resolved_participant(),
        config.scaling,
        delay_s=config.delay_s,
        rng=np.random.default_rng(config.seed),
        direction=config.direction,
        initial_quat=quats,
    )


def run_trial(
    config: TrialConfig,
    *,
    progress: Callable[[float, str, int], None] | None = None,
    log: dict | None = None,
    frame_hook: Callable[[object, Percept, Percept, int], None] | None = None,
) -> TrialResult:
    """Run one trial headless and score it.

    Args:
        config: the trial.
        progress: called about once per simulated second with (sim time, phase, errors so far).
        log: if given, filled with time-series arrays (see ``LOG_FIELDS``) at ``log_hz``.
        frame_hook: called at every camera frame with (world, true percept, operator percept,
            frame index), for rendering while running.
    """
    from telescale.sensing import observe
    from telescale.world import World, WorldConfig

    wall0 = time.perf_counter()
    dt = 1.0 / config.rate_hz
    world = World(WorldConfig(timestep=dt))
    world.reset(config.direction)
    op = make_operator(config, world)
    h_fb = one_way_samples(config.delay_s, config.camera_fps)
    frames: list[Percept] = [_percept(world)]
    commands = op.reset(frames[0])
    chains, guards = {}, {}
    for arm, home in zip(world.arm_names, world.home_positions(), strict=True):
        jaw0 = world.arms[arm].jaw_cmd
        chains[arm] = ArmTeleop(
            config.scaling,
            delay_s=config.delay_s,
            rate_hz=config.rate_hz,
            initial_slave=home,
            initial_master=commands[arm].position,
            initial_quat=world.down_quat(),
            initial_jaw=jaw0,
        )
        guards[arm] = SafetyFilter(config.safety, arm, dt, home, jaw0)
    scorer = Scorer()
    obs_every = max(1, round(config.rate_hz / config.observe_hz))
    log_every = max(1, round(config.rate_hz / config.log_hz))
    n_max = int(math.ceil(config.time_limit * config.rate_hz))
    frame_period = 1.0 / config.camera_fps
    next_frame = 1
    status, reason = "time_limit", ""
    rows: dict[str, list] = {k: [] for k in LOG_FIELDS + FRAME_FIELDS} if log is not None else {}
    scales = {a: (config.scaling.nominal_scale(), 1.0) for a in world.arm_names}
    if log is not None:
        _frame_row(rows, world, scales, 0)
    last_progress = -1.0
    arms = world.arm_names
    d = world.data
    n = 0
    try:
        while n < n_max:
            # One block: the ticks up to and including the camera frame h_fb + 1 frames ahead.
            # Until then the operator sees only frames already captured (its view is h_fb frames
            # late), and nothing on the command side reads the physics, so the block's commands,
            # scaling, delay, safety and IK are computed first, then fed to the servos tick by
            # tick (the same values, in the same order, as acting one tick at a time).
            schedule, start = [], n
            for i in range(h_fb + 1):
                schedule.append((start - n, frames[max(0, len(frames) - 1 + i - h_fb)]))
                start = _frame_tick((next_frame + i) * frame_period, dt, start)
                if start >= n_max:
                    break
            end = min(n_max, start)
            ts = np.arange(n + 1, end + 1) * dt
            count, cmds = op.act_block(ts, schedule)
            ctrl_rows = np.tile(d.ctrl, (count, 1))
            jaw_rows, sent, scale_rows = {}, {}, {}
            for arm in arms:
                c = cmds[arm]
                out = chains[arm].step_block(c.position, c.quat, c.jaw, c.clutch)
                position, jaw = guards[arm].step_block(out.position, out.jaw)
                ctrl_rows[:, world.arms[arm].act] = world.joint_targets(arm, position, out.quat)
                jaw_rows[arm] = world.jaw_ctrl(jaw)
                ctrl_rows[:, list(world.arms[arm].jaw_act)] = jaw_rows[arm][:, None] / 2
                sent[arm] = position
                scale_rows[arm] = (out.scale_m, out.scale_s)
            jaws = list(zip(*(jaw_rows[a].tolist() for a in arms), strict=True))
            stop = False
            for k in range(count):
                n += 1
                t = n * dt
                world.drive(ctrl_rows[k], jaws[k])
                if log is not None or frame_hook is not None:
                    for arm in arms:
                        sm, ss = scale_rows[arm]
                        scales[arm] = (float(sm[k]), float(ss[k]))
                if t + 1e-9 >= next_frame * frame_period:
                    frames.append(_percept(world))
                    next_frame += 1
                    if log is not None:
                        _frame_row(rows, world, scales, scorer.weighted_error)
                    if frame_hook is not None:
                        frame_hook(
                            world,
                            frames[-1],
                            frames[max(0, len(frames) - 1 - h_fb)],
                            len(frames) - 1,
                        )
                if n % obs_every == 0:
                    obs = observe(world)
                    scorer.update(obs)
                    if _task_done(obs, config.direction) and _tools_clear(world):
                        status, stop = "completed", True
                        break
                if log is not None and n % log_every == 0:
                    _log_row(
                        rows,
                        t,
                        world,
                        {a: cmds[a].position[k] for a in arms},
                        {a: sent[a][k] for a in arms},
                        scales,
                    )
                if progress is not None and t - last_progress >= 1.0:
                    last_progress = t
                    progress(t, op.phase, scorer.weighted_error)
            if stop:
                break
            if op.done():
                status, reason = "incomplete", "the operator finished without completing the task"
                if getattr(op, "gave_up", False):
                    reason = "the operator gave up (a target peg is down or too many retries)"
                break
    except SimulationError as e:
        status, reason = "diverged", str(e)
    # The clock the observations carry (n * dt up to rounding). A diverged step has had its
    # state, clock included, reset by MuJoCo: the trial ends at the step that failed.
    t_end = world.time if status != "diverged" else max(world.time, n * dt)
    scorer.finish(t_end)
    if log is not None:
        for k, v in rows.items():
            log[k] = np.asarray(v)
        log["feedback_frames"] = np.asarray(h_fb)
        log["episodes"] = np.asarray(json.dumps([e.to_dict() for e in scorer.episodes]))
    limits = {
        a: {**guards[a].counts, "joint_limits": world.arms[a].clamp_count} for a in world.arm_names
    }
    return TrialResult(
        config=config.to_dict(),
        status=status,
        completed=status == "completed",
        time_s=round(t_end, 6),
        weighted_error=scorer.weighted_error if status != "diverged" else -1,
        counts=scorer.counts(),
        episodes=[e.to_dict() for e in scorer.episodes],
        limits=limits,
        sim_seconds=round(t_end, 6),
        wall_seconds=time.perf_counter() - wall0,
        reason=reason,
    )


def _frame_tick(frame_time: float, dt: float, after: int) -> int:
    """The first tick n > after at which the loop captures the frame due at frame_time (its test:
    n dt + 1e-9 >= frame_time)."""
    n = max(after + 1, int(math.floor((frame_time - 1e-9) / dt)) - 1)
    while n * dt + 1e-9 < frame_time:
        n += 1
    return n


def _tools_clear(world) -> bool:
    return all(world.tip_pose(a)[0][2] > B.PEG_HEIGHT + 0.003 for a in world.arm_names)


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


FRAME_FIELDS = ("frame_t", "frame_qpos", "frame_scale", "frame_errors")


def _frame_row(rows, world, scales, errors) -> None:
    """The state at one camera frame: enough to redraw it (see telescale.render.StateLog)."""
    rows["frame_t"].append(world.time)
    rows["frame_qpos"].append(world.data.qpos.copy())
    rows["frame_scale"].append([scales[a][0] * scales[a][1] for a in world.arm_names])
    rows["frame_errors"].append(errors)


def _log_row(rows, t, world, master, sent, scales) -> None:
    rows["t"].append(t)
    for arm in world.arm_names:
        rows[f"master_{arm}"].append(np.array(master[arm]))
        rows[f"slave_target_{arm}"].append(np.array(sent[arm]))  # as sent to the robot
        rows[f"tip_{arm}"].append(world.tip_pose(arm)[0])
        rows[f"jaw_{arm}"].append(world.jaw_angle(arm))
        sm, ss = scales[arm]
        rows[f"scale_{arm}"].append(sm * ss)
    rows["strain_front"].append(world.ring_strain("ring_front"))
    rows["strain_back"].append(world.ring_strain("ring_back"))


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
    )


def environment() -> dict:
    """Versions that a result depends on."""
    import mujoco

    return {
        "telescale": __version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
    }
