"""Tests for telescale.scaling: the paper's Eqs. 1, 3-11, hand-computed."""

import math

import numpy as np
import pytest

from telescale.errors import ConfigError
from telescale.scaling import (
    ConstantScaling,
    PositionalScaling,
    VelocityFilter,
    VelocityScaling,
    fit_peg_plane,
)

PEGS_MM = np.array([[30, 40, 15], [30, 60, 15], [70, 40, 15], [70, 60, 15]], float)
PEGS = PEGS_MM / 1000.0


def test_constant_scale_is_constant():
    assert ConstantScaling(scale=0.3).scale_at(12.0) == 0.3


def test_velocity_scale_eq5_hand_computed():
    vs = VelocityScaling(v1=0.1, v2=100.0, velocity_unit="si")
    assert vs.scale_at(0.0) == pytest.approx(0.1)
    assert vs.scale_at(0.05) == pytest.approx(5.1)  # the literal SI reading the docs discuss
    capped = VelocityScaling(v1=0.1, v2=100.0, max_scale=0.4, velocity_unit="si")
    assert capped.scale_at(0.001) == pytest.approx(0.2)
    assert capped.scale_at(0.05) == pytest.approx(0.4)


def test_velocity_per_ms_reads_the_speed_as_displacement_per_1_ms_sample():
    vs = VelocityScaling()  # the default reading: v2 = 100 per (m per 1 ms sample) = 0.1 s/m
    assert vs.velocity_unit == "per_ms" and vs.gain == 0.1
    assert vs.scale_at(0.05) == 0.1 + 0.1 * 0.05  # 5 cm/s: 0.05 mm per sample
    speeds = np.array([0.0, 0.01, 0.3])
    np.testing.assert_array_equal(vs.scale_at_many(speeds), [vs.scale_at(v) for v in speeds])
    # The same per-sample displacement whatever the control rate: the unit is 1 ms, not 1 tick.
    from telescale.teleop import map_master_trajectory

    def slave(rate, unit):
        t = np.arange(int(rate)) / rate
        m = np.column_stack([0.05 * t, 0 * t, 0 * t])  # 5 cm/s for a second
        return map_master_trajectory(
            m, mode="velocity", delay_s=0.0, rate_hz=rate, initial_slave=np.zeros(3),
            velocity_unit=unit,
        )[-1, 0]  # fmt: skip

    assert slave(500.0, "per_ms") == pytest.approx(slave(1000.0, "per_ms"), rel=2e-3)
    assert slave(1000.0, "per_ms") == pytest.approx(0.05 * (0.1 + 0.1 * 0.05), rel=1e-2)
    assert slave(1000.0, "si") > 10 * slave(1000.0, "per_ms")


def test_velocity_records_without_a_unit_were_the_si_reading():
    from telescale.scaling import Scaling

    d = Scaling(VelocityScaling()).to_dict()
    assert d["velocity_unit"] == "per_ms" and Scaling.from_dict(d).master.velocity_unit == "per_ms"
    old = {k: v for k, v in d.items() if k != "velocity_unit"}  # a record of before the unit
    assert Scaling.from_dict(old).master.velocity_unit == "si"


def test_filter_on_constant_velocity_ramp_returns_velocity_from_fourth_sample():
    rate = 1000.0
    vel = np.array([0.02, -0.01, 0.005])
    ramp = np.arange(10)[:, None] * vel / rate
    f = VelocityFilter(rate, ramp[0])
    out = np.array([f.update(x) for x in ramp])
    np.testing.assert_allclose(out[3:], np.tile(vel, (7, 1)), rtol=0, atol=1e-12)
    # Before that, the repeated first sample makes the estimate ramp up: 0, 1/4, 3/4 of vel.
    np.testing.assert_allclose(out[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(out[1], 0.25 * vel, atol=1e-12)
    np.testing.assert_allclose(out[2], 0.75 * vel, atol=1e-12)


def test_filter_eq6_hand_computed():
    f = VelocityFilter(4.0, np.zeros(1))
    for x in (1.0, 3.0, 6.0):
        last = f.update(np.array([x]))
    # m[n]=6, m[n-1]=3, m[n-2]=1, m[n-3]=0 -> (6 + 3 - 1 - 0) / (4 / 4) = 8
    assert last[0] == pytest.approx(8.0)


def test_plane_fit_horizontal_and_tilted():
    a, b, c = fit_peg_plane(PEGS)
    assert (a, b, c) == pytest.approx((0.0, 0.0, 0.015))
    tilted = PEGS.copy()
    tilted[:, 2] = 0.01 + 0.2 * tilted[:, 0] - 0.1 * tilted[:, 1]  # z = c - a x - b y
    a, b, c = fit_peg_plane(tilted)
    assert (a, b, c) == pytest.approx((-0.2, 0.1, 0.01))


def test_positional_scale_min_on_peg_axis_max_far_away():
    ps = PositionalScaling(peg_tops=PEGS)
    for p in PEGS:
        assert ps.scale_at(p + [0, 0, 0.03]) == pytest.approx(0.5)  # above the peg, on its axis
    assert ps.scale_at(np.array([0.5, 0.5, 0.0])) == pytest.approx(1.0)
    # 7 mm from the nearest peg in the plane: k * r = 0.7
    assert ps.scale_at(np.array([0.037, 0.040, 0.0])) == pytest.approx(0.7)
    assert ps.distance(np.array([0.030, 0.047, 0.2])) == pytest.approx(0.007)


def test_positional_scale_on_tilted_plane_measures_in_plane():
    tilted = PEGS.copy()
    tilted[:, 2] = 0.01 + 0.3 * tilted[:, 0]
    ps = PositionalScaling(peg_tops=tilted)
    n = ps._normal
    for p in tilted:
        assert ps.scale_at(p + 0.04 * n) == pytest.approx(0.5)  # along the plane normal
    # A point offset 6 mm within the plane from a peg top.
    a, b, _ = ps.plane
    in_plane = np.cross(n, [0.0, 1.0, 0.0])
    in_plane /= np.linalg.norm(in_plane)
    q = tilted[0] - 0.006 * in_plane + 0.02 * n
    assert ps.distance(q) == pytest.approx(0.006)
    assert ps.scale_at(q) == pytest.approx(0.6)
    assert (a, b) == pytest.approx((-0.3, 0.0))


def test_scale_map_matches_pointwise():
    ps = PositionalScaling(peg_tops=PEGS)
    xs = np.linspace(0, 0.1, 11)
    ys = np.linspace(0, 0.1, 7)
    grid = ps.scale_map(xs, ys)
    assert grid.shape == (7, 11)
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            assert grid[j, i] == pytest.approx(ps.scale_at(np.array([x, y, 0.015])))


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"peg_tops": PEGS[:2]}, "peg_tops"),
        ({"peg_tops": PEGS, "min_scale": 1.1}, "min_scale"),
        ({"peg_tops": PEGS, "k": -1.0}, "k"),
        ({"peg_tops": PEGS * np.nan}, "peg_tops"),
        ({"peg_tops": np.zeros((4, 2))}, "peg_tops"),
    ],
)
def test_positional_bad_input_names_parameter(kwargs, name):
    with pytest.raises(ConfigError, match=name):
        PositionalScaling(**kwargs)


@pytest.mark.parametrize("bad", [0.0, -0.2, math.nan, math.inf])
def test_bad_scale_rejected(bad):
    with pytest.raises(ValueError, match="scale"):
        ConstantScaling(scale=bad)


def test_velocity_bad_input():
    with pytest.raises(ValueError, match="v2"):
        VelocityScaling(v2=-1.0)
    with pytest.raises(ValueError, match="max_scale"):
        VelocityScaling(v1=0.1, max_scale=0.05)
    with pytest.raises(ValueError, match="velocity_unit='mm'.*per_ms, si"):
        VelocityScaling(velocity_unit="mm")


def test_filter_update_many_equals_update_sample_by_sample():
    rng = np.random.default_rng(1)
    pts = np.cumsum(rng.normal(0, 1e-4, (200, 3)), axis=0)
    a, b = VelocityFilter(1000.0, pts[0]), VelocityFilter(1000.0, pts[0])
    want = np.array([a.update(p) for p in pts])
    got = np.concatenate([b.update_many(pts[lo : lo + 7]) for lo in range(0, 200, 7)])
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(b.update(pts[0]), a.update(pts[0]))  # and it carries on
