"""Tests for telescale.delay."""

import numpy as np
import pytest

from telescale.delay import DelayLine, one_way_samples
from telescale.errors import ConfigError


def test_one_way_samples_rounds_half_up():
    assert one_way_samples(0.75, 1000) == 375
    assert one_way_samples(0.75, 30) == 11  # 11.25
    assert one_way_samples(0.025, 1000) == 13  # 12.5
    assert one_way_samples(0.0, 1000) == 0


@pytest.mark.parametrize("h", [0, 1, 5, 375])
def test_delay_shifts_by_exactly_h(h):
    x = np.random.default_rng(1).normal(size=(1000, 4))
    line = DelayLine(h, np.full(4, 7.0))
    out = np.array([line.push(v) for v in x])
    np.testing.assert_array_equal(out[h:], x[: len(x) - h])
    np.testing.assert_array_equal(out[:h], np.full((h, 4), 7.0))


def test_push_returns_a_copy_not_a_buffer_view():
    line = DelayLine(1, np.zeros(2))
    a = line.push(np.ones(2))
    line.push(np.full(2, 5.0))
    np.testing.assert_array_equal(a, [0.0, 0.0])


@pytest.mark.parametrize("delay", [-0.1, float("nan"), float("inf")])
def test_bad_delay_names_value(delay):
    with pytest.raises(ConfigError, match="delay"):
        one_way_samples(delay, 1000)


def test_bad_rate_and_samples():
    with pytest.raises(ConfigError, match="rate_hz"):
        one_way_samples(0.1, 0)
    with pytest.raises(ConfigError, match="samples"):
        DelayLine(-1, np.zeros(3))


@pytest.mark.parametrize("h", [0, 1, 5, 40])
def test_push_many_equals_push_row_by_row(h):
    rng = np.random.default_rng(h)
    xs = rng.normal(size=(100, 3))
    a, b = DelayLine(h, np.zeros(3)), DelayLine(h, np.zeros(3))
    want = np.array([a.push(x) for x in xs])
    got = np.concatenate([b.push_many(xs[lo : lo + 9]) for lo in range(0, 100, 9)])
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(b.push(xs[0]), a.push(xs[0]))
