"""Tests for telescale.teleop: the stepped chain and the offline mapping."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from telescale.errors import ConfigError
from telescale.scaling import Scaling
from telescale.teleop import ArmTeleop, map_master_trajectory

PEGS = np.array([[30, 40, 15], [30, 60, 15], [70, 40, 15], [70, 60, 15]], float) / 1000
S0 = np.array([0.05, 0.02, 0.03])

finite = st.floats(-0.2, 0.2, allow_nan=False, allow_infinity=False)
traj = arrays(np.float64, st.tuples(st.integers(2, 40), st.just(3)), elements=finite)


@settings(max_examples=60, deadline=None)
@given(traj)
def test_unit_scale_no_delay_slave_moves_exactly_as_master(m):
    s = map_master_trajectory(
        m, mode="constant", scale=1.0, delay_s=0.0, rate_hz=1000, initial_slave=m[0]
    )
    np.testing.assert_allclose(s, m, rtol=0, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(traj, st.floats(0.05, 2.0), st.floats(-3, 3))
def test_constant_scaling_is_linear_in_master_displacement(m, c, lam):
    base = np.zeros(3)
    s1 = map_master_trajectory(
        m, mode="constant", scale=c, delay_s=0, rate_hz=100, initial_slave=base
    )
    m2 = m[0] + lam * (m - m[0])
    s2 = map_master_trajectory(
        m2, mode="constant", scale=c, delay_s=0, rate_hz=100, initial_slave=base
    )
    np.testing.assert_allclose(s2, lam * s1, atol=1e-9)
    np.testing.assert_allclose(s1, c * (m - m[0]), atol=1e-12)


def test_delay_of_h_samples_shifts_output_by_h():
    rng = np.random.default_rng(0)
    m = np.cumsum(rng.normal(0, 1e-3, (500, 3)), axis=0)
    s0 = map_master_trajectory(
        m, mode="constant", scale=0.3, delay_s=0, rate_hz=1000, initial_slave=S0
    )
    s = map_master_trajectory(
        m, mode="constant", scale=0.3, delay_s=0.1, rate_hz=1000, initial_slave=S0
    )
    h = 50
    np.testing.assert_array_equal(s[h:], s0[:-h])
    np.testing.assert_array_equal(s[:h], np.tile(S0, (h, 1)))  # holds until the first command


@pytest.mark.parametrize("unit, gain", [("si", 100.0), ("per_ms", 0.1)])
def test_velocity_mode_hand_computed(unit, gain):
    rate = 1000.0
    v = 0.01  # 1 cm/s along x
    m = np.zeros((20, 3))
    m[:, 0] = np.arange(20) * v / rate
    s = map_master_trajectory(
        m, mode="velocity", delay_s=0, rate_hz=rate, initial_slave=np.zeros(3), velocity_unit=unit
    )
    # Filtered speed is 0, v/4, 3v/4, v, v, ...: scale = 0.1 + 100 * speed [m/s] (si), or
    # 0.1 + 100 * speed [m per 1 ms sample] (per_ms, the default)
    scales = 0.1 + gain * np.array([0, 0.25, 0.75] + [1.0] * 17) * v
    step = v / rate
    expected = np.concatenate([[0.0], np.cumsum(scales[1:] * step)])
    np.testing.assert_allclose(s[:, 0], expected, atol=1e-15)
    np.testing.assert_allclose(s[:, 1:], 0.0)


def test_positional_mode_slow_near_peg_fast_far():
    rate = 1000.0
    n = 100
    far = np.column_stack([np.linspace(0.3, 0.31, n), np.full(n, 0.3), np.full(n, 0.05)])
    s = map_master_trajectory(
        far, mode="positional", delay_s=0, rate_hz=rate, initial_slave=np.zeros(3), peg_tops=PEGS
    )
    assert s[-1, 0] == pytest.approx(0.2 * 1.0 * 0.01)
    # Start on a peg's axis and move the hand 50 mm along x: the target s_m moves 10 mm away.
    start = np.array([0.03, 0.04, 0.05])
    near = start + np.column_stack([np.linspace(0, 0.05, n), np.zeros(n), np.zeros(n)])
    s = map_master_trajectory(
        near, mode="positional", delay_s=0, rate_hz=rate, initial_slave=start, peg_tops=PEGS
    )
    # scale_s = clip(k r, 0.5, 1) with r the distance of the current target s_m[n] from the peg axis
    r = 0.2 * (near[:, 0] - start[0])
    expected = np.sum(0.2 * np.clip(100 * r[1:], 0.5, 1.0) * np.diff(near[:, 0]))
    assert s[-1, 0] - start[0] == pytest.approx(expected, rel=1e-9)
    assert 0.2 * 0.5 * 0.05 < s[-1, 0] - start[0] < 0.2 * 0.05


def test_orientation_and_jaw_pass_one_to_one_with_the_delay():
    arm = ArmTeleop(Scaling.from_params(scale=0.1), delay_s=0.004, rate_hz=1000, initial_slave=S0)
    q = np.array([0.0, 1.0, 0.0, 0.0])
    outs = [arm.step(S0, q, 0.5) for _ in range(3)]
    np.testing.assert_array_equal(outs[0].quat, [1, 0, 0, 0])
    np.testing.assert_array_equal(outs[2].quat, q)
    assert outs[1].jaw == 0.0 and outs[2].jaw == 0.5


def test_clutch_holds_slave_while_hand_moves():
    arm = ArmTeleop(Scaling.from_params(scale=0.5), delay_s=0, rate_hz=1000, initial_slave=S0)
    arm.step(S0 + [0.01, 0, 0])
    moved = arm.step(S0 + [0.02, 0, 0]).position.copy()
    held = arm.step(S0 - [0.05, 0, 0], clutch=True).position
    np.testing.assert_allclose(held, moved)
    after = arm.step(S0 - [0.04, 0, 0]).position
    np.testing.assert_allclose(after, moved + [0.005, 0, 0])


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"mode": "warp"}, "mode"),
        ({"mode": "constant", "delay_s": -1.0}, "delay"),
        ({"mode": "constant", "delay_s": float("nan")}, "delay"),
        ({"mode": "constant", "rate_hz": 0.0}, "rate_hz"),
        ({"mode": "constant", "scale": 0.0}, "scale"),
        ({"mode": "positional", "min_scale": 2.0, "peg_tops": PEGS}, "min_scale"),
        ({"mode": "positional", "peg_tops": PEGS[:2]}, "peg_tops"),
        ({"mode": "constant", "k": 50.0}, "does not apply"),
        ({"mode": "velocity", "scale": 0.2}, "does not apply"),
    ],
)
def test_bad_input_is_a_valueerror_naming_the_parameter(kwargs, name):
    args = {"delay_s": 0.0, "rate_hz": 1000.0, "initial_slave": S0} | kwargs
    with pytest.raises(ValueError, match=name):
        map_master_trajectory(np.zeros((5, 3)), **args)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nan_in_master_never_reaches_slave(bad):
    m = np.zeros((5, 3))
    m[3, 1] = bad
    with pytest.raises(ConfigError, match=r"m\[3, 1\]"):
        map_master_trajectory(m, mode="constant", delay_s=0, rate_hz=1000, initial_slave=S0)
    arm = ArmTeleop(Scaling(), delay_s=0, rate_hz=1000, initial_slave=S0)
    with pytest.raises(ConfigError, match="master position"):
        arm.step(np.array([0.0, bad, 0.0]))
    with pytest.raises(ConfigError, match="orientation"):
        arm.step(S0, (bad, 0, 0, 1))


def test_wrong_shape_rejected():
    with pytest.raises(ConfigError, match="shape"):
        map_master_trajectory(
            np.zeros((5, 2)), mode="constant", delay_s=0, rate_hz=1, initial_slave=S0
        )
    with pytest.raises(ConfigError, match="initial_slave"):
        map_master_trajectory(
            np.zeros((5, 3)), mode="constant", delay_s=0, rate_hz=1, initial_slave=[0, 1]
        )


@pytest.mark.parametrize("mode", ["constant", "velocity", "positional"])
@pytest.mark.parametrize("delay", [0.0, 0.05])
def test_step_block_equals_step_sample_by_sample(mode, delay):
    rng = np.random.default_rng(2)
    n = 400
    m = S0 + np.cumsum(rng.normal(0, 2e-4, (n, 3)), axis=0)
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)) + rng.normal(0, 1e-3, (n, 4))
    jaw = rng.uniform(-0.3, 0.6, n)
    clutch = np.zeros(n, bool)
    clutch[150:170] = True  # a clutch press and release inside a block
    extra = {"positional": {"peg_tops": tuple(map(tuple, PEGS))}}.get(mode, {})
    cfg = Scaling.from_params(mode, **extra)
    a = ArmTeleop(cfg, delay_s=delay, rate_hz=1000, initial_slave=S0)
    b = ArmTeleop(cfg, delay_s=delay, rate_hz=1000, initial_slave=S0)
    want = [a.step(m[k], quat[k], float(jaw[k]), bool(clutch[k])) for k in range(n)]
    got = []
    for lo in range(0, n, 33):
        hi = min(n, lo + 33)
        got.append(b.step_block(m[lo:hi], quat[lo:hi], jaw[lo:hi], clutch[lo:hi]))
    pos = np.concatenate([g.position for g in got])
    np.testing.assert_array_equal(pos, np.array([w.position for w in want]))
    np.testing.assert_array_equal(np.concatenate([g.quat for g in got]), [w.quat for w in want])
    np.testing.assert_array_equal(np.concatenate([g.jaw for g in got]), [w.jaw for w in want])
    np.testing.assert_array_equal(
        np.concatenate([g.scale_m * g.scale_s for g in got]), [w.scale_m * w.scale_s for w in want]
    )
    # And it carries on sample by sample from where the blocks left it.
    np.testing.assert_array_equal(b.step(m[-1]).position, a.step(m[-1]).position)
