"""The predictive display: a ghost of each tool where the commands sent so far will put it."""

import numpy as np
import pytest
from _scripts import assert_one_line_error, run_script

from telescale import preset
from telescale.env import TeleopEnv
from telescale.errors import ConfigError
from telescale.render import GLUnavailable, StateLog, TrialRenderer, ensure_gl
from telescale.study import StudyConfig, display_for, protocol, scaling_for
from telescale.trial import TrialConfig, make_operator, run_trial, state_log

try:
    ensure_gl()
    HAVE_GL = True
except GLUnavailable:  # pragma: no cover - depends on the machine
    HAVE_GL = False


def _run(config, until=25.0):
    """Run the loop by hand; per block the operator's and the environment's ghosts, and per tick
    the environment's ghost and the chain's slave target before the safety filter."""
    env = TeleopEnv(config)
    seen, _ = env.reset(seed=config.seed)
    op = make_operator(config, env)
    env.engage(op.reset(seen))
    pairs, ghost, target = [], {a: [] for a in env.arms}, {a: [] for a in env.arms}
    while env.time < until:
        ts, schedule = env.plan_block()
        _, commands = op.act_block(ts, schedule)
        *_, terminated, truncated, _ = env.step_block(commands)
        pairs.append(({a: op.ghosts[a].target for a in env.arms}, env.ghosts()))
        for a in env.arms:
            ghost[a].append(env._ghost_rows[a])
            target[a].append(env.block.sent[a])
        if terminated or truncated or op.done():
            break
    return env, pairs, {a: np.concatenate(v) for a, v in ghost.items()}, target


@pytest.mark.parametrize("scenario", ["c=0.2", "velocity", "positional"])
def test_the_operator_sees_the_ghost_the_console_draws_bit_for_bit(scenario):
    cfg = TrialConfig(scaling=preset(scenario), delay_s=0.75, display="predictive", seed=4)
    _, pairs, _, _ = _run(cfg, until=12.0)
    assert len(pairs) > 20
    for ours, env_side in pairs:
        for arm in ours:
            assert np.array_equal(ours[arm], env_side[arm])


def test_the_ghost_is_where_the_slave_will_be_half_a_round_trip_later():
    cfg = TrialConfig(scaling=preset("c=0.2"), delay_s=0.5, display="predictive", seed=1)
    env, _, ghost, sent = _run(cfg, until=20.0)
    h = env.link.command_samples  # 250 ticks
    for arm in env.arms:
        slave = np.concatenate(sent[arm])
        moved = np.linalg.norm(np.diff(slave, axis=0), axis=1).sum() > 0.01  # path > 1 cm
        # Where the safety filter let the command through, the slave target at n + h is the
        # ghost at n (tip speed well under the limit at c = 0.2).
        assert moved and np.array_equal(slave[h:], ghost[arm][:-h])
        assert sum(env.guards[arm].counts.values()) == 0


@pytest.mark.slow  # over 30 s on 2 cores: CI runs it with -m slow
def test_a_predictive_display_shortens_the_delayed_trial():
    base = dict(scaling=preset("c=0.2"), delay_s=0.75, seed=0, time_limit=200.0)
    delayed = run_trial(TrialConfig(**base))
    predictive = run_trial(TrialConfig(**base, display="predictive"))
    assert delayed.completed and predictive.completed
    assert predictive.time_s < 0.8 * delayed.time_s
    assert predictive.config["display"] == "predictive"


def test_the_display_is_a_config_field_with_its_choices():
    with pytest.raises(ConfigError, match="display"):
        TrialConfig(display="ghostly")
    assert TrialConfig().to_dict()["display"] == "delayed"


def test_the_study_knows_a_predictive_scenario():
    assert display_for("predictive") == "predictive" and display_for("c=0.2") == "delayed"
    assert scaling_for("predictive") == preset("c=0.2")
    assert scaling_for("predictive velocity") == preset("velocity")
    specs = protocol(StudyConfig(participants=2, scenarios=("c=0.2", "predictive")))
    assert {s.scenario for s in specs} == {"c=0.2", "predictive"}
    with pytest.raises(ConfigError, match="scenario"):
        StudyConfig(scenarios=("predictive nope",))


@pytest.mark.skipif(not HAVE_GL, reason="no offscreen OpenGL backend")
def test_the_ghost_shows_in_the_video():
    cfg = TrialConfig(
        scaling=preset("c=0.2"), delay_s=0.75, display="predictive", time_limit=8.0, seed=0
    )
    log: dict = {}
    run_trial(cfg, log=log)
    sl = state_log(log, cfg)
    assert sl.ghost is not None and sl.ghost.shape == (len(sl), 2, 3)
    plain = StateLog(
        sl.t, sl.qpos, sl.scale, sl.errors, sl.config, sl.episodes, sl.feedback_frames, sl.seen
    )
    k = len(sl) - 1
    with TrialRenderer(sl, "operator", 320, 180, hud=False) as r:
        with_ghost = r.frame(k).astype(int)
    with TrialRenderer(plain, "operator", 320, 180, hud=False) as r:
        without = r.frame(k).astype(int)
    diff = with_ghost - without
    changed = np.abs(diff).sum(axis=2) > 30
    assert changed.sum() > 50  # the ghosts are drawn
    assert diff[changed][:, 1].mean() > diff[changed][:, 0].mean()  # and they are green


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--display", "ghost"], "invalid choice: 'ghost'"),
        (["--display", "predictive", "--operator", "network"], "not drawn in the live window"),
    ],
)
def test_bad_display_flags_get_a_one_line_error(flags, message):
    assert_one_line_error(run_script("run_trial.py", *flags), message)
