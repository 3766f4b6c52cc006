"""The stepped environment and its link: one clock, Gymnasium's conventions, the same results
one tick at a time as in blocks."""

import numpy as np
import pytest

from telescale import preset
from telescale.env import Observer, TeleopEnv, frame_tick
from telescale.errors import ConfigError
from telescale.link import FrameQueue, Link
from telescale.observers import TimeSeriesLog
from telescale.operator import MasterCommand
from telescale.trial import TrialConfig, make_operator, run_trial


def test_frame_queue_shows_the_frame_captured_lag_frames_ago():
    q = FrameQueue(3, "f0")
    assert [q.seen(i) for i in range(4)] == ["f0"] * 4
    for k in range(1, 6):
        q.push(f"f{k}")
    assert q.seen() == "f2" and q.newest() == "f5" and q.captured == 6
    assert [q.seen(i) for i in range(4)] == ["f2", "f3", "f4", "f5"]


def test_link_delays_commands_by_half_the_round_trip_in_samples():
    link = Link(0.75, 1000.0, 30.0)
    assert (link.command_samples, link.frame_lag) == (375, 11)
    ch = link.command_channel(np.zeros(2))
    out = [ch.push(np.array([k, -k], float))[0] for k in range(1, 400)]
    assert out[:375] == [0.0] * 375 and out[375] == 1.0


class _Ticks(Observer):
    def __init__(self):
        self.frames, self.observed = [], 0

    def on_frame(self, env):
        self.frames.append(env.n)

    def on_observe(self, env):
        self.observed += 1


def test_every_periodic_event_is_a_function_of_the_tick_count():
    watch = _Ticks()
    env = TeleopEnv(TrialConfig(time_limit=0.2), [watch])
    env.reset(seed=0)
    hold = {a: MasterCommand(np.zeros(3), env.world.down_quat(), 0.6) for a in env.arms}
    truncated = False
    while not truncated:
        *_, truncated, _ = env.step(hold)
    assert watch.frames == [34, 67, 100, 134, 167, 200]  # j / 30 s rounded up to the 1 ms tick
    assert watch.frames == [frame_tick(j / 30, 1e-3, 0) for j in range(1, 7)]
    assert watch.observed == 20  # every 10 ticks at 100 Hz
    assert env.end().status == "time_limit"


def test_a_period_that_is_not_a_whole_number_of_ticks_is_refused():
    with pytest.raises(ConfigError, match="observe_hz=300"):
        TeleopEnv(TrialConfig(observe_hz=300.0))


def test_stepping_out_of_order_is_a_clear_error():
    env = TeleopEnv(TrialConfig(time_limit=0.01))
    hold = {"left": MasterCommand(np.zeros(3), np.array([1.0, 0, 0, 0]), 0.6)}
    with pytest.raises(ConfigError, match="reset"):
        env.step(hold)
    env.reset()
    hold["right"] = hold["left"]
    for _ in range(10):
        env.step(hold)
    with pytest.raises(ConfigError, match="ended"):
        env.step(hold)
    with pytest.raises(ConfigError, match="engage"):
        env.engage(hold)


def test_one_tick_at_a_time_gives_what_run_trial_gives_in_blocks():
    """A synthetic operator at 750 ms, stepped tick by tick through env.step, against run_trial's
    camera-frame blocks: the same log and the same score, bit for bit."""
    cfg = TrialConfig(scaling=preset("c=0.2"), delay_s=0.75, time_limit=10.0, seed=3)
    blocks: dict = {}
    r = run_trial(cfg, log=blocks)
    ticks: dict = {}
    env = TeleopEnv(cfg, [TimeSeriesLog(ticks)])
    seen, _ = env.reset(seed=cfg.seed)
    op = make_operator(cfg, env)
    env.engage(op.reset(seen))
    terminated = truncated = False
    while not (terminated or truncated):
        seen, _, terminated, truncated, _ = env.step(op.act((env.n + 1) * env.dt, seen))
    out = env.end()
    assert out.weighted_error == r.weighted_error and round(out.time_s, 6) == r.time_s
    assert np.ptp(blocks["tip_left"], axis=0).max() > 0.005  # the tools really moved
    assert set(blocks) == set(ticks)
    for k in blocks:
        np.testing.assert_array_equal(blocks[k], ticks[k], err_msg=k)


def test_reward_is_minus_the_error_scored_in_the_step():
    env = TeleopEnv(TrialConfig(time_limit=3.0))
    env.reset()
    down = env.world.down_quat()
    total = 0.0
    for n in range(2500):  # push the left tool straight down into the board (c = 0.2)
        hand = np.array([-0.05, -0.04, -0.25 * min(n / 2000, 1.0)])
        hand[:2] *= min(n / 500, 1.0)
        act = {
            "left": MasterCommand(hand, down, 0.0),
            "right": MasterCommand(np.zeros(3), down, 0.6),
        }
        _, reward, terminated, truncated, info = env.step(act)
        total += reward
        assert info["weighted_error"] == -total
    assert total == -2.0  # one touch_ground


def _drive(scaling, right_hand, ticks=1500):
    """Move the left hand toward the board centre while the right hand sits at ``right_hand``;
    return the left arm's slave scales and slave targets per tick."""
    env = TeleopEnv(TrialConfig(scaling=scaling, time_limit=ticks / 1000))
    env.reset()
    down = env.world.down_quat()
    scales, targets = [], []
    for n in range(ticks):
        left = np.array([0.12, 0.08, -0.04]) * min(n / 1000, 1.0)  # tip toward (0.046, 0.044)
        act = {
            "left": MasterCommand(left, down, 0.6),
            "right": MasterCommand(np.asarray(right_hand, float), down, 0.6),
        }
        env.step(act)
        scales.append(env.scales()["left"][1])
        targets.append(env.chains["left"].target)
    return np.array(scales), np.array(targets)


def test_positional_arms_slows_the_slave_near_the_other_tool_and_only_there():
    from telescale.scaling import ArmAwarePositionalScaling, Scaling

    # The right tool parked at home (far from the left's path): the same motion, bit for bit.
    s_pos, t_pos = _drive(preset("positional"), [0.0, 0.0, 0.0])
    s_arm, t_arm = _drive(preset("positional-arms"), [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(t_pos, t_arm)
    # The right tool brought over the board centre, where the left tool is going: slower there.
    near = [-0.16, 0.08, -0.04]  # tip from (0.078, 0.028) toward (0.046, 0.044)
    s_near, _ = _drive(preset("positional-arms"), near)
    s_pegs, _ = _drive(preset("positional"), near)
    assert s_near[-1] < s_pegs[-1] - 0.1 and s_near.min() >= 0.5
    assert preset("positional-arms").mode == "positional-arms"
    again = Scaling.from_dict(preset("positional-arms").to_dict())
    assert isinstance(again.slave, ArmAwarePositionalScaling)
    assert preset("velocity-positional").mode == "velocity-positional"
