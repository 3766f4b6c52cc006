"""Imperfect networks: jitter, bursty loss and reordering on both directions, the slave's watchdog
and the operator's last image."""

from unittest import mock

import numpy as np
import pytest
from _scripts import assert_one_line_error, run_script

from telescale import preset
from telescale.channel import (
    ChannelModel,
    CommandChannel,
    FeedbackChannel,
    command_counts,
    command_schedule,
)
from telescale.delay import DelayLine
from telescale.env import TeleopEnv, frame_tick
from telescale.errors import ConfigError
from telescale.link import FrameQueue, Link
from telescale.operator import MasterCommand
from telescale.population import STARTING
from telescale.safety import SafetyFilter
from telescale.trial import TrialConfig, make_operator, run_trial

ROUGH = ChannelModel(jitter_s=0.02, loss=0.2, burst_s=0.15)  # bursts, reordering, both ways


def test_the_model_refuses_values_out_of_range():
    for kw in ({"loss": 0.6}, {"jitter_s": -0.001}, {"burst_s": float("nan")}):
        with pytest.raises(ConfigError, match=next(iter(kw))):
            ChannelModel(**kw)
    assert ChannelModel().ideal and not ChannelModel(loss=0.01).ideal


def test_gilbert_elliott_losses_have_the_asked_rate_and_burst_length():
    rng = np.random.default_rng(3)
    lost = ChannelModel(loss=0.1, burst_s=0.05).lost(rng, 2_000_000, 1000.0)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], lost.astype(np.int8), [0]])))
    bursts = edges[1::2] - edges[0::2]
    assert lost.mean() == pytest.approx(0.1, rel=0.1)
    assert bursts.mean() == pytest.approx(50.0, rel=0.15)  # 0.05 s at 1 kHz
    independent = ChannelModel(loss=0.1).lost(rng, 200_000, 1000.0)
    assert independent.mean() == pytest.approx(0.1, rel=0.05)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], independent.astype(np.int8), [0]])))
    assert (edges[1::2] - edges[0::2]).mean() < 1.2  # Bernoulli: bursts of 1/(1 - P)


def test_jitter_has_the_asked_spread_clip_and_correlation():
    rng = np.random.default_rng(4)
    iid = ChannelModel(jitter_s=0.0165).jitter(rng, 400_000, 1000.0)
    assert iid.std() == pytest.approx(0.0165, rel=0.02)
    assert np.abs(iid).max() <= 3 * 0.0165 + 1e-15
    assert abs(np.corrcoef(iid[1:], iid[:-1])[0, 1]) < 0.01
    slow = ChannelModel(jitter_s=0.0165, jitter_corr_s=0.1).jitter(rng, 400_000, 1000.0)
    assert slow.std() == pytest.approx(0.0165, rel=0.1)
    assert np.corrcoef(slow[100:], slow[:-100])[0, 1] == pytest.approx(np.exp(-1), abs=0.05)


def test_the_ideal_model_gives_the_fixed_delay_line_bit_for_bit():
    applied, arrive = command_schedule(ChannelModel(), 0, 2000, 375, 1000.0)
    packets = CommandChannel(applied, 375, np.zeros(3))
    fixed = DelayLine(375, np.zeros(3))
    xs = np.random.default_rng(0).standard_normal((2000, 3))
    assert np.array_equal(packets.push_many(xs[:700]), fixed.push_many(xs[:700]))
    for x in xs[700:]:
        assert np.array_equal(packets.push(x), fixed.push(x))
    counts = command_counts(applied, arrive, 2000, 375, 1000.0)
    assert counts["lost"] == counts["stale"] == counts["reordered"] == counts["held"] == 0


def test_the_ideal_model_shows_the_frames_of_the_fixed_queue():
    dt, fps, lag = 1e-3, 30.0, 11
    fixed = FrameQueue(lag, 0)
    packets = FeedbackChannel(ChannelModel(), 0, lag, fps, dt, 0, horizon_s=20.0)
    j = 1
    for n in range(1, 20_000):
        if n * dt + 1e-9 >= j / fps:
            fixed.push(j)
            packets.push(j, n)
            j += 1
        packets.deliver(n)
        assert packets.seen() == fixed.seen()


def test_the_watchdog_applies_only_arrived_commands_newest_first_and_holds_through_loss():
    model = ChannelModel(jitter_s=0.03, loss=0.3, burst_s=0.2)
    count, samples = 30_000, 250
    applied, arrive = command_schedule(model, 7, count, samples, 1000.0)
    line = CommandChannel(applied, samples, np.array([-1.0]))
    out = line.push_many(np.arange(count, dtype=float)[:, None])[:, 0].astype(int)
    arrived_by = {}
    for seq, tick in enumerate(arrive):
        if tick >= 0:
            arrived_by.setdefault(int(tick), []).append(seq)
    newest = -1
    for tick in range(count):
        newest = max([newest, *arrived_by.get(tick, [])])
        assert out[tick] == newest  # the newest arrived, never an older one after it
    assert np.all(np.diff(out) >= 0)
    counts = command_counts(applied, arrive, count, samples, 1000.0)
    assert counts["lost"] > 0.2 * count and counts["reordered"] > 0 and counts["stale"] > 0
    assert counts["longest_hold_ms"] > 200  # a burst of loss: the slave held one command


def test_frames_lost_or_overtaken_leave_the_operator_the_last_image():
    dt, fps = 1e-3, 30.0
    fb = FeedbackChannel(ROUGH, 5, 11, fps, dt, 0, horizon_s=60.0)
    j, shown = 1, []
    for n in range(1, 60_000):
        if n * dt + 1e-9 >= j / fps:
            fb.push(j, n)
            j += 1
        elif n >= fb.next_arrival:
            fb.deliver(n)
        shown.append(fb.seen())
    shown = np.array(shown)
    assert np.all(np.diff(shown) >= 0)  # never an older frame after a newer one
    changes = np.flatnonzero(np.diff(shown))
    assert fb.counts["lost"] > 0.1 * fb.counts["sent"] and fb.counts["stale"] > 0
    assert np.diff(changes).max() > 0.3 / dt  # a loss burst: one image for over 0.3 s


def _rough_env(model, time_limit=25.0, seed=1):
    # OPERATOR_MODEL.md's median participant, not the fitted population's: what these tests
    # check is the channel and the watchdog, whatever a recalibration does to the operator.
    cfg = TrialConfig(
        scaling=preset("velocity"),
        delay_s=0.5,
        time_limit=time_limit,
        channel=model,
        seed=seed,
        participant=STARTING.typical(),
    )
    return cfg, TeleopEnv(cfg)


def test_plan_block_says_what_the_operator_will_see_on_a_packet_channel():
    cfg, env = _rough_env(ROUGH, time_limit=6.0)
    env.reset(seed=2)
    hold = {a: MasterCommand(np.zeros(3), env.world.down_quat(), 0.6) for a in env.arms}
    changes = 0
    while env.n < env.n_max:
        ts, schedule = env.plan_block()
        assert len(ts) >= 1
        for i in range(len(ts)):
            in_force = [p for first, p in schedule if first <= i][-1]
            assert env.frames.seen() is in_force
            env.step(hold)
        changes += len(schedule) - 1
    assert changes > 20


def test_through_faults_the_slave_keeps_its_speed_limit_and_holds_still():
    cfg, env = _rough_env(ROUGH)
    seen, _ = env.reset(seed=cfg.seed)
    op = make_operator(cfg, env)
    env.engage(op.reset(seen))
    chain_out = {a: [] for a in env.arms}
    sent = {a: [] for a in env.arms}
    real = SafetyFilter.step_block

    def spy(self, position, jaw):
        chain_out[self.arm].append(np.array(position))
        out = real(self, position, jaw)
        sent[self.arm].append(np.array(out[0]))
        return out

    with mock.patch.object(SafetyFilter, "step_block", spy):
        while True:
            ts, schedule = env.plan_block()
            _, commands = op.act_block(ts, schedule)
            *_, terminated, truncated, _ = env.step_block(commands)
            if terminated or truncated or op.done():
                break
    out = env.end()
    applied = env.link._applied[: env.n]
    held = np.flatnonzero(np.diff(applied) == 0) + 1  # ticks with no newer command applied
    limit = cfg.safety.max_tip_speed * env.dt
    jumps = {}
    for arm in env.arms:
        target = np.concatenate(chain_out[arm])
        tip = np.concatenate(sent[arm])
        steps = np.linalg.norm(np.diff(tip, axis=0), axis=1)
        assert steps.max() <= limit * (1 + 1e-9)  # never faster than the limit
        assert np.array_equal(target[held], target[held - 1])  # held through the loss
        jumps[arm] = float(np.linalg.norm(np.diff(target, axis=0), axis=1).max())
    # Commands did return in jumps (on an arm that moved through a loss), and the limit took them.
    assert max(jumps.values()) > limit, jumps
    assert out.link["commands"]["longest_hold_ms"] > 100 and out.link["frames"]["lost"] > 0
    assert sum(out.limits[a]["tip_speed"] for a in env.arms) > 0


def test_a_trial_on_a_rough_network_is_reproducible_and_seeded():
    cfg, _ = _rough_env(ROUGH, time_limit=12.0)
    a, b = run_trial(cfg).to_dict(), run_trial(cfg).to_dict()
    other = run_trial(TrialConfig(**{**cfg.__dict__, "seed": 2})).to_dict()
    for d in (a, b, other):
        d.pop("wall_seconds")
    assert a == b
    assert a["link"] != other["link"]
    assert a["config"]["channel"] == {
        "jitter_s": 0.02,
        "loss": 0.2,
        "burst_s": 0.15,
        "jitter_corr_s": 0.0,
        "jitter_ms": 20.0,
    }


def test_an_ideal_link_run_on_the_packet_path_changes_no_result():
    cfg = TrialConfig(scaling=preset("positional"), delay_s=0.75, time_limit=15.0)
    a = run_trial(cfg).to_dict()
    with mock.patch.object(Link, "ideal", property(lambda self: False)):
        b = run_trial(cfg).to_dict()
    assert b.pop("link")["commands"]["held"] == 0 and a.pop("link") == {}
    a.pop("wall_seconds"), b.pop("wall_seconds")
    assert a == b


def test_frame_tick_and_the_feedback_channel_agree_on_when_a_frame_is_due():
    fb = FeedbackChannel(ChannelModel(), 0, 11, 30.0, 1e-3, 0, horizon_s=2.0)
    for j in range(1, 40):
        assert fb.due_tick(j, 0.0, 0) == frame_tick((j + 11) / 30.0, 1e-3, -1)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--loss", "0.7"], "--loss 0.7 is invalid: expected 0 to 0.5"),
        (["--jitter", "-3"], "--jitter: '-3' must be >= 0"),
        (["--jitter", "1500"], "--jitter 1500 is invalid: expected 0 to 1000 ms"),
        (["--burst", "0.2"], "--burst 0.2 needs --loss P > 0"),
        (["--jitter-corr", "0.1"], "--jitter-corr 0.1 needs --jitter MS > 0"),
    ],
)
def test_bad_network_flags_get_a_one_line_error(flags, message):
    assert_one_line_error(run_script("run_trial.py", *flags), message)


def test_the_log_records_the_frame_on_the_operators_screen_for_the_video():
    cfg, _ = _rough_env(ROUGH, time_limit=8.0)
    log: dict = {}
    run_trial(cfg, log=log)
    seen = log["frame_seen"]
    k = np.arange(len(seen))
    assert np.all(np.diff(seen) >= 0) and np.all(seen <= k)
    assert not np.array_equal(seen, np.maximum(k - int(log["feedback_frames"]), 0))
    ideal: dict = {}
    run_trial(TrialConfig(delay_s=0.5, time_limit=3.0), log=ideal)
    k = np.arange(len(ideal["frame_seen"]))
    assert np.array_equal(ideal["frame_seen"], np.maximum(k - int(ideal["feedback_frames"]), 0))
