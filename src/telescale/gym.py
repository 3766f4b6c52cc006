"""``telescale/ScalingPolicy-v0``: learn a scaling policy with the synthetic surgeon in the loop.

The paper's future work asks for scales set per operator and per delay. Here an agent sets each
arm's master-side scale (Eq. 1) every control period while the synthetic operator does the peg
transfer through the delayed link::

    import gymnasium as gym
    import telescale.gym  # registers the environment

    env = gym.make("telescale/ScalingPolicy-v0", delay_ms=750, render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

- **action** (2,) float32: the left and right arm's scale for the next ``period_s`` (0.1 s),
  within [``min_scale``, ``max_scale``] (0.05-0.6); translation only, orientation maps one to one;
- **observation** (21,) float32, what a controller at the console can know: per arm (left, right)
  the tool tip in the delayed camera frame (3, m, board frame), the commanded slave target before
  the delay (3), the hand's mean speed over the last period (1, m/s), the commanded target's
  distance to the nearest peg top (1, m), whether the delayed frame shows the tool holding a ring
  (1), the scale in force (1); and the fraction of the time limit used (1);
- **reward**: minus the weighted error (Table 1) scored during the period, minus ``time_cost``
  per simulated second (0.1: ten seconds cost one error point), the tuner's objective;
- **terminated**: the task is complete, the operator stopped (it gave up) or the physics
  diverged; **truncated**: the time limit (``time_limit``, 300 s);
- ``reset(seed=...)`` seeds the operator's noise (and the network's draws, with a ``channel``);
  ``participants="population"`` draws a new synthetic participant from the calibrated population
  at every reset, ``"typical"`` (default) keeps the population's typical one;
- ``policy="package.module:Name"``: your own scaling policy (:mod:`telescale.policies`); the action
  is then each arm's values of its tunable parameters (its fields with ``bounds``), left arm's
  first, and the scale slot of the observation is the policy's nominal scale at those values;
- ``render_mode="rgb_array"``: the endoscope image on the operator's screen (delayed), with the
  scales and the error so far. Needs offscreen GL (EGL or OSMesa, as the videos do).

``info`` carries the time, the weighted error so far and, at the end, the run's ``outcome``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Literal

import gymnasium
import numpy as np
from gymnasium import spaces

from telescale import board as B
from telescale.channel import ChannelModel
from telescale.config import TrialConfig
from telescale.delay import ms_to_s
from telescale.env import Observer, TeleopEnv
from telescale.errors import ConfigError, require
from telescale.operator.registry import make_operator
from telescale.policies import make_policy, policy_side, tunables
from telescale.scaling import ConstantScaling, Scaling

__all__ = ["ENV_ID", "OBS_DIM", "ScalingPolicyEnv"]

ENV_ID = "telescale/ScalingPolicy-v0"
OBS_DIM = 21


class _Screen(Observer):
    """Keeps the state of every camera frame the operator may still be shown (for render)."""

    def __init__(self) -> None:
        self.qpos: dict[int, np.ndarray] = {}

    def on_reset(self, env: TeleopEnv) -> None:
        self.qpos = {0: env.world.data.qpos.copy()}

    def on_frame(self, env: TeleopEnv) -> None:
        self.qpos[env.frames.captured - 1] = env.world.data.qpos.copy()
        shown = env.frames.shown_index
        for k in [k for k in self.qpos if k < shown]:
            del self.qpos[k]


class ScalingPolicyEnv(gymnasium.Env):
    """The agent sets each arm's scale every control period; the synthetic operator does the task.

    Args:
        delay_ms: round-trip delay [ms].
        period_s: control period of the agent [s] (a whole number of 1 ms ticks).
        min_scale: lower bound of the action.
        max_scale: upper bound of the action.
        initial_scale: the scale before the first action, and the one the operator expects.
        time_cost: reward cost per simulated second.
        time_limit: simulated seconds before truncation.
        participants: "typical" or "population" (a new participant each reset).
        channel: network jitter and loss (telescale.channel; default the ideal link).
        policy: a plug-in policy spec whose tunable parameters the action sets (None: the
            action is each arm's constant scale).
        render_mode: None or "rgb_array".
        width: width of rendered frames [px].
        height: height of rendered frames [px].
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        *,
        delay_ms: float = 750.0,
        period_s: float = 0.1,
        min_scale: float = 0.05,
        max_scale: float = 0.6,
        initial_scale: float = 0.2,
        time_cost: float = 0.1,
        time_limit: float = 300.0,
        participants: Literal["typical", "population"] = "typical",
        channel: ChannelModel | None = None,
        policy: str | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 360,
    ) -> None:
        require(
            isinstance(delay_ms, int | float) and 0 <= delay_ms <= 10_000,
            "delay_ms",
            delay_ms,
            "0 to 10000",
        )
        ticks = period_s * 1000.0
        require(
            isinstance(period_s, int | float) and 0.001 <= period_s <= 10 and ticks == round(ticks),
            "period_s",
            period_s,
            "a whole number of milliseconds, 0.001 to 10 s",
        )
        require(0 < min_scale < max_scale <= 5, "max_scale", max_scale, "> min_scale > 0, <= 5")
        require(
            min_scale <= initial_scale <= max_scale, "initial_scale", initial_scale, "in bounds"
        )
        require(
            isinstance(time_cost, int | float) and math.isfinite(time_cost) and time_cost >= 0,
            "time_cost",
            time_cost,
            ">= 0",
        )
        require(participants in ("typical", "population"), "participants", participants,
                "'typical' or 'population'")  # fmt: skip
        require(
            render_mode is None or render_mode in self.metadata["render_modes"],
            "render_mode",
            render_mode,
            "None or 'rgb_array'",
        )
        self.delay_s = ms_to_s(delay_ms)
        self.period_ticks = int(round(ticks))
        self.min_scale, self.max_scale = float(min_scale), float(max_scale)
        self.initial_scale = float(initial_scale)
        self.time_cost = float(time_cost)
        self.time_limit = float(time_limit)
        self.participants = participants
        self.channel = channel or ChannelModel()
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self.policy = None if policy is None else make_policy(policy)
        if self.policy is None:
            self.action_space = spaces.Box(min_scale, max_scale, shape=(2,), dtype=np.float32)
        else:
            box = tunables(self.policy)
            require(bool(box), "policy", policy, "a policy with at least one field with bounds")
            self._knobs = list(box)
            lo = np.array([box[k][0] for k in self._knobs] * 2, dtype=np.float32)
            hi = np.array([box[k][1] for k in self._knobs] * 2, dtype=np.float32)
            self.action_space = spaces.Box(lo, hi, dtype=np.float32)
        # Bounds: positions within a metre of the board, hand speeds up to 10 m/s.
        arm_lo = [-1.0] * 6 + [0.0, 0.0, 0.0, min_scale]
        arm_hi = [1.0] * 6 + [10.0, 2.0, 1.0, max_scale]
        self.observation_space = spaces.Box(
            np.array(arm_lo * 2 + [0.0], dtype=np.float32),
            np.array(arm_hi * 2 + [1.0], dtype=np.float32),
            dtype=np.float32,
        )
        self.env: TeleopEnv | None = None
        self._renderer = None
        self._screen = _Screen()
        self.outcome = None

    # -- Gymnasium API ----------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        trial_seed = int(self.np_random.integers(2**31 - 1)) if seed is None else int(seed)
        participant_seed = None
        if self.participants == "population":
            participant_seed = int(self.np_random.integers(2**31 - 1))
        config = TrialConfig(
            scaling=(
                Scaling(ConstantScaling(scale=self.initial_scale))
                if self.policy is None
                else Scaling(self.policy)
                if policy_side(self.policy) == "master"
                else Scaling(ConstantScaling(scale=self.initial_scale), self.policy)
            ),
            delay_s=self.delay_s,
            seed=trial_seed,
            participant_seed=participant_seed,
            time_limit=self.time_limit,
            channel=self.channel,
        )
        self.config = config
        watch = [self._screen] if self.render_mode == "rgb_array" else []
        env = self.env = TeleopEnv(config, watch)
        seen, _ = env.reset(seed=trial_seed)
        self.operator = make_operator(config, env)
        env.engage(self.operator.reset(seen))
        self.scale = np.full(2, self._nominal(config.scaling))
        self._hand = {a: np.zeros(3) for a in env.arms}
        self._speed = np.zeros(2)
        self._seen = seen
        self.outcome = None
        return self._observe(), self._info()

    def step(self, action):
        env = self.env
        if env is None:
            raise ConfigError("step() before reset(): reset the environment first")
        if self.outcome is not None:
            raise ConfigError("the episode has ended: reset the environment")
        a = np.asarray(action, dtype=float).reshape(-1)
        if self.policy is not None:
            self._set_policy(a)
        else:
            if a.shape != (2,) or not np.all(np.isfinite(a)):
                raise ConfigError(f"action={action!r} is invalid: expected 2 finite scales")
            self.scale = np.clip(a, self.min_scale, self.max_scale)
            for arm, s in zip(env.arms, self.scale, strict=True):
                env.chains[arm].set_master(ConstantScaling(scale=float(s)))
        err0, t0 = env.scorer.weighted_error, env.time
        end = min(env.n_max, env.n + self.period_ticks)
        before = {a: h.copy() for a, h in self._hand.items()}
        status, reason = None, ""
        terminated = truncated = False
        while env.n < end:
            ts, schedule = env.plan_block()
            m = min(len(ts), end - env.n)
            ticks, commands = self.operator.act_block(
                ts[:m], [(i, p) for i, p in schedule if i < m]
            )
            seen, _, terminated, truncated, _ = env.step_block(commands)
            self._seen = seen
            for arm in env.arms:
                self._hand[arm] = np.array(commands[arm].position[-1])
            if terminated:
                break
            if self.operator.done():
                status, reason = "incomplete", "the operator finished without completing the task"
                if getattr(self.operator, "gave_up", False):
                    reason = "the operator gave up (a target peg is down or too many retries)"
                terminated = True
                break
        elapsed = env.time - t0
        self._speed = np.array(
            [
                min(np.linalg.norm(self._hand[a] - before[a]) / max(elapsed, 1e-9), 10.0)
                for a in env.arms
            ]
        )
        reward = -float(env.scorer.weighted_error - err0) - self.time_cost * elapsed
        truncated = not terminated and env.n >= env.n_max
        info = self._info()
        if terminated or truncated:
            self.outcome = env.end(status, reason)
            info["outcome"] = self.outcome
            info["weighted_error"] = self.outcome.weighted_error
        return self._observe(), reward, terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array" or self.env is None:
            return None
        from telescale.render import ensure_gl

        ensure_gl()
        import cv2
        import mujoco

        env = self.env
        if self._renderer is None:
            self._model = env.world.model
            self._data = mujoco.MjData(self._model)
            self._model.vis.global_.offwidth = max(self._model.vis.global_.offwidth, self.width)
            self._model.vis.global_.offheight = max(self._model.vis.global_.offheight, self.height)
            self._renderer = mujoco.Renderer(self._model, self.height, self.width)
        shown = env.frames.shown_index
        qpos = self._screen.qpos.get(shown)
        self._data.qpos[:] = env.world.data.qpos if qpos is None else qpos
        mujoco.mj_kinematics(self._model, self._data)
        mujoco.mj_camlight(self._model, self._data)
        self._renderer.update_scene(self._data, "endoscope")
        img = np.ascontiguousarray(self._renderer.render())
        text = (
            f"t {env.time:5.1f} s  scale L {self.scale[0]:.2f} R {self.scale[1]:.2f}  "
            f"error {env.scorer.weighted_error}"
        )
        cv2.putText(img, text, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1,
                    cv2.LINE_AA)  # fmt: skip
        return img

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- observation ------------------------------------------------------------------------------

    def _observe(self) -> np.ndarray:
        env, seen = self.env, self._seen
        tops = B.peg_tops()
        rows = []
        for i, arm in enumerate(env.arms):
            target = env.chains[arm].target_master_side
            holding = any(arm in seen.holders[r] for r in seen.holders)
            rows += [
                *seen.tips[arm],
                *target,
                self._speed[i],
                float(np.min(np.linalg.norm(tops - target, axis=1))),
                float(holding),
                self.scale[i],
            ]
        rows.append(env.n / env.n_max)
        return np.asarray(rows, dtype=np.float32)

    def _nominal(self, scaling: Scaling) -> float:
        """The scale slot of the observation: the scaling's gain at rest, within the bounds."""
        return float(np.clip(scaling.nominal_scale(), self.min_scale, self.max_scale))

    def _set_policy(self, a: np.ndarray) -> None:
        """Each arm's plug-in policy at the action's parameter values (clipped to its box)."""
        k = len(self._knobs)
        if a.shape != (2 * k,) or not np.all(np.isfinite(a)):
            raise ConfigError(
                f"action={a.tolist()!r} is invalid: expected {2 * k} finite values "
                f"({', '.join(self._knobs)} per arm)"
            )
        a = np.clip(a, self.action_space.low, self.action_space.high)
        master = policy_side(self.policy) == "master"
        for i, arm in enumerate(self.env.arms):
            values = {n: float(v) for n, v in zip(self._knobs, a[i * k : (i + 1) * k], strict=True)}
            try:
                p = replace(self.policy, **values)
            except (TypeError, ValueError) as e:
                raise ConfigError(f"policy rejects {values}: {e}") from None
            if master:
                self.env.chains[arm].set_master(p)
                self.scale[i] = self._nominal(Scaling(p))
            else:
                self.env.chains[arm].set_slave(p)
                self.scale[i] = self._nominal(Scaling(ConstantScaling(scale=self.initial_scale), p))

    def _info(self) -> dict:
        env = self.env
        return {"time": env.time, "weighted_error": env.scorer.weighted_error, "tick": env.n}


def register() -> None:
    """Register ``telescale/ScalingPolicy-v0`` with Gymnasium (done on import)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="telescale.gym:ScalingPolicyEnv")


register()
