"""Operator tests: motion primitives, noise, clutching and waiting under delay without physics;
haste, bimanual hand-offs, creep, aiming and letting go through trials in the scene."""

import contextlib
import math
from dataclasses import replace

import numpy as np
import pytest

from telescale import board as B
from telescale.errors import ConfigError
from telescale.operator import (
    MappingBelief,
    Participant,
    Percept,
    SyntheticOperator,
    load_master_csv,
)
from telescale.operator.motion import MIN_JERK_PEAK, Submovement, Tremor, min_jerk
from telescale.operator.replay import ReplayOperator
from telescale.population import sample_participant
from telescale.scaling import Scaling


def test_min_jerk_profile_boundaries_symmetry_and_peak_speed():
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == 1.0 and min_jerk(0.5) == pytest.approx(0.5)
    s = np.linspace(0, 1, 10001)
    y = np.array([min_jerk(v) for v in s])
    np.testing.assert_allclose(y + y[::-1], 1.0, atol=1e-12)  # symmetric about the midpoint
    v = np.gradient(y, s)
    assert v.max() == pytest.approx(MIN_JERK_PEAK, rel=1e-3)
    assert abs(v[0]) < 1e-6 and abs(v[-1]) < 1e-6  # starts and ends at rest


def test_submovement_interpolates_position_and_jaw():
    m = Submovement(1.0, 2.0, np.zeros(3), np.array([0.1, 0.0, 0.0]), 0.0, 1.0)
    p, j, s = m.at(2.0)
    assert p[0] == pytest.approx(0.05) and j == pytest.approx(0.5) and s == pytest.approx(0.5)
    assert m.at(5.0)[0][0] == pytest.approx(0.1)


def test_tremor_has_the_requested_rms_and_8_to_12_hz():
    rng = np.random.default_rng(0)
    tr = Tremor(1e-4, rng)
    t = np.arange(0, 20, 0.001)
    x = np.array([tr.at(v) for v in t])
    rms = math.sqrt(float(np.mean(np.sum(x**2, axis=1))))
    assert rms == pytest.approx(1e-4, rel=0.1)
    spec = np.abs(np.fft.rfft(x[:, 0]))
    freqs = np.fft.rfftfreq(len(t), 0.001)
    assert 8.0 <= freqs[np.argmax(spec)] <= 12.0


def _percept(t=0.0):
    ring = B.RING_RADIUS * np.column_stack(
        [
            np.cos(np.linspace(0, 2 * np.pi, 17)[:-1]),
            np.sin(np.linspace(0, 2 * np.pi, 17)[:-1]),
            np.zeros(16),
        ]
    )
    return Percept(
        time=t,
        tips={"left": np.array([0.022, 0.028, 0.045]), "right": np.array([0.078, 0.028, 0.045])},
        jaws={"left": 0.6, "right": 0.6},
        rings={"ring_front": ring + [0.03, 0.04, 0.001], "ring_back": ring + [0.03, 0.06, 0.001]},
        holders={"ring_front": frozenset(), "ring_back": frozenset()},
        threaded={"ring_front": "peg_front_left", "ring_back": "peg_back_left"},
        pegs_down=frozenset(),
    )


def _operator(participant=None, delay=0.0, scaling=None, seed=0):
    return SyntheticOperator(
        participant or Participant(),
        scaling or Scaling.from_params("constant", scale=0.2),
        delay_s=delay,
        rng=np.random.default_rng(seed),
    )


def _planned_endpoint_spread(k_v, speed_scale):
    p = Participant(
        k_v=k_v, v_peak=0.35 * speed_scale, tremor_rms=0.0, sigma_lateral=0, sigma_depth=0
    )
    ends = []
    for seed in range(40):
        op = _operator(p, seed=seed)
        op.reset(_percept())
        # The first arm move of the plan is the left arm's rise and reach; sample where it ends.
        t = 0.0
        while op.hands["left"].move is None and t < 2:
            t += 0.001
            op.act(t, _percept(0.0))
        mv = op.hands["left"].move
        ends.append(mv.p1 - mv.p0)
    ends = np.array(ends)
    return float(np.mean(np.std(ends, axis=0)))


def test_endpoint_noise_grows_with_hand_speed():
    slow = _planned_endpoint_spread(0.04, 0.5)
    fast = _planned_endpoint_spread(0.04, 2.0)
    none = _planned_endpoint_spread(0.0, 2.0)
    assert none < 1e-9 < slow < fast


def test_wait_under_delay_is_a_share_of_the_round_trip_plus_reaction():
    p = Participant(w=0.6, tau_h=0.25, lam=0.0)
    assert _operator(p, delay=0.75).wait == pytest.approx(0.6 * 0.75 + 0.25)
    assert _operator(p, delay=0.0).wait == pytest.approx(0.25)
    slow = Participant(lam=1.0)
    assert _operator(slow, delay=0.5).v_peak == pytest.approx(0.35 / 1.5)


def test_clutching_recentres_the_hand_when_it_would_leave_the_workspace():
    p = Participant(r_ws=0.05, tremor_rms=0.0, k_v=0.0, sigma_lateral=0, sigma_depth=0)
    op = _operator(p, scaling=Scaling.from_params("constant", scale=0.1))
    op.reset(_percept())
    saw_clutch, max_r = False, 0.0
    t = 0.0
    for _ in range(6000):
        t += 0.001
        cmd = op.act(t, _percept(t))["left"]
        saw_clutch |= cmd.clutch
        max_r = max(max_r, float(np.linalg.norm(cmd.position)))
    assert saw_clutch
    assert max_r <= p.r_ws * 1.02


def test_back_to_back_moves_start_where_the_hand_is():
    """A move the plan schedules at the tick the previous one ends starts from that move's end:
    hand position and jaw are continuous (a regression: they used to jump back to the previous
    move's start, re-closing a jaw that had just opened)."""
    p = Participant(r_ws=0.05, tremor_rms=0.0, k_v=0.0, sigma_lateral=0, sigma_depth=0)
    op = _operator(p, scaling=Scaling.from_params("constant", scale=0.1))
    prev = op.reset(_percept())["left"]
    t, max_step, max_jaw_step, moves = 0.0, 0.0, 0.0, {}
    for _ in range(8000):
        t += 0.001
        cmd = op.act(t, _percept(t))["left"]
        max_step = max(max_step, float(np.linalg.norm(cmd.position - prev.position)))
        max_jaw_step = max(max_jaw_step, abs(cmd.jaw - prev.jaw))
        move = op.hands["left"].move
        if move is not None:
            moves[id(move)] = move  # kept alive, so that no later move can reuse its id
        prev = cmd
    assert len(moves) >= 4  # chunks, clutches and jaw moves followed one another
    assert max_step < 0.004  # under 4 m/s: no teleport of the hand
    assert max_jaw_step < 0.02  # under 20 rad/s


def test_belief_inverts_each_mapping():
    at = np.array([0.05, 0.02, 0.03])
    unit = np.array([1.0, 0.0, 0.0])
    const = MappingBelief(Scaling.from_params("constant", scale=0.2))
    assert const.hand_distance(0.01, 0.5, at, unit) == pytest.approx(0.05, rel=1e-6)
    vel = MappingBelief(Scaling.from_params("velocity", velocity_unit="si"))
    d = vel.hand_distance(0.02, 1.0, at, unit)
    # v1 D + v2 * 10/7 * D^2 / T = s for a minimum-jerk hand move
    assert 0.1 * d + 100 * (10 / 7) * d * d / 1.0 == pytest.approx(0.02, rel=2e-3)
    biased = MappingBelief(Scaling.from_params("constant", scale=0.2), feel_error=0.25)
    assert biased.hand_distance(0.01, 0.5, at, unit) == pytest.approx(0.04, rel=1e-6)


def test_sample_participant_is_reproducible_and_in_range():
    a = sample_participant(np.random.default_rng(3))
    b = sample_participant(np.random.default_rng(3))
    assert a == b
    assert 0 <= a.rho <= 1 and 0 <= a.w <= 1 and a.v_peak > 0


@pytest.mark.parametrize(
    "field, value", [("w", 1.5), ("tau_h", 0.0), ("v_peak", float("nan")), ("f", 2.0)]
)
def test_bad_participant_rejected(field, value):
    with pytest.raises(ConfigError, match=field):
        Participant(**{field: value})


def test_replay_csv_parses_and_interpolates(tmp_path):
    f = tmp_path / "m.csv"
    f.write_text("t,arm,x,y,z,jaw\n0,left,0,0,0,0.5\n1,left,0.1,0,0,0.1\n0,right,0,0,0,0.6\n")
    tracks = load_master_csv(f)
    assert set(tracks) == {"left", "right"}
    op = ReplayOperator(f)
    cmd = op.act(0.5, _percept())["left"]
    assert cmd.position[0] == pytest.approx(0.05) and cmd.jaw == pytest.approx(0.3)
    assert not op.done() and op.act(2.0, _percept()) and op.done()


@pytest.mark.parametrize(
    "text, match",
    [
        ("t,arm,x,y\n", "lacks columns"),
        ("t,arm,x,y,z,jaw\n0,middle,0,0,0,0\n", "arm='middle'"),
        ("t,arm,x,y,z,jaw\n0,left,a,0,0,0\n", "not a number"),
        ("t,arm,x,y,z,jaw\n0,left,nan,0,0,0\n", "finite"),
        ("t,arm,x,y,z,jaw\n1,left,0,0,0,0\n0,left,0,0,0,0\n", "back in time"),
        ("t,arm,x,y,z,jaw\n", "no rows"),
        ("t,arm,x,y,z,jaw,qw\n0,left,0,0,0,0,1\n", "qw, qx, qy, qz"),
        ("t,arm,x,y,z,jaw,clutch\n0,left,0,0,0,0,3\n", "clutch"),
    ],
)
def test_bad_replay_csv_is_a_clear_error(tmp_path, text, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_master_csv(f)


def test_hand_drift_is_a_random_walk_in_the_commands():
    sigma, T = 0.002, 3.0
    p = Participant(sigma_drift=sigma, tremor_rms=0.0, sigma_lateral=0, sigma_depth=0)
    ends = []
    for seed in range(24):
        op = _operator(p, seed=seed)
        op.reset(_percept())
        t = 0.0
        for _ in range(int(T / 0.001)):
            t += 0.001
            cmd = op.act(t, _percept(0.0))["left"]
        h = op.hands["left"]
        nominal = h.pos if h.move is None else h.move.at(t)[0]
        np.testing.assert_allclose(cmd.position, nominal + op.drift["left"], atol=1e-15)
        ends.append(op.drift["left"])
    spread = float(np.std(np.array(ends)))  # over seeds and axes
    assert 0.7 * sigma * np.sqrt(T) < spread < 1.3 * sigma * np.sqrt(T)


def _twist_angles(participant, delay, seed, until=6.0):
    """Angle [rad] between the commanded and the planned orientation of the left hand, per tick,
    and the operator at the end."""
    op = _operator(participant, delay=delay, seed=seed)
    op.reset(_percept())
    angles, t = [], 0.0
    while t < until:
        t += 0.001
        cmd = op.act(t, _percept(max(0.0, round((t - delay) / 0.033) * 0.033)))["left"]
        h = op.hands["left"]
        if h.move is None:  # the hand rests: its planned orientation is quat1
            dot = abs(float(np.dot(cmd.quat, h.quat1)))
            angles.append(2.0 * math.acos(min(1.0, dot)))
    return np.array(angles), op


@pytest.mark.slow  # 15 s or more on 2 cores: CI runs it with -m slow
def test_the_wrist_drifts_and_is_straightened_to_the_twist_last_seen():
    sigma = 0.05
    p = Participant(sigma_twist=sigma, tremor_rms=0.0, sigma_lateral=0, sigma_depth=0)
    # Off by default: the commanded orientation is the planned one.
    still, _ = _twist_angles(Participant(tremor_rms=0.0), 0.0, seed=1)
    assert still.max() < 1e-9
    live = np.concatenate([_twist_angles(p, 0.0, seed=s)[0] for s in range(6)])
    stale = np.concatenate([_twist_angles(p, 0.75, seed=s)[0] for s in range(6)])
    # Each move straightens the wrist to what the view shows: at 0 ms that is the drift now, so
    # only what drifted since the last move remains; under delay what drifted in the round trip
    # stays as well.
    assert 0 < np.median(live) < np.median(stale)
    _, op = _twist_angles(p, 0.75, seed=2)
    tw = op.twist["left"]
    assert len(tw.history) > 500
    np.testing.assert_array_equal(tw.c1, tw.seen(tw.t0 - 0.75))
    with pytest.raises(ConfigError, match="sigma_twist"):
        Participant(sigma_twist=-0.1)


def test_tremor_spans_give_the_same_bits_as_sample_by_sample():
    a = Tremor(1e-4, np.random.default_rng(3))
    b = Tremor(1e-4, np.random.default_rng(3))
    t = np.arange(0, 2600) * 0.001  # two renormalisations (every 1000 samples)
    one = np.array([a.at(v) for v in t])
    spans = [b.at_many(t[lo : lo + 37]) for lo in range(0, len(t), 37)]
    np.testing.assert_array_equal(np.concatenate(spans), one)
    # A jump off the grid, then on again: still the same function of time as at().
    for v in (2.7005, 2.7015, 2.7025):
        np.testing.assert_array_equal(b.at_many(np.array([v])), a.at(v)[None])


@pytest.mark.parametrize(
    ("sigma_drift", "sigma_twist", "mode", "grip_slack"),
    [
        (0.0, 0.0, "constant", 0.0),
        (0.002, 0.0, "velocity", 0.0),
        (0.0, 0.0, "positional", 0.0),
        (0.0, 0.05, "constant", 0.0),
        (0.0, 0.0, "constant", 0.3),
    ],
)
def test_act_block_equals_act_tick_by_tick(sigma_drift, sigma_twist, mode, grip_slack):
    """The trial loop acts a camera frame's ticks at once: the same commands as one at a time,
    the same plan state after (frames every 33 ticks, moves, clutches and waits included)."""
    from telescale.board import peg_tops

    p = Participant(sigma_drift=sigma_drift, sigma_twist=sigma_twist, grip_slack=grip_slack)
    extra = {"peg_tops": tuple(map(tuple, peg_tops()))} if mode == "positional" else {}
    scaling = Scaling.from_params(mode, **extra)
    a, b = _operator(p, 0.75, scaling, seed=4), _operator(p, 0.75, scaling, seed=4)
    a.reset(_percept())
    b.reset(_percept())
    dt, n = 0.001, 1
    while n <= 12000:
        frame = _percept(round(n / 33) * 0.033)
        ts = np.arange(n, n + 33) * dt
        count, block = b.act_block(ts, frame)
        for k in range(count):
            want = a.act(float(ts[k]), frame)
            for arm in ("left", "right"):
                got = block[arm]
                np.testing.assert_allclose(got.position[k], want[arm].position, rtol=0, atol=1e-15)
                np.testing.assert_allclose(got.quat[k], want[arm].quat, rtol=0, atol=1e-15)
                assert got.jaw[k] == want[arm].jaw and got.clutch[k] == want[arm].clutch
        assert a.phase == b.phase and a.done() == b.done()
        n += count
        if b.done():
            break
    assert n > 12000 or b.done()
    assert {h.move is None for h in a.hands.values()} == {h.move is None for h in b.hands.values()}


# -- delay-specific behaviour (model options, off by default) --------------------------------------


def test_the_delay_behaviours_are_off_by_default_and_bounded():
    p = Participant()
    assert (p.impatience, p.jaw_haste, p.bimanual) == (0.0, 0.0, 0.0)
    for name in ("impatience", "jaw_haste", "bimanual"):
        with pytest.raises(ConfigError, match=name):
            Participant(**{name: 1.5})


def test_a_cautious_operator_slows_after_an_error_it_sees_and_recovers():
    from telescale.population import CAUTION, default_population

    with pytest.raises(ConfigError, match="caution"):
        Participant(caution=-0.1)
    with pytest.raises(ConfigError, match="caution_s"):
        Participant(caution_s=0.0)
    speeds = {}
    for caution in (0.0, 1.0):
        op = _operator(Participant(caution=caution, caution_s=5.0, lam=0.0), delay=0.5)
        op.reset(_percept())
        v0 = op.v_peak
        row = []
        for t, touched in ((0.5, ()), (1.0, ("left",)), (1.5, ()), (6.0, ()), (60.0, ())):
            frame = replace(_percept(t), touched=frozenset(touched))
            op.act(t, frame)
            row.append(op.v_peak / v0)
        speeds[caution] = row
    assert speeds[0.0] == [1.0] * 5  # off by default: a seen touch changes nothing
    # Halved when the touch is seen (caution 1), then back with the time constant.
    slow = [1.0, 2.0, 1 + math.exp(-0.5 / 5), 1 + math.exp(-1), 1 + math.exp(-59 / 5)]
    assert speeds[1.0] == pytest.approx([1 / v for v in slow])
    # The fitted default draws it (round 27); one without it draws as before it existed.
    assert "caution" in CAUTION and "caution" in default_population().order


def test_an_impatient_operator_skips_part_of_its_wait_more_after_ballistic_moves():
    p = Participant(w=0.8, tau_h=0.2, impatience=0.5, lam=0.0)
    op = _operator(p, delay=1.0)
    assert op._wait_after(True) == pytest.approx(0.8 * 1.0 * 0.5 + 0.2)
    assert op._wait_after(False) == pytest.approx(0.8 * 1.0 * 0.75 + 0.2)
    patient = _operator(Participant(w=0.8, tau_h=0.2, lam=0.0), delay=1.0)
    assert patient._wait_after(True) == patient._wait_after(False) == patient.wait


def _scheduled(participant, delay, until, patches=None):
    """Every hand move the operator schedules in a trial, as (time, end, arm, delta, jaw0, jaw1,
    the plan's phase), with the operator's methods in ``patches`` replaced."""
    from unittest import mock

    from telescale import preset
    from telescale.env import TeleopEnv
    from telescale.operator.synthetic import SyntheticOperator
    from telescale.trial import TrialConfig, make_operator

    cfg = TrialConfig(scaling=preset("c=0.2"), delay_s=delay, participant=participant, seed=2)
    calls = []
    real = SyntheticOperator._schedule

    def spy(self, arm, delta, duration, jaw=None, quat=None, clutch=False):
        jaw0 = self.hands[arm].move.at(self.t)[1] if self.hands[arm].move else self.hands[arm].jaw
        end = real(self, arm, delta, duration, jaw, quat, clutch)
        calls.append(
            (self.t, end, arm, np.array(delta), jaw0, self.hands[arm].move.jaw1, self._phase)
        )
        return end

    env = TeleopEnv(cfg)
    seen, _ = env.reset(seed=cfg.seed)
    with contextlib.ExitStack() as stack:
        stack.enter_context(mock.patch.object(SyntheticOperator, "_schedule", spy))
        for name, value in (patches or {}).items():
            stack.enter_context(mock.patch.object(SyntheticOperator, name, value))
        op = make_operator(cfg, env)
        env.engage(op.reset(seen))
        while env.time < until:
            ts, schedule = env.plan_block()
            _, commands = op.act_block(ts, schedule)
            *_, terminated, truncated, _ = env.step_block(commands)
            if terminated or truncated or op.done():
                break
    return calls


def _same_moves(a, b):
    """Two lists of ``_scheduled`` moves agree, move for move: times, arm and hand displacement."""
    return len(a) == len(b) and all(
        x[:3] == y[:3] and np.array_equal(x[3], y[3]) for x, y in zip(a, b, strict=True)
    )


def test_a_hasty_operator_closes_the_jaw_with_the_final_approach():
    from telescale.operator.hand import JAW_CLOSED

    def closing_moves(p, delay=0.75):
        return [
            c for c in _scheduled(p, delay, 25.0)
            if c[5] == JAW_CLOSED and c[4] != JAW_CLOSED and np.linalg.norm(c[3]) > 1e-9
        ]  # fmt: skip

    assert closing_moves(Participant(jaw_haste=1.0))  # a grasp closes while the hand moves
    assert not closing_moves(Participant())  # it closes standing still, after seeing the tool
    # At 0 ms the view is live: nothing is stale to act on, so even a hasty operator waits.
    assert not closing_moves(Participant(jaw_haste=1.0), delay=0.0)


@pytest.mark.slow  # 15 s or more on 2 cores: CI runs it with -m slow
def test_a_bimanual_operator_moves_the_taking_arm_while_the_giving_arm_carries_the_ring():
    def overlaps(p):
        calls = _scheduled(p, 0.0, 40.0)
        found = 0
        for t, end, arm, delta, *_ in calls:
            if arm != "right" or np.linalg.norm(delta) < 1e-3:
                continue
            found += any(
                a == "left" and max(t, t0) < min(end, t1) and np.linalg.norm(d) > 1e-3
                for t0, t1, a, d, *_ in calls
            )
        return found

    assert overlaps(Participant(bimanual=1.0)) >= 1
    assert overlaps(Participant()) == 0


def test_a_creeping_hand_goes_on_toward_a_goal_the_late_view_does_not_yet_show_reached():
    from telescale.operator.strategies import _CREEP_STEP

    with pytest.raises(ConfigError, match="creep"):
        Participant(creep=-0.5)
    p = Participant(creep=1.0, lam=0.0, tau_h=0.2)
    step = p.creep * p.v_home * _CREEP_STEP  # hand distance per creep step

    def creeps(calls):
        """Runs of creep steps per arm: [(arm, start, end, directions, the move before)]."""
        runs, last, before = [], {}, {}
        for t, end, arm, delta, *_ in calls:
            is_creep = (
                abs(end - t - _CREEP_STEP) < 1e-9 and abs(np.linalg.norm(delta) - step) < 1e-12
            )
            if not is_creep:
                last.pop(arm, None)
                before[arm] = delta
                continue
            if arm in last and abs(runs[last[arm]][2] - t) < 1e-9:
                runs[last[arm]][2] = end
                runs[last[arm]][3].append(delta / step)
            else:
                last[arm] = len(runs)
                runs.append([arm, t, end, [delta / step], before[arm]])
        return runs

    runs = creeps(_scheduled(p, 0.75, 10.0))
    assert len(runs) >= 3
    for _arm, t0, t1, dirs, before in runs:
        # At most the round trip and a reaction time, straight on along the move before it.
        assert t1 - t0 <= 0.75 + p.tau_h + 1e-9
        assert all(np.allclose(d, dirs[0], atol=1e-12) for d in dirs)
        assert float(dirs[0] @ before) > 0
    assert not creeps(_scheduled(Participant(lam=0.0, tau_h=0.2), 0.75, 10.0))
    # At 0 ms the view is live and shows where the plan ended: the hand stops there.
    now = _scheduled(p, 0.0, 8.0)
    without = _scheduled(replace(p, creep=0.0), 0.0, 8.0)
    assert _same_moves(now, without)


def test_a_creep_toward_a_goal_beside_a_peg_goes_slower_and_none_where_there_is_no_room():
    from telescale import board as B
    from telescale.mjcf import JAW_GAP, JAW_HALF_THICK
    from telescale.operator.strategies import _CREEP_STEP
    from telescale.operator.synthetic import SyntheticOperator
    from telescale.population import CREEP_ROOM, default_population

    with pytest.raises(ConfigError, match="creep_room"):
        Participant(creep_room=-0.001)
    p = Participant(creep=1.0, lam=0.0, tau_h=0.2, creep_room=0.004)
    whole = p.creep * p.v_home * _CREEP_STEP
    starts, real = [], SyntheticOperator._creep

    def spy(self, arm, goal, unit, tol, offset):
        at = goal if offset is None else goal - offset
        starts.append((self.t, arm, self._room(at, self.hands[arm].jaw)))
        if len(starts) == 1:  # the room itself, beside a post and above its top
            x, y = B.PEG_XY["peg_front_left"]
            closed = JAW_GAP + 2 * JAW_HALF_THICK
            beside = np.array([x + B.PEG_RADIUS + 0.004, y, 0.01])
            assert self._room(beside, 0.0) == pytest.approx(0.004 - closed, abs=1e-12)
            over = np.array([x, y, B.PEG_HEIGHT + 0.005])
            assert self._room(over, 0.0) == pytest.approx(0.005 - closed, abs=1e-12)
        return (yield from real(self, arm, goal, unit, tol, offset))

    calls = _scheduled(p, 0.75, 16.0, patches={"_creep": spy})
    steps = {}
    for t, end, arm, delta, *_ in calls:
        if abs(end - t - _CREEP_STEP) < 1e-9:
            steps.setdefault((t, arm), float(np.linalg.norm(delta)))
    shares = []
    for t, arm, room in starts:
        share = min(max(room / p.creep_room, 0.0), 1.0)
        first = steps.get((t, arm))
        if first is not None:  # it crept, at its share of the creep's speed
            assert room > 0 and first == pytest.approx(whole * share, rel=1e-12)
            shares.append(share)
    # Beside the ring on its post (1.4 mm of room with the jaws open) it creeps at a third of
    # the speed; above the ring, with room to spare, at all of it.
    assert any(0 < s < 0.5 for s in shares) and any(s == 1.0 for s in shares)
    # Nowhere any room: it waits for the view after every move, as if it never crept.
    cramped = _scheduled(p, 0.75, 16.0, patches={"_room": lambda self, tip, jaw: -0.001})
    still = _scheduled(replace(p, creep=0.0), 0.75, 16.0)
    assert _same_moves(cramped, still)
    # The fitted default draws it (round 27); one without it draws as before it existed.
    assert "creep_room" in CREEP_ROOM and "creep_room" in default_population().order


def test_a_moves_direction_errs_by_an_angle_across_it_and_by_nothing_along_it():
    from telescale.operator.synthetic import SyntheticOperator
    from telescale.population import DIRECTION, default_population

    with pytest.raises(ConfigError, match="sigma_direction"):
        Participant(sigma_direction=-0.01)
    p = Participant(k_v=0.0, sigma_hand=0.0, sigma_direction=0.05)
    seen, real = [], SyntheticOperator._endpoint_noise

    def spy(self, dhand, duration, unit):
        e = real(self, dhand, duration, unit)
        seen.append((dhand, np.array(unit), e))
        return e

    _scheduled(p, 0.0, 40.0, patches={"_endpoint_noise": spy})
    assert len(seen) >= 25
    along = [abs(float(e @ u)) / d for d, u, e in seen]
    across = np.array([float(np.linalg.norm(e - (e @ u) * u)) / d for d, u, e in seen])
    assert max(along) < 1e-12  # the extent is as planned: only the direction errs
    # Two axes across the move, each of sd sigma_direction times the move's length.
    assert np.sqrt(np.mean(across**2) / 2) == pytest.approx(p.sigma_direction, rel=0.35)
    # A population may draw it; one that does not draws the same people as before it existed.
    assert "sigma_direction" in DIRECTION and "sigma_direction" not in default_population().order


def test_jaws_open_wider_than_the_grasp_needs_by_the_margin():
    from telescale.operator.hand import JAW_FULL, JAW_OPEN

    with pytest.raises(ConfigError, match="jaw_margin"):
        Participant(jaw_margin=-0.1)
    opened = {}
    for margin in (0.0, 0.25, 2.0):
        calls = _scheduled(Participant(jaw_margin=margin), 0.0, 8.0)
        opened[margin] = {round(c[5], 9) for c in calls}
    assert JAW_OPEN in opened[0.0] and JAW_OPEN + 0.25 not in opened[0.0]
    assert round(JAW_OPEN + 0.25, 9) in opened[0.25] and JAW_OPEN not in opened[0.25]
    assert round(JAW_FULL, 9) in opened[2.0] and max(opened[2.0]) == round(JAW_FULL, 9)
    # The fitted default draws it (round 27); one without it draws as before it existed.
    from telescale.population import JAW_MARGIN, default_population

    assert "jaw_margin" in JAW_MARGIN and "jaw_margin" in default_population().order


def _jaws_and_events(participant, until):
    """The left hand's commanded jaw at every tick of a c = 0.2, 0 ms trial up to ``until`` s,
    with the ticks' times and the world's grasp events."""
    from telescale import preset
    from telescale.env import TeleopEnv
    from telescale.trial import TrialConfig, make_operator

    cfg = TrialConfig(scaling=preset("c=0.2"), participant=participant, seed=2)
    env = TeleopEnv(cfg)
    seen, _ = env.reset(seed=cfg.seed)
    op = make_operator(cfg, env)
    env.engage(op.reset(seen))
    ts, jaws = [], []
    while env.time < until:
        t, schedule = env.plan_block()
        n, commands = op.act_block(t, schedule)
        ts.append(t[:n])
        jaws.append(commands["left"].jaw.copy())
        *_, terminated, truncated, _ = env.step_block(commands)
        if terminated or truncated or op.done():
            break
    return np.concatenate(ts), np.concatenate(jaws), list(env.world.events)


def test_a_held_grip_slackens_unnoticed_and_lets_the_ring_fall():
    from telescale.operator.hand import GRIP_REST, JAW_CLOSED
    from telescale.population import GRIP_SLACK, default_population
    from telescale.world import WorldConfig

    with pytest.raises(ConfigError, match="grip_slack"):
        Participant(grip_slack=-0.01)
    t0, jaw0, events0 = _jaws_and_events(Participant(), 14.0)
    t1, jaw1, events1 = _jaws_and_events(Participant(grip_slack=0.12), 14.0)
    # Up to the first closed grip the hands do the same; the grip then holds at JAW_CLOSED
    # without slack, and with it opens toward its rest as exp(-grip_slack t).
    closed = np.flatnonzero(jaw0 == JAW_CLOSED)
    start = int(closed[0])
    np.testing.assert_array_equal(jaw1[:start], jaw0[:start])
    assert jaw1[start] == JAW_CLOSED
    held = jaw1[start : start + 1500]
    assert np.all(np.diff(held) > 0)
    expect = GRIP_REST - (GRIP_REST - JAW_CLOSED) * math.exp(-0.12 * (t1[start + 1000] - t1[start]))
    assert jaw1[start + 1000] == pytest.approx(expect, abs=1e-12)

    # Past the release threshold (about 3 s at this rate) the ring falls out of the jaws it
    # was lifted in; without slack the same grasp holds until the plan opens them.
    def first_let_go(events):
        grasp = next(t for t, what, _ in events if what == "grasp:left")
        out = (t for t, what, _ in events if what == "release:left" and t > grasp)
        return next(out, math.inf) - grasp

    release = math.log((GRIP_REST - JAW_CLOSED) / (GRIP_REST - WorldConfig().grasp_open)) / 0.12
    assert first_let_go(events1) == pytest.approx(release, abs=0.3)
    assert first_let_go(events0) > first_let_go(events1) + 1.0
    # The fitted default draws it (round 27); one without it draws as before it existed.
    assert "grip_slack" in GRIP_SLACK and "grip_slack" in default_population().order


def test_an_operator_aims_no_finer_than_it_can_see():
    from telescale.operator.hand import JAW_CLOSED

    blurry = dict(sigma_lateral=4e-4, sigma_depth=1e-3)
    assert _operator(Participant(**blurry)).tol_floor == 0.0  # off by default
    rms = math.sqrt(2 * 4e-4**2 + 1e-3**2)
    assert _operator(Participant(**blurry, sight_tol=1.5)).tol_floor == pytest.approx(1.5 * rms)
    with pytest.raises(ConfigError, match="sight_tol"):
        Participant(sight_tol=-1.0)

    def moves_to_first_grasp(p):
        calls = _scheduled(p, 0.0, 20.0)
        first = next(i for i, c in enumerate(calls) if c[5] == JAW_CLOSED)
        return sum(1 for c in calls[:first] if np.linalg.norm(c[3]) > 1e-9)

    # Chasing a 0.3 mm tolerance through a millimetre of seen noise takes many corrections;
    # stopping once the seen error is inside the noise takes few.
    assert moves_to_first_grasp(Participant(**blurry, sight_tol=1.0)) < moves_to_first_grasp(
        Participant(**blurry)
    )


def test_an_operator_that_gives_up_mid_hand_off_lets_go_of_the_ring_before_withdrawing():
    from telescale.operator.hand import JAW_WIDE

    def never_releases(self, arm, ring, jaw):  # the giver holds on: the plan gives up with
        yield self.t  # the ring in both jaws

    calls = _scheduled(
        Participant(lam=0.0, tau_h=0.2), 0.0, 60.0, {"_release_and_park": never_releases}
    )
    retreat = [c for c in calls if c[6] == "retreat"]
    assert retreat, "the plan never gave up"
    moves = [i for i, c in enumerate(retreat) if np.linalg.norm(c[3]) > 1e-9]
    opens = [i for i, c in enumerate(retreat) if c[5] == JAW_WIDE and i < moves[0]]
    # Both arms held the ring: each opens its jaw wide, standing still, before either moves.
    assert {retreat[i][2] for i in opens} == set(B.ARMS)
    assert all(np.linalg.norm(retreat[i][3]) == 0 for i in opens)


def test_homing_planned_in_what_one_sees_speeds_the_hand_at_fine_scales():
    from telescale.population import HOMING, default_population

    with pytest.raises(ConfigError, match="home_by_view"):
        Participant(home_by_view=1.5)
    tip, unit = np.array([0.03, 0.04, 0.01]), np.array([1.0, 0.0, 0.0])

    def homing(scale, view):
        """A 2 mm correction's duration and mean hand speed at a constant scale."""
        p = Participant(home_by_view=view, v_home=0.03, fitts_a=0.01, fitts_b=0.0)
        op = _operator(p, scaling=Scaling.from_params("constant", scale=scale))
        duration, dhand = op._plan(0.002, op.v_home, 0.0005, tip, unit, p.home_by_view)
        return duration, dhand / duration

    # A hand speed whatever the scale (0, as before): the tool homes at the scale times it.
    assert homing(0.1, 0.0)[1] == pytest.approx(homing(0.3, 0.0)[1])
    # On the screen (1): the tool homes at one speed whatever the scale.
    tool = [scale * homing(scale, 1.0)[1] for scale in (0.1, 0.2, 0.3)]
    assert tool == pytest.approx([tool[1]] * 3)
    assert homing(0.2, 1.0) == pytest.approx(homing(0.2, 0.0), rel=1e-9)  # v_home: a gain of 0.2
    assert homing(0.1, 1.0)[0] == pytest.approx(homing(0.1, 0.0)[0] / 2)
    # The fitted default draws it (round 27); one without it draws as before it existed.
    assert "home_by_view" in HOMING and "home_by_view" in default_population().order


def test_an_operator_that_sees_its_tool_bend_a_peg_stops_and_draws_it_back():
    from unittest import mock

    from telescale.operator.perception import PUSH_SEEN, RECOIL_AWAY, RECOIL_UP
    from telescale.population import RECOIL, default_population

    with pytest.raises(ConfigError, match="recoil"):
        Participant(recoil=1.5)
    quiet = dict.fromkeys(B.PEG_NAMES, 0.0)
    tip = np.array([0.026, 0.036, 0.010])  # 5.7 mm from the front-left peg's axis

    def run(recoil, bent_from=1.0):
        """Every move scheduled over 6 s at 1 kHz, frames at 30 Hz, the front-left peg seen
        bent from ``bent_from`` on; and the operator."""
        p = Participant(
            recoil=recoil, lam=0.0, tau_h=0.2, tremor_rms=0.0, k_v=0.0, sigma_lateral=0.0,
            sigma_depth=0.0,
        )  # fmt: skip
        op = _operator(p, delay=0.5)
        calls = []
        real = SyntheticOperator._schedule

        def spy(self, arm, delta, duration, jaw=None, quat=None, clutch=False):
            end = real(self, arm, delta, duration, jaw, quat, clutch)
            calls.append((self.t, end, arm, np.array(delta)))
            return end

        with mock.patch.object(SyntheticOperator, "_schedule", spy):
            op.reset(_percept())
            for n in range(1, 6001):
                t = n / 1000
                frame_t = math.floor(t * 30 + 1e-9) / 30
                moved = {**quiet, "peg_front_left": 2 * PUSH_SEEN if frame_t >= bent_from else 0}
                tips = {**_percept().tips, "left": tip}
                op.act(t, replace(_percept(frame_t), tips=tips, pegs_moved=moved))
        return calls, op

    calls, op = run(1.0)
    # One reaction time after the frame that first shows the bend, the left hand draws back:
    # away from the peg's axis (from where the operator believes the tip is) and up.
    back = [c for c in calls if c[0] == pytest.approx(1.2)]
    assert len(back) == 1 and back[0][2] == "left"
    delta = back[0][3]
    away = tip[:2] - B.PEG_XY["peg_front_left"]
    assert float(delta[:2] @ away) / (np.linalg.norm(delta[:2]) * np.linalg.norm(away)) > 0.99
    assert delta[2] / np.linalg.norm(delta[:2]) == pytest.approx(RECOIL_UP / RECOIL_AWAY)
    # The plan waits to see it through: nothing else moves until then; the peg still seen
    # bent after it is not a new push (no second stop).
    later = [c for c in calls if c[0] > 1.2]
    assert later and later[0][0] >= back[0][1] + op.wait - 1e-9
    assert op._recoiled["left"] == pytest.approx(1.2)
    # Off (0, the default), or a bend never seen: the plan goes on as before.
    assert Participant().recoil == 0.0
    plain, op0 = run(0.0)
    assert op0._recoiled["left"] == -math.inf
    assert [c[:3] for c in plain] == [c[:3] for c in run(1.0, bent_from=9.0)[0]]
    # The fitted default draws it (round 27); one without it draws as before it existed.
    assert "recoil" in RECOIL and "recoil" in default_population().order
