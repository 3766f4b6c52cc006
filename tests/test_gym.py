"""telescale/ScalingPolicy-v0: the Gymnasium environment of a learned scaling policy."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import telescale.gym  # noqa: F401  (registers the environment)
from telescale import preset
from telescale.errors import ConfigError
from telescale.render import GLUnavailable, ensure_gl
from telescale.trial import TrialConfig, run_trial

try:
    ensure_gl()
    HAVE_GL = True
except GLUnavailable:  # pragma: no cover - depends on the machine
    HAVE_GL = False


def test_the_environment_passes_gymnasiums_checker():
    env = gym.make("telescale/ScalingPolicy-v0", time_limit=5.0)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.skipif(not HAVE_GL, reason="no offscreen OpenGL backend")
def test_it_renders_the_operators_delayed_view():
    env = gym.make("telescale/ScalingPolicy-v0", time_limit=5.0, render_mode="rgb_array")
    check_env(env.unwrapped)
    env.reset(seed=0)
    first = env.render()
    for _ in range(10):
        env.step(np.array([0.3, 0.3], np.float32))
    img = env.render()
    assert img.shape == (360, 640, 3) and img.dtype == np.uint8 and img.std() > 10
    assert not np.array_equal(img, first)
    env.close()


def test_a_random_policy_runs_an_episode_to_its_end():
    env = gym.make("telescale/ScalingPolicy-v0", delay_ms=750, time_limit=30.0)
    env.action_space.seed(0)
    obs, _ = env.reset(seed=1)
    steps, total = 0, 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        steps, total = steps + 1, total + reward
        if terminated or truncated:
            break
    outcome = info["outcome"]
    assert steps == 300 and truncated and outcome.status == "time_limit"
    assert total == pytest.approx(-outcome.weighted_error - 0.1 * 30.0)
    with pytest.raises(ConfigError, match="episode has ended"):
        env.unwrapped.step(np.array([0.2, 0.2]))


@pytest.mark.slow  # 15 s or more on 2 cores: CI runs it with -m slow
def test_a_constant_action_is_the_constant_scale_trial():
    env = gym.make("telescale/ScalingPolicy-v0", time_limit=40.0).unwrapped
    env.reset(seed=3)
    while True:
        *_, terminated, truncated, info = env.step(np.array([0.2, 0.2], np.float32))
        if terminated or truncated:
            break
    trial = run_trial(TrialConfig(scaling=preset("c=0.2"), delay_s=0.75, time_limit=40.0, seed=3))
    ours = info["outcome"]
    assert [e.to_dict() for e in ours.episodes] == [e.to_dict() for e in trial.episodes]
    assert ours.weighted_error == trial.weighted_error and ours.counts == trial.counts


def test_the_same_seed_and_actions_give_the_same_episode():
    def run(seed):
        env = gym.make("telescale/ScalingPolicy-v0", time_limit=8.0, participants="population")
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for k in range(40):
            obs, r, *_ = env.step(np.array([0.1 + 0.01 * (k % 7), 0.3], np.float32))
            out += [obs, np.array([r])]
        return np.concatenate(out)

    assert np.array_equal(run(5), run(5))
    assert not np.array_equal(run(5), run(6))


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"period_s": 0.0005}, "period_s"),
        ({"delay_ms": -1}, "delay_ms"),
        ({"render_mode": "human"}, "render_mode"),
        ({"participants": "all"}, "participants"),
    ],
)
def test_bad_settings_are_refused(kw, match):
    with pytest.raises(ConfigError, match=match):
        telescale.gym.ScalingPolicyEnv(**kw)


def test_a_bad_action_is_refused():
    env = telescale.gym.ScalingPolicyEnv(time_limit=2.0)
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="action"):
        env.step(np.array([np.nan, 0.2]))
