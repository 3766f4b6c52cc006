"""Slave safety limits: clamped, counted, never passed on; a no-op while they do not bind."""

import numpy as np
import pytest

from telescale.errors import ConfigError
from telescale.safety import SafetyFilter, SafetyLimits

DT = 0.001


def _filter(**kw):
    return SafetyFilter(SafetyLimits(**kw), "left", DT, np.array([0.02, 0.03, 0.04]), 0.3)


def test_commands_inside_the_limits_pass_bit_for_bit():
    f = _filter()
    rng = np.random.default_rng(0)
    p, jaw = np.array([0.02, 0.03, 0.04]), 0.3
    for _ in range(2000):
        p = p + rng.normal(0, 2e-5, 3)  # 20 um per ms: well under 0.25 m/s
        jaw = jaw + rng.normal(0, 1e-3)
        out, j = f.step(p, jaw)
        assert np.array_equal(out, p) and j == jaw
    assert f.counts == {"workspace": 0, "tip_speed": 0, "jaw_speed": 0}


def test_workspace_wall_discards_motion_beyond_it_without_wind_up():
    f = _filter(max_tip_speed=10.0)  # the largest allowed: a 10 mm step in 1 ms passes
    lo, hi = (np.array(c) for c in SafetyLimits().workspace["left"])
    p0 = np.array([0.02, 0.03, 0.04])
    # push 30 mm below the floor, then come back up by 10 mm
    for z in np.linspace(0.04, -0.033, 200):
        out, _ = f.step(np.array([0.02, 0.03, z]), 0.3)
        assert np.all(out >= lo - 1e-15) and np.all(out <= hi + 1e-15)
    assert out[2] == pytest.approx(lo[2])
    n_wall = f.counts["workspace"]
    assert n_wall > 0
    out, _ = f.step(np.array([0.02, 0.03, -0.023]), 0.3)
    # the 10 mm back up moves the tool at once (the overshoot was not stored)
    assert out[2] == pytest.approx(lo[2] + 0.010)
    assert f.counts["workspace"] == n_wall
    assert out[0] == p0[0] and out[1] == p0[1]


def test_tip_and_jaw_speed_are_limited_and_then_catch_up():
    f = _filter(max_tip_speed=0.1, max_jaw_speed=2.0)
    target = np.array([0.05, 0.03, 0.04])  # a 30 mm jump
    out, jaw = f.step(target, 1.3)  # and a 1 rad jaw jump
    assert np.linalg.norm(out - [0.02, 0.03, 0.04]) == pytest.approx(0.1 * DT)
    assert jaw == pytest.approx(0.3 + 2.0 * DT)
    for _ in range(600):
        out, jaw = f.step(target, 1.3)
    assert np.allclose(out, target) and jaw == pytest.approx(1.3)
    assert f.counts["tip_speed"] == pytest.approx(300, abs=2)  # 30 mm at 0.1 m/s
    assert f.counts["jaw_speed"] == pytest.approx(500, abs=2)  # 1 rad at 2 rad/s


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"max_tip_speed": 0.0}, "max_tip_speed"),
        ({"max_jaw_speed": float("nan")}, "max_jaw_speed"),
        ({"workspace": {"left": ((0, 0, 0), (0, 1, 1))}}, "workspace"),
        ({"workspace": {"left": ((0, 0), (1, 1))}}, "workspace"),
    ],
)
def test_bad_limits_are_one_line_errors(kw, match):
    with pytest.raises(ConfigError, match=match):
        SafetyLimits(**kw)


def test_trial_counts_the_limits_and_the_robot_never_leaves_its_box(tmp_path):
    from telescale.trial import TrialConfig, run_trial

    # A replayed master that throws the left tool far past the right edge of its box, fast.
    csv = tmp_path / "m.csv"
    rows = ["t,arm,x,y,z,jaw"]
    for k in range(31):
        t = k * 0.1
        rows.append(f"{t:.2f},left,{min(t / 0.2, 1.0) * 0.6:.4f},0,0,0.5")
        rows.append(f"{t:.2f},right,0,0,0,0.5")
    csv.write_text("\n".join(rows) + "\n")
    cfg = TrialConfig(operator="replay", master_file=str(csv), time_limit=3.0, log_hz=100.0)
    log: dict = {}
    r = run_trial(cfg, log=log)
    lim = r.limits["left"]
    assert lim["workspace"] > 0 and lim["tip_speed"] > 0
    assert r.limits["right"]["workspace"] == 0 and r.limits["right"]["tip_speed"] == 0
    hi = SafetyLimits().workspace["left"][1][0]
    assert np.max(log["slave_target_left"][:, 0]) <= hi + 1e-12
    steps = np.linalg.norm(np.diff(log["slave_target_left"], axis=0), axis=1)
    assert np.max(steps) <= 0.25 * 0.01 + 1e-9  # 10 ms log interval at 0.25 m/s
    assert "safety limits: left workspace" in r.summary()


def test_step_block_equals_step_sample_by_sample():
    from telescale.safety import SafetyFilter, SafetyLimits

    rng = np.random.default_rng(5)
    n = 500
    # Calm spans within every limit, a fast jump, a wall, a jaw snap.
    p = np.array([0.03, 0.03, 0.03]) + np.cumsum(rng.normal(0, 1e-4, (n, 3)), axis=0)
    p[200] += [0.01, 0.0, 0.0]
    p[300:340, 2] = -0.05
    jaw = np.full(n, 0.3)
    jaw[400:] = 1.2
    a = SafetyFilter(SafetyLimits(), "left", 0.001, p[0], 0.3)
    b = SafetyFilter(SafetyLimits(), "left", 0.001, p[0], 0.3)
    want = [a.step(p[k], float(jaw[k])) for k in range(n)]
    got_p, got_j = [], []
    for lo in range(0, n, 33):
        gp, gj = b.step_block(p[lo : lo + 33], jaw[lo : lo + 33])
        got_p.append(gp)
        got_j.append(gj)
    np.testing.assert_array_equal(np.concatenate(got_p), [w[0] for w in want])
    np.testing.assert_array_equal(np.concatenate(got_j), [w[1] for w in want])
    assert a.counts == b.counts and all(v > 0 for v in b.counts.values())
