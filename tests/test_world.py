"""Physics tests of telescale.world: kinematics agreement, tracking, rings, pegs, grasp assist."""

import math

import mujoco
import numpy as np
import pytest

from telescale import board as B
from telescale.errors import ConfigError
from telescale.kinematics import JOINT_LIMITS, JOINT_NAMES
from telescale.tools.scripted import Script, grasp, handoff, pick, place
from telescale.world import World, WorldConfig


@pytest.fixture
def world():
    return World()


def test_scene_compiles_and_steps_random_controls_without_warnings():
    w = World(WorldConfig(sleep=False))
    m, d = w.model, w.data
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    for _ in range(5):
        d.ctrl[:] = rng.uniform(lo, hi)
        w.step(100)
    assert all(d.warning[i].number == 0 for i in range(len(d.warning)))


def test_the_endoscope_looks_along_its_view_and_its_eyes_straddle_it(world):
    from telescale import board as B
    from telescale.mjcf import STEREO_BASELINE

    d = world.data
    view = np.array(B.ENDOSCOPE_VIEW) / np.linalg.norm(B.ENDOSCOPE_VIEW)
    for name in ("endoscope", "endoscope_left", "endoscope_right"):
        forward = -d.cam_xmat[world.model.camera(name).id].reshape(3, 3)[:, 2]  # cameras look -z
        np.testing.assert_allclose(forward, view, atol=1e-9)
    left, right = (
        d.cam_xpos[world.model.camera(n).id] for n in ("endoscope_left", "endoscope_right")
    )
    np.testing.assert_allclose(np.linalg.norm(right - left), STEREO_BASELINE, atol=1e-12)
    np.testing.assert_allclose((left + right) / 2, B.ENDOSCOPE_POS, atol=1e-12)


def test_mujoco_tip_equals_dh_forward_kinematics(world):
    m, d = world.model, world.data
    rng = np.random.default_rng(1)
    for _ in range(50):
        for arm in world.arm_names:
            q = rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])
            d.qpos[world.arms[arm].qadr] = q
        mujoco.mj_kinematics(m, d)
        for arm in world.arm_names:
            p_mj, r_mj = world.tip_pose(arm)
            p_dh, r_dh = world.tip_pose_fk(arm)
            np.testing.assert_allclose(p_mj, p_dh, atol=1e-6)
            np.testing.assert_allclose(r_mj, r_dh, atol=1e-6)


def test_joint_names_and_limits_match_the_dh_table(world):
    m = world.model
    for arm in world.arm_names:
        for i, j in enumerate(JOINT_NAMES):
            jid = m.joint(f"psm_{arm}/{j}").id
            np.testing.assert_allclose(m.jnt_range[jid], JOINT_LIMITS[i])


@pytest.mark.parametrize(
    "arm, direction", [("left", [1.0, 0.5, -0.4]), ("right", [-1.0, 0.6, -0.3])]
)
def test_tip_tracks_a_50mm_per_s_line_within_half_a_millimetre(world, arm, direction):
    q = world.down_quat()
    start = world.home_positions()[world.arm_names.index(arm)]
    u = np.asarray(direction) / np.linalg.norm(direction)
    errors = []
    for k in range(700):
        target = start + u * 0.05 * min(k * 0.001, 0.6)
        world.set_tip_target(arm, target, q)
        world.step()
        errors.append(np.linalg.norm(world.tip_pose(arm)[0] - target))
    assert max(errors[50:]) < 0.0005
    assert world.arms[arm].ik_status == "ok"


def test_ring_dropped_on_a_peg_settles_threaded_and_unstrained(world):
    x, y = B.PEG_XY["peg_front_right"]
    world.set_ring_pose("ring_front", np.array([x + 0.0008, y - 0.0005, 0.03]))
    world.step(1500)
    pts = world.ring_points("ring_front")
    centre = pts.mean(axis=0)
    assert np.hypot(centre[0] - x, centre[1] - y) < B.RING_RADIUS - B.PEG_RADIUS
    assert pts[:, 2].max() < 0.004  # fell down the peg onto the board
    assert abs(world.ring_strain("ring_front")) < 0.005
    assert np.all(np.isfinite(world.data.qpos))


def _grasp_on_peg(world, script):
    tip = grasp(script, "left", "ring_front")
    assert world.holders("ring_front") == {"left"}
    return tip


def test_held_ring_pulled_sideways_on_its_peg_strains_many_times_more_than_carrying(world):
    s = Script(world)
    strains = []
    s.observer = lambda w: strains.append(w.ring_strain("ring_front"))
    tip = _grasp_on_peg(world, s)
    rest = max(abs(v) for v in strains)
    s.move("left", tip + [0, 0, 0.004], duration=0.3)
    strains.clear()
    s.move("left", tip + [-0.020, 0, 0.004], duration=1.0)  # 20 mm sideways, still on the peg
    pulled = max(strains)
    # A clean carry of the same ring, for comparison.
    w2 = World()
    s2 = Script(w2)
    carry = []
    pick(s2, "left", "ring_front")
    s2.observer = lambda w: carry.append(w.ring_strain("ring_front"))
    s2.move("left", s2.target["left"][0] + [0.03, 0.01, 0.0], duration=1.0)
    assert pulled > 0.05
    assert pulled > 10 * max(rest, max(carry))


def test_ring_held_by_both_arms_and_pulled_apart_strains(world):
    s = Script(world)
    pick(s, "left", "ring_front")
    centre = world.ring_points("ring_front").mean(axis=0)
    s.move("left", s.target["left"][0] + (np.array([0.05, 0.045, 0.035]) - centre), duration=1.0)
    grasp(s, "right", "ring_front")
    assert world.holders("ring_front") == {"left", "right"}
    clean = world.ring_strain("ring_front")
    strains = []
    s.observer = lambda w: strains.append(w.ring_strain("ring_front"))
    s.move("left", s.target["left"][0] + [-0.004, 0, 0], duration=0.5)
    s.move("right", s.target["right"][0] + [0.004, 0, 0], duration=0.5)
    assert max(strains) > 0.05
    assert max(strains) > 10 * abs(clean)


def _push_peg(world, depth, duration):
    s = Script(world)
    px, py = B.PEG_XY["peg_back_right"]
    q = world.down_quat()
    start = np.array([px + 0.009, py, 0.014])
    s.move("right", start + [0, 0, 0.01], q, jaw=0.0, duration=0.7)
    s.move("right", start, duration=0.4)
    s.move("right", np.array([px + B.PEG_RADIUS + 0.0009 - depth, py, 0.014]), duration=duration)
    s.hold(0.3)
    during = world.peg_state("peg_back_right")[1]
    s.move("right", np.array([px + 0.012, py, 0.03]), duration=0.5)
    s.hold(1.5)
    return during


def test_light_touch_moves_a_peg_only_a_little_and_the_weld_holds(world):
    during = _push_peg(world, depth=0.0003, duration=0.5)
    assert not world.pegs["peg_back_right"].broken
    assert math.degrees(during) < 2.0
    assert world.peg_displacement("peg_back_right") < 0.0003


def test_tool_rammed_into_a_peg_breaks_its_weld_and_it_falls(world):
    _push_peg(world, depth=0.008, duration=0.25)
    assert world.pegs["peg_back_right"].broken
    assert math.degrees(world.peg_state("peg_back_right")[1]) > 60
    assert ("peg_break", "peg_back_right") in [(k, n) for _, k, n in world.events]


def test_scripted_transfer_moves_the_ring_to_the_other_peg_without_a_slip(world):
    s = Script(world)
    pick(s, "left", "ring_front")
    handoff(s, "left", "right", "ring_front", np.array([0.05, 0.045, 0.035]))
    place(s, "right", "ring_front", "peg_front_right")
    s.hold(0.5)
    kinds = [k for _, k, _ in world.events]
    assert not any(k.startswith("slip") for k in kinds), world.events
    assert kinds == ["grasp:left", "grasp:right", "release:left", "release:right"]
    centre = world.ring_points("ring_front").mean(axis=0)
    x, y = B.PEG_XY["peg_front_right"]
    assert np.hypot(centre[0] - x, centre[1] - y) < B.RING_RADIUS - B.PEG_RADIUS
    assert world.holders("ring_front") == frozenset()
    assert not any(p.broken for p in world.pegs.values())


def test_reset_right_to_left_starts_rings_on_the_right_pegs(world):
    world.reset("right-to-left")
    centre = world.ring_points("ring_back").mean(axis=0)
    np.testing.assert_allclose(centre[:2], B.PEG_XY["peg_back_right"], atol=1e-9)
    with pytest.raises(ConfigError, match="direction"):
        world.reset("sideways")


def test_bad_world_config_rejected():
    with pytest.raises(ConfigError, match="timestep"):
        WorldConfig(timestep=0.0)
    with pytest.raises(ConfigError, match="grasp_close"):
        WorldConfig(grasp_close=0.5, grasp_open=0.2)
    with pytest.raises(ConfigError, match="scene"):
        World(scene="/nonexistent.xml")


def test_a_non_finite_state_stops_the_physics_with_the_reason(world):
    from telescale.errors import SimulationError

    world.step(10)
    world.data.qvel[world.rings["ring_front"].root_qadr - 0] = float("nan")
    with pytest.raises(SimulationError, match="diverged"):
        world.step(5)


def test_a_diverging_trial_ends_as_diverged_and_is_not_scored(monkeypatch):
    from telescale.errors import SimulationError
    from telescale.trial import TrialConfig, run_trial

    original = World._step_once  # every step, the trial's and step()'s

    def blow_up(self):
        if self.time > 0.5:
            raise SimulationError(
                f"physics diverged at t={self.time:.4f} s (bad acceleration, MuJoCo warning)"
            )
        original(self)

    monkeypatch.setattr(World, "_step_once", blow_up)
    r = run_trial(TrialConfig(time_limit=5))
    assert r.status == "diverged" and not r.completed and r.weighted_error == -1
    assert "bad acceleration" in r.reason


@pytest.mark.parametrize("arm", ["left", "right"])
def test_both_tips_reach_every_peg_without_clamping(world, arm):
    from telescale.task import grasp_pose

    for peg, (x, y) in B.PEG_XY.items():
        for side in (-1.0, 1.0):  # the ring's left and right grasp points around this peg
            point = np.array([x + side * B.RING_RADIUS, y, B.RING_TUBE_RADIUS])
            tip, quat = grasp_pose(point, np.array([side, 0.0, 0.0]))
            for target in (tip, tip + [0, 0, 0.03]):
                res = world.set_tip_target(arm, target, quat)
                assert res.ok, (arm, peg, side, res.status)


def test_second_reset_writes_the_jaw_actuators_again(world):
    # set_jaw skips writing an unchanged command; mj_resetData zeroes the actuators, so a reset
    # must not leave them at zero because the remembered command equals the new one.
    world.reset()
    first = world.data.ctrl.copy()
    world.set_jaw("left", -0.3)
    world.step(5)
    world.reset()
    world.reset()
    np.testing.assert_array_equal(world.data.ctrl, first)
    assert world.data.ctrl[world.arms["left"].jaw_act[0]] == 0.3


def test_a_ring_at_rest_is_read_once_and_again_when_it_wakes(world):
    from telescale.sensing import ring_view, threaded_on

    world.step(3000)  # the rings settle and sleep
    assert world.at_rest("ring_front")
    first = ring_view(world, "ring_front")
    assert "ring_front" in world.rest_memo
    direct = world.ring_points("ring_front")
    np.testing.assert_array_equal(first[0], direct)
    assert first[1] == world.ring_strain("ring_front")
    assert first[2] == threaded_on(world, direct) == "peg_front_left"
    first[0][:] = 0.0  # callers get a copy: the memo stays intact
    np.testing.assert_array_equal(ring_view(world, "ring_front")[0], direct)
    s = Script(world)
    pick(s, "left", "ring_front")
    assert not world.at_rest("ring_front")
    pts, _, on = ring_view(world, "ring_front")
    assert "ring_front" not in world.rest_memo
    assert pts[:, 2].min() > direct[:, 2].max() and on is None  # lifted off its peg


def test_a_step_whose_state_mujoco_reset_ends_the_trial_as_diverged(monkeypatch):
    from telescale.errors import SimulationError
    from telescale.trial import TrialConfig, run_trial

    original = World._step_once  # every step, the trial's and step()'s

    def blow_up(self):
        if self.time > 0.5:
            self.data.time = 0.0  # what MuJoCo does to a state it finds bad
            raise SimulationError(
                "physics diverged at t=0.5010 s (bad acceleration, MuJoCo warning)"
            )
        original(self)

    monkeypatch.setattr(World, "_step_once", blow_up)
    r = run_trial(TrialConfig(time_limit=5))
    assert r.status == "diverged" and r.weighted_error == -1
    assert r.time_s == pytest.approx(0.501, abs=0.002)


def test_servo_targets_move_no_faster_than_the_joint_speed_limits(world):
    from telescale.kinematics import JOINT_SPEED_LIMITS

    a = world.arms["left"]
    home = world.data.ctrl[a.act].copy()
    n = 200
    poses = np.tile(world.home_positions()[0], (n, 1)), np.tile(world.down_quat(), (n, 1))
    rows = world.joint_targets("left", *poses)
    np.testing.assert_array_equal(rows, np.tile(home, (n, 1)))  # within the limits: the IK's own
    assert a.speed_count == 0
    # As if the last target had the roll half a turn away (an IK branch flip): the targets turn
    # back at the roll's speed limit and reach the solution after pi / (6 pi rad/s) = 1/6 s.
    start = home + [0.0, 0.0, 0.0, np.pi, 0.0, 0.0]
    a.servo_q = start.copy()
    rows = world.joint_targets("left", *poses)
    step = JOINT_SPEED_LIMITS * world.config.timestep
    assert (np.abs(np.diff(np.vstack([start, rows]), axis=0)) <= step * (1 + 1e-12)).all()
    held = math.floor(np.pi / step[3])
    assert a.speed_count == held
    np.testing.assert_allclose(rows[held - 1, 3], start[3] - held * step[3])
    np.testing.assert_allclose(rows[held:], np.tile(home, (n - held, 1)), atol=1e-12)
    world.reset()
    assert world.arms["left"].speed_count == 0


def test_block_ik_equals_the_per_tick_solve_bit_for_bit():
    """World._solve_block (the trial's path) gives the per-tick _solve's targets and leaves the
    arm's IK state as it would: poses that stand (skipped solves), held and turning
    orientations, a jump a branch away, and a target out of reach."""
    rng = np.random.default_rng(7)
    a_world, b_world = World(), World()
    home = a_world.home_positions()[0]
    quat = a_world.down_quat()
    n = 600
    pos = home + np.cumsum(rng.normal(scale=2e-5, size=(n, 3)), axis=0)
    pos[100:180] = pos[99]  # standing still: every solve skipped
    pos[180:190] += rng.normal(scale=2e-6, size=(10, 3))  # trembling below IK_SKIP
    pos[400:420] += [0.0, 0.0, -0.5]  # out of reach: clamped
    quats = np.tile(quat, (n, 1))
    turn = np.linspace(0.0, 0.4, 200)
    quats[200:400] = np.column_stack([np.cos(turn), np.zeros(200), np.sin(turn), np.zeros(200)])
    quats[500:] = -quats[500:]  # the same rotation, the other sign: a new key
    for arm in ("left", "right"):
        a, b = a_world.arms[arm], b_world.arms[arm]
        for lo, hi in ((0, 150), (150, 151), (151, 480), (480, n)):
            block = a_world._solve_block(a, pos[lo:hi], quats[lo:hi])
            ticks = np.array(
                [
                    b_world._solve(b, *p, *q).q
                    for p, q in zip(pos[lo:hi].tolist(), quats[lo:hi].tolist(), strict=True)
                ]
            )
            assert block.tobytes() == ticks.tobytes()
            for field in ("last_target", "q_ref_t", "ik_status", "clamp_count", "rot_key"):
                assert getattr(a, field) == getattr(b, field), field
            assert a.rot_local == b.rot_local
            assert a.last_ik.q.tobytes() == b.last_ik.q.tobytes()
    assert a_world.arms["left"].clamp_count > 0  # the reach test did reach past the limits


def test_a_non_finite_state_stops_the_trials_step_too(world):
    """drive(), the trial's step, runs the same health check as step()."""
    from telescale.errors import SimulationError

    ctrl = world.data.ctrl.copy()
    world.drive(ctrl, (0.5, 0.5))
    world.data.qvel[world.rings["ring_front"].root_qadr] = float("nan")
    with pytest.raises(SimulationError, match="diverged"):
        for _ in range(5):
            world.drive(ctrl, (0.5, 0.5))
