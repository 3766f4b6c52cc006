"""Tests for telescale.kinematics: DH forward kinematics and the analytic inverse."""

import numpy as np
import pytest

import telescale.kinematics as K
from telescale.kinematics import (
    JOINT_LIMITS,
    forward,
    forward_frames,
    inverse,
    inverse_fast,
    tip_pose,
)


def random_joints(rng, n):
    q = rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1], size=(n, 6))
    q[:, 2] = rng.uniform(0.03, 0.24, size=n)
    return q


def test_zero_pose_tip_points_down_the_shaft():
    t = forward(np.zeros(6))
    # Shaft along -z of the RCM frame; the tip continues it and its z axis points along the jaws.
    np.testing.assert_allclose(t[:3, 2], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(t[:3, 3], [0, 0, -(-0.4318 + 0.4162 + 0.0091 + 0.0102)], atol=1e-12)


def test_shaft_direction_formula_matches_chain():
    rng = np.random.default_rng(3)
    for q in random_joints(rng, 50):
        z3 = forward_frames(q)[2][:3, 2]
        expected = [np.sin(q[0]) * np.cos(q[1]), -np.sin(q[1]), -np.cos(q[0]) * np.cos(q[1])]
        np.testing.assert_allclose(z3, expected, atol=1e-12)


def test_closed_form_tip_pose_equals_dh_chain():
    rng = np.random.default_rng(4)
    for q in random_joints(rng, 200):
        p, r = tip_pose(q)
        t = forward(q)
        np.testing.assert_allclose(p, t[:3, 3], atol=1e-12)
        np.testing.assert_allclose(r, t[:3, :3], atol=1e-12)


def test_inverse_round_trips_within_a_micrometre():
    rng = np.random.default_rng(5)
    for q in random_joints(rng, 500):
        t = forward(q)
        res = inverse(t, q_ref=q + rng.normal(0, 0.05, 6))
        assert res.ok, res.status
        np.testing.assert_allclose(forward(res.q)[:3, 3], t[:3, 3], atol=1e-6)
        np.testing.assert_allclose(forward(res.q)[:3, :3], t[:3, :3], atol=1e-6)


def test_inverse_prefers_the_solution_near_the_reference():
    q = np.array([0.2, -0.1, 0.12, 0.5, 0.3, -0.4])
    res = inverse(forward(q), q_ref=q)
    np.testing.assert_allclose(res.q, q, atol=1e-9)


@pytest.mark.parametrize("far", [np.array([0.0, 0.0, -0.5]), np.array([0.3, 0.0, 0.0])])
def test_unreachable_target_is_clamped_and_reported_never_nan(far):
    t = np.eye(4)
    t[:3, :3] = np.diag([1.0, -1.0, -1.0])
    t[:3, 3] = far
    res = inverse(t)
    assert not res.ok and res.status.startswith("clamped:")
    assert np.all(np.isfinite(res.q))
    assert np.all(res.q >= JOINT_LIMITS[:, 0] - 1e-12) and np.all(
        res.q <= JOINT_LIMITS[:, 1] + 1e-12
    )
    assert res.position_error > 0.01


def test_bad_target_rejected():
    with pytest.raises(ValueError, match="target"):
        inverse(np.full((4, 4), np.nan))
    assert inverse_fast(np.zeros(3), np.eye(3)).q.shape == (6,)


def _joint_path(rng, n, scale):
    """Poses along a random joint path (steps of ``scale`` rad), forward through the chain."""
    q0 = rng.uniform(K.JOINT_LIMITS[:, 0] * 0.8, K.JOINT_LIMITS[:, 1] * 0.8)
    q0[2] = rng.uniform(0.05, 0.2)
    qs = q0 + np.cumsum(rng.normal(scale=scale, size=(n, 6)), axis=0)
    poses = [K.tip_pose(q) for q in qs]
    return np.array([p for p, _ in poses]), np.array([r for _, r in poses])


@pytest.mark.parametrize("seed", range(12))
def test_inverse_block_equals_inverse_lists_row_by_row(seed):
    """The block solver gives the scalar solver's bits, statuses and branch memory, on smooth
    paths and on wild ones (branch changes, limits, clamps, roll turns at every row)."""
    rng = np.random.default_rng(seed)
    wild = seed % 3 == 2
    position, rotation = _joint_path(rng, 300, 0.3 if wild else 0.003)
    if seed % 4 == 1:
        position = position * 3.0  # out of reach: clamped rows
    start = None if seed % 5 == 0 else K._BRANCHES[seed % 4]
    ref = tuple(rng.uniform(-0.5, 0.5, 6).tolist())
    K._last_branch[0] = start
    rows, r = [], ref
    for p, rot in zip(position, rotation, strict=True):
        res = K.inverse_lists(p.tolist(), rot.tolist(), r)
        rows.append(res)
        r = tuple(res.q.tolist())
    branch_after = K._last_branch[0]
    K._last_branch[0] = start
    q, special = K.inverse_block(position, rotation, ref)
    assert q.tobytes() == np.array([res.q for res in rows]).tobytes()
    assert K._last_branch[0] == branch_after
    for i, res in enumerate(rows):
        assert (special[i].status if i in special else "ok") == res.status


def test_inverse_block_solves_a_smooth_path_in_numpy():
    """On a smooth path inside the limits only the first row (its reference far away) falls
    back to the scalar solver."""
    rng = np.random.default_rng(3)
    q = np.array([0.2, -0.1, 0.12, 0.3, 0.2, -0.1]) + np.cumsum(
        rng.normal(scale=0.001, size=(400, 6)), axis=0
    )
    poses = [K.tip_pose(row) for row in q]
    position, rotation = np.array([p for p, _ in poses]), np.array([r for _, r in poses])
    K._last_branch[0] = None
    out, special = K.inverse_block(position, rotation, (0.0,) * 6)
    assert len(special) <= 1
    np.testing.assert_allclose(out, q, atol=1e-9)
