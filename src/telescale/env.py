"""The teleoperation loop as a stepped environment, on one clock: the control tick.

Data flow, per arm and tick ``n`` (``rate_hz``, 1 kHz by default)::

    master command -> Eq. 1 master scaling -> Link (d/2) -> slave scaling -> safety -> IK
        -> servos -> physics step -> (camera frame -> Link (d/2) -> operator)
                                  -> (observation -> scoring)

Every periodic event is a function of the tick count ``n`` (time ``n / rate_hz``):

- **camera frame** ``j`` is captured at the first tick with ``n / rate_hz + 1e-9 >= j / fps``:
  the 33.3 ms period of 30 FPS rounds up to the tick (ticks 34, 67, 100, ... at 1 kHz). It enters
  the :class:`~telescale.link.Link`, which delivers it ``round(d fps / 2)`` frames later;
- **observation** (scoring) every ``rate_hz / observe_hz`` ticks, which must be a whole number;
- the **log** (an observer's) every ``rate_hz / log_hz`` ticks, which must be a whole number.

Gymnasium's conventions: :meth:`TeleopEnv.reset` returns ``(observation, info)``, :meth:`step`
returns ``(observation, reward, terminated, truncated, info)``. The observation is the camera frame
the operator sees now (a :class:`~telescale.operator.Percept`, ``h_fb`` frames old); the action is
a :class:`~telescale.operator.MasterCommand` per arm; the reward is minus the weighted error
(Table 1) scored during the step. ``terminated``: the task is complete (both rings on their
targets, released, tools clear) or the physics diverged; ``truncated``: the time limit.

:meth:`step_block` takes many ticks of commands at once, and :meth:`plan_block` says how many
ticks the operator can command before it could see anything new: nothing on the command side
reads the physics, so a block's scaling, delay, safety and IK are computed first, then fed to the
servos tick by tick, with the same values in the same order as one tick at a time.

Observers (:class:`Observer`) watch the loop: the time-series log, the video's frame hook and the
progress display are observers; the scorer is the environment's own.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

from telescale import board as B
from telescale.channel import FeedbackChannel
from telescale.errors import ConfigError, SimulationError
from telescale.link import FrameQueue, Link
from telescale.operator.base import BlockCommands, MasterCommand, Percept
from telescale.safety import SafetyFilter
from telescale.scoring import Scorer
from telescale.task import transfers
from telescale.teleop import ArmTeleop

if TYPE_CHECKING:
    from telescale.config import TrialConfig
    from telescale.world import World

__all__ = ["Block", "Observer", "Outcome", "TeleopEnv", "frame_tick", "percept"]

Status = Literal["running", "completed", "time_limit", "incomplete", "diverged", "interrupted"]


def percept(world: World) -> Percept:
    """The true scene at one camera frame (the operator adds its own perception noise)."""
    from telescale.sensing import ring_view
    from telescale.world.contacts import KIND_BOARD, KIND_INSTRUMENT, KIND_PEG

    views = {r: ring_view(world, r, strain=False) for r in world.ring_names}
    tilts, moved = world.peg_arrays()
    down = math.radians(45)
    arms = world.arm_names
    touched = frozenset(
        arms[ib]
        for ka, _, kb, ib in world.take_seen_touches()
        if kb == KIND_INSTRUMENT and ka in (KIND_BOARD, KIND_PEG)
    )
    return Percept(
        time=world.time,
        tips={a: world.tip_pose(a)[0] for a in world.arm_names},
        jaws={a: world.jaw_angle(a) for a in world.arm_names},
        rings={r: v[0] for r, v in views.items()},
        holders={r: world.holders(r) for r in world.ring_names},
        threaded={r: v[2] for r, v in views.items()},
        pegs_down=frozenset(
            p
            for p, tilt in zip(world.peg_names, tilts, strict=True)
            if world.pegs[p].broken or tilt > down
        ),
        touched=touched,
        pegs_moved=dict(zip(world.peg_names, moved, strict=True)),
    )


def frame_tick(frame_time: float, dt: float, after: int) -> int:
    """The first tick n > after at which the camera captures the frame due at frame_time (the
    test: n dt + 1e-9 >= frame_time)."""
    n = max(after + 1, int(math.floor((frame_time - 1e-9) / dt)) - 1)
    while n * dt + 1e-9 < frame_time:
        n += 1
    return n


def _whole_ticks(name: str, rate_hz: float, hz: float) -> int:
    ratio = rate_hz / hz
    every = round(ratio)
    if every < 1 or abs(ratio - every) > 1e-9 * ratio:
        raise ConfigError(
            f"{name}={hz:g} Hz is invalid: the control rate {rate_hz:g} Hz must be a whole "
            f"multiple of it (rate / {name} = {ratio:g})"
        )
    return every


@dataclass
class Block:
    """What a block of ticks sends to the slave, per arm: the master commands, the positions
    after the safety filter (as sent to the robot) and the master- and slave-side scales."""

    commands: dict[str, BlockCommands]
    sent: dict[str, np.ndarray]
    scale_m: dict[str, np.ndarray]
    scale_s: dict[str, np.ndarray]


@dataclass
class Outcome:
    """How a run of the environment ended."""

    status: Status
    reason: str
    time_s: float
    weighted_error: int
    counts: dict[str, int]
    episodes: list
    limits: dict[str, dict[str, int]] = field(default_factory=dict)
    link: dict = field(default_factory=dict)
    # per arm: master hand-speed statistics (telescale.hands)
    hands: dict = field(default_factory=dict)


class Observer:
    """Watches a :class:`TeleopEnv`; every method is optional."""

    def on_reset(self, env: TeleopEnv) -> None:
        """The world is reset and the first frame captured."""

    def on_frame(self, env: TeleopEnv) -> None:
        """A camera frame was captured (``env.frames.newest()``; the operator sees
        ``env.frames.seen()``)."""

    def on_log(self, env: TeleopEnv, k: int) -> None:
        """A log tick (every ``rate_hz / log_hz`` ticks): ``k`` indexes ``env.block``."""

    def on_observe(self, env: TeleopEnv) -> None:
        """An observation was scored (``env.last_observation``)."""

    def on_end(self, env: TeleopEnv, outcome: Outcome) -> None:
        """The run ended."""


class TeleopEnv:
    """Two PSMs teleoperated through scaling policies and a delayed link over the peg board.

    Args:
        config: the trial's scaling, delay, rates, direction, time limit and safety limits (its
            operator fields are not the environment's).
        observers: watchers of the loop.
    """

    metadata = {"render_modes": []}  # renderers are observers (telescale.render)

    def __init__(self, config: TrialConfig, observers: Iterable[Observer] = ()) -> None:
        self.config = config
        self.observers = list(observers)
        self.dt = 1.0 / config.rate_hz
        self.link = Link(config.delay_s, config.rate_hz, config.camera_fps, config.channel)
        self.obs_every = _whole_ticks("observe_hz", config.rate_hz, config.observe_hz)
        self.log_every = _whole_ticks("log_hz", config.rate_hz, config.log_hz)
        self.n_max = int(math.ceil(config.time_limit * config.rate_hz))
        self.frame_period = 1.0 / config.camera_fps
        self.world: World | None = None

    @property
    def round_trip_s(self) -> float:
        """The round trip the operator lives with: the link's command and feedback delays."""
        return self.link.delay_s

    # -- Gymnasium-style interface ----------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[Percept, dict]:
        """A fresh world with the rings on their start pegs and the tools at home. The masters
        engage at the origin of the master frame (the hands' workspace centre), orientation
        matching the tools, unless :meth:`engage` names other poses before the first step. The
        physics has no randomness; ``seed`` (default the config's) seeds the network's jitter and
        loss, if any, and is recorded in ``info``."""
        from telescale.world import World, WorldConfig

        w = World(WorldConfig(timestep=self.dt))
        w.reset(self.config.direction)
        self.world = w
        self.arms = w.arm_names
        self.link.open(self.config.seed if seed is None else seed, self.n_max)
        self.frames: FrameQueue[Percept] | FeedbackChannel = self.link.open_feedback(
            percept(w), self.dt
        )
        self.scorer = Scorer()
        self.n = 0
        self.next_frame = 1
        self.status: Status = "running"
        self.reason = ""
        self.block: Block | None = None
        self.k = -1
        self.last_observation = None
        self._targets = {t.ring: t.target for t in transfers(self.config.direction)}
        self.engage(
            {a: MasterCommand(np.zeros(3), w.down_quat(), w.arms[a].jaw_cmd) for a in self.arms}
        )
        # Which observers watch which per-tick event (asked once per run, not once per block).
        self._watchers = tuple(
            [o for o in self.observers if getattr(type(o), name) is not getattr(Observer, name)]
            for name in ("on_frame", "on_log", "on_observe")
        )
        for o in self.observers:
            o.on_reset(self)
        return self.frames.seen(), {"time": 0.0, "tick": 0, "seed": seed}

    def engage(self, masters: dict[str, MasterCommand]) -> None:
        """Start teleoperation with the masters at these poses (the dVRK aligns the master
        handles and starts counting motion from there); before the first step only."""
        if self.world is None:
            raise ConfigError("engage() before reset(): reset the environment first")
        if self.n > 0:
            raise ConfigError("engage() after the first step: reset the environment first")
        w, cfg = self.world, self.config
        self.chains, self.guards = {}, {}
        for arm, home in zip(self.arms, w.home_positions(), strict=True):
            jaw0 = w.arms[arm].jaw_cmd
            self.chains[arm] = ArmTeleop(
                cfg.scaling,
                rate_hz=cfg.rate_hz,
                channel=self.link.command_channel,
                initial_slave=home,
                initial_master=masters[arm].position,
                initial_quat=w.down_quat(),
                initial_jaw=jaw0,
            )
            self.guards[arm] = SafetyFilter(cfg.safety, arm, self.dt, home, jaw0)
        self._coupled = any(ch.needs_other for ch in self.chains.values())
        from telescale.hands import HandSpeed

        self.hands = {a: HandSpeed(cfg.rate_hz, masters[a].position) for a in self.arms}
        # A predictive display's ghosts: the chain without the delay, fed the same commands.
        self.ghost_chains = None
        self._ghost_rows = None
        if cfg.display == "predictive":
            self.ghost_chains = {
                arm: ArmTeleop(
                    cfg.scaling,
                    rate_hz=cfg.rate_hz,
                    delay_s=0.0,
                    initial_slave=home,
                    initial_master=masters[arm].position,
                    initial_quat=masters[arm].quat,
                    initial_jaw=masters[arm].jaw,
                )
                for arm, home in zip(self.arms, w.home_positions(), strict=True)
            }

    def step(self, action: dict[str, MasterCommand]) -> tuple[Percept, float, bool, bool, dict]:
        """One tick with one master command per arm."""
        return self.step_block(
            {
                a: BlockCommands(
                    np.asarray(c.position, dtype=float).reshape(1, 3),
                    np.asarray(c.quat, dtype=float).reshape(1, 4),
                    np.array([c.jaw], dtype=float),
                    np.array([bool(c.clutch)]),
                )
                for a, c in action.items()
            }
        )

    # -- blocks -----------------------------------------------------------------------------------

    def plan_block(self) -> tuple[np.ndarray, list[tuple[int, Percept]]]:
        """The ticks the operator can command now, and what it sees at each: up to and including
        the camera frame ``h_fb + 1`` frames ahead, because until then it sees only frames
        already in flight. Returns the tick times and a schedule [(first tick index, percept)]."""
        self._require_running()
        n, dt = self.n, self.dt
        if not self.link.ideal:
            return self._plan_channel()
        schedule, start = [], n
        for i in range(self.link.frame_lag + 1):
            schedule.append((start - n, self.frames.seen(i)))
            start = frame_tick((self.next_frame + i) * self.frame_period, dt, start)
            if start >= self.n_max:
                break
        end = min(self.n_max, start)
        return np.arange(n + 1, end + 1) * dt, schedule

    def _plan_channel(self) -> tuple[np.ndarray, list[tuple[int, Percept]]]:
        """:meth:`plan_block` on a packet channel: up to the earliest tick at which a frame not
        yet captured could arrive; the screen changes as the frames in flight arrive."""
        n, fb = self.n, self.frames
        j = self.next_frame
        captured_at = frame_tick(j * self.frame_period, self.dt, n)
        end = min(self.n_max, fb.earliest(j, captured_at))
        schedule = [(0, fb.seen())]
        schedule += [(tick - n, frame) for tick, frame in fb.in_flight(n, end)]
        return np.arange(n + 1, end + 1) * self.dt, schedule

    def step_block(
        self, commands: dict[str, BlockCommands]
    ) -> tuple[Percept, float, bool, bool, dict]:
        """Consecutive ticks of master commands per arm (equal lengths, at most the ticks left
        before the time limit); stops early when the task completes or the physics diverges."""
        self._require_running()
        w, arms = self.world, self.arms
        count = len(commands[arms[0]].position)
        if any(len(commands[a].position) != count for a in arms) or count < 1:
            raise ConfigError("step_block: every arm needs the same number (>= 1) of commands")
        if self.n + count > self.n_max:
            raise ConfigError(
                f"step_block: {count} ticks run past the time limit ({self.n_max - self.n} left)"
            )
        err0, n0 = self.scorer.weighted_error, self.n
        ctrl_rows = np.tile(w.data.ctrl, (count, 1))
        jaw_rows, sent, scale_m, scale_s = {}, {}, {}, {}
        outs = self._coupled_block(commands, count) if self._coupled else {}
        for arm in arms:
            c = commands[arm]
            if arm in outs:
                out = outs[arm]
            else:
                out = self.chains[arm].step_block(c.position, c.quat, c.jaw, c.clutch)
            position, jaw = self.guards[arm].step_block(out.position, out.jaw)
            ctrl_rows[:, w.arms[arm].act] = w.joint_targets(arm, position, out.quat)
            jaw_rows[arm] = w.jaw_ctrl(jaw)
            ctrl_rows[:, list(w.arms[arm].jaw_act)] = jaw_rows[arm][:, None] / 2
            sent[arm] = position
            scale_m[arm], scale_s[arm] = out.scale_m, out.scale_s
        self.block = Block(commands, sent, scale_m, scale_s)
        if self.ghost_chains is not None:
            self._ghost_rows = {
                a: self.ghost_chains[a]
                .step_block(
                    commands[a].position, commands[a].quat, commands[a].jaw, commands[a].clutch
                )
                .position
                for a in arms
            }
        jaws = list(zip(*(jaw_rows[a].tolist() for a in arms), strict=True))
        on_frame, on_log, on_obs = self._watchers
        from telescale.sensing import observe  # MuJoCo is imported with the first world, not before

        dt, obs_every, log_every = self.dt, self.obs_every, self.log_every
        frames = self.frames
        packets = not self.link.ideal  # frames arrive between captures too
        k = 0
        try:
            while k < count:
                # The world steps on its own up to the next tick at which something is due
                # here (a frame captured or arriving, an observation, a log line): every check
                # below is false on the ticks between.
                n = self.n
                run = min(
                    count - k,
                    frame_tick(self.next_frame * self.frame_period, dt, n) - n,
                    obs_every - n % obs_every,
                    log_every - n % log_every,
                )
                if packets and frames.next_arrival < math.inf:
                    run = min(run, max(1, int(frames.next_arrival) - n))
                w.drive_block(ctrl_rows, jaws, k, k + run)
                k += run
                self.n = n = n + run
                self.k = k - 1
                t = n * dt
                if t + 1e-9 >= self.next_frame * self.frame_period:
                    frames.push(percept(w), n)
                    self.next_frame += 1
                    for o in on_frame:
                        o.on_frame(self)
                elif packets and n >= frames.next_arrival:
                    frames.deliver(n)
                if n % obs_every == 0:
                    obs = observe(w)
                    self.scorer.update(obs)
                    self.last_observation = obs
                    for o in on_obs:
                        o.on_observe(self)
                    if self._task_done(obs) and self._tools_clear():
                        self.status = "completed"
                        break
                if n % log_every == 0:
                    for o in on_log:
                        o.on_log(self, k - 1)
        except SimulationError as e:
            self.n += w.block_ran  # the tick that failed counts, as the ticks before it
            self.k = k + w.block_ran - 1
            self.status, self.reason = "diverged", str(e)
        ran = self.n - n0
        for arm in arms:
            self.hands[arm].add(commands[arm].position[:ran])
        reward = -float(self.scorer.weighted_error - err0)
        terminated = self.status in ("completed", "diverged")
        truncated = not terminated and self.n >= self.n_max  # the status says so at end()
        info = {
            "time": self.time,
            "tick": self.n,
            "status": self.status,
            "weighted_error": self.scorer.weighted_error,
        }
        return self.frames.seen(), reward, terminated, truncated, info

    def _coupled_block(self, commands, count: int) -> dict:
        """The chains tick by tick, together, when a slave policy counts the other tool as an
        obstacle: each arm's slave scale at tick n sees the other's slave target of tick n - 1
        (what its controller commanded last; both arms alike, whichever is stepped first)."""
        from telescale.teleop import SlaveBlock

        a, b = self.arms
        rows: dict[str, list] = {a: [], b: []}
        for k in range(count):
            before = {a: self.chains[a].target, b: self.chains[b].target}
            for arm, other in ((a, b), (b, a)):
                c = commands[arm]
                rows[arm].append(
                    self.chains[arm].step(
                        c.position[k], c.quat[k], float(c.jaw[k]), bool(c.clutch[k]), before[other]
                    )
                )
        return {arm: SlaveBlock.of(r) for arm, r in rows.items()}

    # -- state ------------------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """The clock the observations carry (n dt up to rounding). A diverged step has had its
        state, clock included, reset by MuJoCo: then the time of the step that failed."""
        if self.status == "diverged":
            return max(self.world.time, self.n * self.dt)
        return self.world.time

    def ghosts(self) -> dict[str, np.ndarray] | None:
        """With a predictive display, per arm the ghost's tip at the current tick: where the
        commands sent so far will put the tool (the commanded, undelayed slave target); None
        without one."""
        if self.ghost_chains is None:
            return None
        if self._ghost_rows is None:
            return {a: ch.target for a, ch in self.ghost_chains.items()}
        return {a: np.array(rows[self.k]) for a, rows in self._ghost_rows.items()}

    def scales(self) -> dict[str, tuple[float, float]]:
        """Per arm (master-side, slave-side) scale in force at the current tick."""
        if self.block is None:
            nominal = self.config.scaling.nominal_scale()
            return {a: (nominal, 1.0) for a in self.arms}
        k = self.k
        return {
            a: (float(self.block.scale_m[a][k]), float(self.block.scale_s[a][k])) for a in self.arms
        }

    def end(self, status: Status | None = None, reason: str = "") -> Outcome:
        """Finish the run (with the operator's ``status`` if the loop stopped for it), score the
        episodes still open, and tell the observers."""
        if status is not None and self.status == "running":
            self.status, self.reason = status, reason
        if self.status == "running" and self.n >= self.n_max:
            self.status = "time_limit"
        elif self.status == "running":
            self.status = "incomplete"
            self.reason = "the run was ended before the task was complete"
        t_end = self.time
        self.scorer.finish(t_end)
        w = self.world
        outcome = Outcome(
            status=self.status,
            reason=self.reason,
            time_s=t_end,
            weighted_error=self.scorer.weighted_error if self.status != "diverged" else -1,
            counts=self.scorer.counts(),
            episodes=list(self.scorer.episodes),
            limits={
                a: {
                    **self.guards[a].counts,
                    "joint_limits": w.arms[a].clamp_count,
                    "joint_speed": w.arms[a].speed_count,
                }
                for a in self.arms
            },
            link=self.link.stats(self.n),
            hands={a: self.hands[a].stats() for a in self.arms},
        )
        for o in self.observers:
            o.on_end(self, outcome)
        return outcome

    def _require_running(self) -> None:
        if self.world is None:
            raise ConfigError("step before reset(): reset the environment first")
        if self.status != "running" or self.n >= self.n_max:
            raise ConfigError(f"the run has ended ({self.status}): reset the environment")

    def _task_done(self, obs) -> bool:
        """Both rings threaded on their targets and released."""
        targets = self._targets
        for r in obs.rings:
            if r.holders or r.threaded_on != targets[r.name]:
                return False
        return True

    def _tools_clear(self) -> bool:
        w = self.world
        return all(w.tip_pose(a)[0][2] > B.PEG_HEIGHT + 0.003 for a in self.arms)
