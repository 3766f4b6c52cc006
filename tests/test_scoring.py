"""Regression tests of the Table 1 scorer: golden streams, edge cases, bad input, physics scenarios."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from telescale import board as B
from telescale.errors import ConfigError
from telescale.scoring import STRETCH_THRESHOLD, Scorer, ScoringConfig, score_stream, stretch_weight
from telescale.sensing import Observation, observe, winding_number

DATA = Path(__file__).parent / "data" / "scoring"
GOLDEN = sorted(DATA.glob("*.json"))


def expand(fixture: dict) -> list[Observation]:
    """Observations at k * dt up to 'end'; each takes the state of the first segment reaching t."""
    dt, end = fixture["dt"], fixture["end"]
    segs = fixture["segments"]
    out = []
    for k in range(round(end / dt) + 1):
        t = round(k * dt, 9)
        seg = next(s for s in segs if s["until"] >= t - 1e-12)
        out.append(Observation.from_dict({"t": t, **seg.get("state", {})}))
    return out


def test_there_is_a_golden_stream_for_every_kind():
    kinds = set()
    for path in GOLDEN:
        kinds |= {e[0] for e in json.loads(path.read_text())["expected"]["episodes"]}
    assert kinds == {
        "touch_peg",
        "touch_ground",
        "stretch_handoff",
        "drop_ring",
        "stretch_on_peg",
        "move_peg",
        "knock_down_peg",
    }


@pytest.mark.parametrize("path", GOLDEN, ids=[p.stem for p in GOLDEN])
def test_golden_stream(path):
    fixture = json.loads(path.read_text())
    total, episodes = score_stream(expand(fixture), end_time=fixture.get("end_time"))
    got = sorted(
        (e.kind, e.subject, round(e.start, 6), round(e.end, 6), e.weight) for e in episodes
    )
    want = sorted(
        (k, s, round(a, 6), round(b, 6), w) for k, s, a, b, w in fixture["expected"]["episodes"]
    )
    assert got == want, fixture["description"]
    assert total == fixture["expected"]["total"]


@pytest.mark.parametrize(
    "kind, duration, weight",
    [
        ("stretch_on_peg", 0.6, 4),
        ("stretch_on_peg", 1.0, 4),
        ("stretch_on_peg", 1.0 + 1e-6, 8),
        ("stretch_on_peg", 1.5, 8),
        ("stretch_on_peg", 2.0, 8),
        ("stretch_on_peg", 2.5, 12),
        ("stretch_handoff", 1.4, 6),
        ("stretch_handoff", 0.3, 2),
    ],
)
def test_additional_second_rule(kind, duration, weight):
    assert stretch_weight(kind, duration) == weight


def test_same_stream_twice_gives_the_same_events():
    fixture = json.loads((DATA / "simultaneous.json").read_text())
    a = score_stream(expand(fixture))
    b = score_stream(expand(fixture))
    assert a == b


def test_touch_that_moves_a_peg_scores_only_the_move():
    obs = [Observation.from_dict({"t": 0.0})]
    for k in range(1, 40):
        t = k * 0.01
        d = {"t": t, "instrument_peg": [["left", "peg_front_left"]]}
        if t >= 0.2:
            d["pegs"] = {"peg_front_left": {"displacement": 0.003}}
        obs.append(Observation.from_dict(d))
    total, episodes = score_stream(obs)
    assert [e.kind for e in episodes] == ["move_peg"] and total == 10


def test_stream_going_back_in_time_is_an_error():
    s = Scorer()
    s.update(Observation.from_dict({"t": 1.0}))
    with pytest.raises(ConfigError, match="back in time"):
        s.update(Observation.from_dict({"t": 0.5}))


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"t": 0.1, "rings": {"ring_front": {"strain": float("nan")}}}, "strain"),
        ({"t": 0.1, "instrument_peg": [["middle", "peg_front_left"]]}, "arm='middle'"),
        ({"t": 0.1, "instrument_peg": [["left", "peg_centre"]]}, "peg='peg_centre'"),
        ({"t": 0.1, "instrument_ground": ["third"]}, "arm='third'"),
        ({"t": 0.1, "rings": {"ring_middle": {}}}, "ring='ring_middle'"),
        ({"t": float("inf")}, "time"),
    ],
)
def test_bad_observations_are_clear_errors(bad, match):
    with pytest.raises(ConfigError, match=match):
        Scorer().update(Observation.from_dict(bad))


def test_bad_config_and_unknown_keys():
    with pytest.raises(ConfigError, match="stretch_threshold"):
        ScoringConfig(stretch_threshold=0.0)
    with pytest.raises(ConfigError, match="keys"):
        Observation.from_dict({"t": 0.0, "ringz": {}})


def test_winding_number():
    a = np.linspace(0, 2 * math.pi, 17)[:-1]
    ring = np.column_stack([np.cos(a), np.sin(a)])
    assert winding_number(ring, [0.0, 0.0]) == pytest.approx(1.0)
    assert winding_number(ring, [3.0, 0.0]) == pytest.approx(0.0, abs=1e-12)


# -- physics scenarios: scripted motions in the real scene, each with its exact score ---------------

from telescale.tools.scripted import Script, grasp, handoff, pick, place  # noqa: E402
from telescale.world import World  # noqa: E402


class Scored:
    """A World, a Script that observes every step, and a Scorer fed by it."""

    def __init__(self):
        self.world = World()
        self.scorer = Scorer()
        self.script = Script(self.world, observer=lambda w: self.scorer.update(observe(w)))

    def result(self):
        self.script.hold(0.3)
        self.scorer.finish(self.world.time)
        return self.scorer.weighted_error, self.scorer.counts()


def _only(counts, **expected):
    return {k: v for k, v in counts.items() if v} == expected


def test_physics_tap_a_peg_scores_touch_peg_1():
    sc = Scored()
    px, py = B.PEG_XY["peg_back_right"]
    q = sc.world.down_quat()
    s = sc.script
    s.move("right", [px + 0.009, py, 0.024], q, jaw=0.0, duration=0.7)
    s.move("right", [px + 0.009, py, 0.014], duration=0.4)
    s.move("right", [px + B.PEG_RADIUS + 0.0006, py, 0.014], duration=0.5)
    s.move("right", [px + 0.012, py, 0.03], duration=0.5)
    total, counts = sc.result()
    assert _only(counts, touch_peg=1) and total == 1, counts


def test_physics_press_the_board_scores_touch_ground_2():
    sc = Scored()
    q = sc.world.down_quat()
    s = sc.script
    s.move("left", [0.012, 0.02, 0.01], q, jaw=0.0, duration=0.8)
    s.move("left", [0.012, 0.02, 0.0015], duration=0.5)  # jaw tips below the board top
    s.move("left", [0.012, 0.02, 0.02], duration=0.5)
    total, counts = sc.result()
    assert _only(counts, touch_ground=1) and total == 2, counts


def test_the_camera_sees_a_press_into_the_board_and_the_scorer_still_counts_it():
    from telescale.env import percept

    world, scorer, frames = World(), Scorer(), []
    steps = [0]

    def both(w):  # the scorer every step, the camera every 33rd, as a trial does
        scorer.update(observe(w))
        steps[0] += 1
        if steps[0] % 33 == 0:
            frames.append((w.time, percept(w).touched))

    s = Script(world, observer=both)
    q = world.down_quat()
    s.move("left", [0.012, 0.02, 0.01], q, jaw=0.0, duration=0.8)
    s.move("left", [0.012, 0.02, 0.0015], duration=0.5)
    s.move("left", [0.012, 0.02, 0.02], duration=0.5)
    s.hold(0.3)
    scorer.finish(world.time)
    assert {k: v for k, v in scorer.counts().items() if v} == {"touch_ground": 1}
    touched = [t for t, arms in frames if arms]
    assert touched and all(arms <= {"left"} for _, arms in frames)
    # Seen only around the press (0.8-1.8 s), frame by frame while it lasts, never before.
    assert 0.8 < touched[0] and touched[-1] < 1.8 and len(touched) >= 3


def test_physics_open_the_jaw_over_the_board_scores_drop_ring_3():
    sc = Scored()
    s = sc.script
    pick(s, "left", "ring_front")
    s.move("left", s.target["left"][0] + [-0.005, -0.02, 0.0], duration=0.8)  # clear of every peg
    s.move("left", jaw=0.5, duration=0.2)
    s.hold(1.0)
    total, counts = sc.result()
    assert _only(counts, drop_ring=1) and total == 3, counts


def test_physics_drag_a_held_ring_against_its_peg_2_5_s_scores_stretch_on_peg_12():
    sc = Scored()
    s = sc.script
    tip = grasp(s, "left", "ring_front")
    s.move("left", tip + [0, 0, 0.004], duration=0.3)
    s.move("left", tip + [-0.0075, 0, 0.004], duration=0.4)  # caught on the peg: stretched
    s.hold(2.2)
    s.move("left", tip + [0, 0, 0.004], duration=0.4)
    total, counts = sc.result()
    assert _only(counts, stretch_on_peg=1) and total == 12, (counts, sc.scorer.episodes)


def test_physics_pull_apart_during_handoff_scores_stretch_handoff_2():
    sc = Scored()
    s = sc.script
    w = sc.world
    pick(s, "left", "ring_front")
    centre = w.ring_points("ring_front").mean(axis=0)
    s.move("left", s.target["left"][0] + (np.array([0.05, 0.045, 0.035]) - centre), duration=1.0)
    grasp(s, "right", "ring_front")
    left0 = s.target["left"][0].copy()
    s.move("left", left0 + [-0.008, 0, 0], duration=0.4)
    s.hold(0.3)
    s.move("left", left0, duration=0.4)
    total, counts = sc.result()
    assert _only(counts, stretch_handoff=1) and total == 2, (counts, sc.scorer.episodes)


def _push(sc, depth, duration):
    px, py = B.PEG_XY["peg_back_right"]
    q = sc.world.down_quat()
    s = sc.script
    s.move("right", [px + 0.009, py, 0.024], q, jaw=0.0, duration=0.7)
    s.move("right", [px + 0.009, py, 0.014], duration=0.4)
    s.move("right", [px + B.PEG_RADIUS + 0.0009 - depth, py, 0.014], duration=duration)
    s.hold(0.3)
    s.move("right", [px + 0.012, py, 0.03], duration=0.5)
    s.hold(1.0)


def test_physics_nudge_a_peg_scores_move_peg_10():
    sc = Scored()
    _push(sc, depth=0.0032, duration=0.6)
    total, counts = sc.result()
    assert not sc.world.pegs["peg_back_right"].broken
    assert _only(counts, move_peg=1) and total == 10, (counts, sc.scorer.episodes)


def test_physics_ram_a_peg_scores_knock_down_peg_20():
    sc = Scored()
    _push(sc, depth=0.008, duration=0.25)
    total, counts = sc.result()
    assert sc.world.pegs["peg_back_right"].broken
    assert _only(counts, knock_down_peg=1) and total == 20, (counts, sc.scorer.episodes)


def test_physics_clean_transfer_scores_0():
    sc = Scored()
    s = sc.script
    pick(s, "left", "ring_front")
    handoff(s, "left", "right", "ring_front", np.array([0.05, 0.045, 0.035]))
    place(s, "right", "ring_front", "peg_front_right")
    total, counts = sc.result()
    assert total == 0, (counts, sc.scorer.episodes)
    final = observe(sc.world).ring("ring_front")
    assert final.threaded_on == "peg_front_right" and not final.holders


def test_threshold_is_the_documented_constant():
    assert ScoringConfig().stretch_threshold == STRETCH_THRESHOLD == 0.02


# -- rules at their edges, each from an event the simulator makes --------------------------------


class Recorded(Scored):
    """Scored, keeping every observation and the episodes as they stood after it."""

    def __init__(self):
        self.world = World()
        self.scorer = Scorer()
        self.observations, self.after = [], []

        def watch(w):
            o = observe(w)
            self.scorer.update(o)
            self.observations.append(o)
            self.after.append(self.scorer.counts())

        self.script = Script(self.world, observer=watch)

    def peg(self, i, name):
        return next(p for p in self.observations[i].pegs if p.name == name)


def _nudge_back_then_ram(sc):
    """Tilt peg_back_right past 5 degrees, let it spring back, then ram it within 0.1 s."""
    px, py = B.PEG_XY["peg_back_right"]
    s = sc.script
    s.move("right", [px + 0.009, py, 0.024], sc.world.down_quat(), jaw=0.0, duration=0.7)
    s.move("right", [px + 0.009, py, 0.014], duration=0.4)
    for depth, duration, hold in ((0.0045, 0.4, 0.05), (0.0, 0.04, 0.0), (0.012, 0.05, 0.3)):
        s.move("right", [px + B.PEG_RADIUS + 0.0009 - depth, py, 0.014], duration=duration)
        if hold:
            s.hold(hold)
    s.move("right", [px + 0.012, py, 0.03], duration=0.5)


def test_a_weld_broken_while_the_peg_tilts_under_45_degrees_is_a_knock_down_at_once():
    sc = Recorded()
    _nudge_back_then_ram(sc)
    total, counts = sc.result()
    first = next(i for i in range(len(sc.observations)) if sc.peg(i, "peg_back_right").broken)
    assert math.degrees(sc.peg(first, "peg_back_right").tilt) < 45  # standing when it broke
    assert sc.after[first]["knock_down_peg"] == 1  # scored on the break, not on the fall
    assert _only(counts, knock_down_peg=1) and total == 20, sc.scorer.episodes


def test_a_knock_down_within_0_1_s_of_a_finished_move_replaces_the_move():
    sc = Recorded()
    _nudge_back_then_ram(sc)
    total, counts = sc.result()
    cfg = ScoringConfig()

    def moved(i):
        p = sc.peg(i, "peg_back_right")
        return p.displacement > cfg.move_displacement or p.tilt > cfg.move_tilt

    first_move = next(i for i in range(len(sc.observations)) if moved(i))
    broke = next(i for i in range(len(sc.observations)) if sc.peg(i, "peg_back_right").broken)
    # The move had finished (the peg back within both thresholds) before the weld broke, and the
    # break came less than merge_gap after it.
    still = [i for i in range(first_move, broke) if not moved(i)]
    assert still, "the peg never settled between the nudge and the ram"
    gap = sc.observations[broke].time - sc.observations[still[0]].time
    assert 0 < gap < cfg.merge_gap
    (ep,) = sc.scorer.episodes
    assert ep.kind == "knock_down_peg" and ep.start == sc.observations[first_move].time
    assert _only(counts, knock_down_peg=1) and total == 20


def test_a_ring_held_by_both_arms_while_touching_a_peg_stretches_on_the_peg():
    """The rule in force: a stretch that starts while the ring touches a peg is stretch_on_peg
    (4), even when both arms hold it (stretch_handoff would be 2)."""
    sc = Recorded()
    s = sc.script
    tl = grasp(s, "left", "ring_front")
    s.move("left", tl + [0, 0, 0.004], duration=0.3)
    tr = grasp(s, "right", "ring_front")
    s.move("right", tr + [0, 0, 0.004], duration=0.3)
    s.move("right", tr + [0.006, 0, 0.004], duration=0.4)  # pull it against the peg
    s.hold(0.5)
    s.move("right", tr + [0, 0, 0.004], duration=0.4)
    total, counts = sc.result()
    (ep,) = sc.scorer.episodes
    at = next(o for o in sc.observations if o.time == ep.start).ring("ring_front")
    assert at.holders == {"left", "right"} and at.touches_peg
    assert ep.kind == "stretch_on_peg" and ep.duration <= 1.0
    assert _only(counts, stretch_on_peg=1) and total == 4


def test_releasing_a_strained_ring_ends_the_stretch():
    from telescale.tools.scripted import JAW_OPEN

    sc = Recorded()
    s = sc.script
    tip = grasp(s, "left", "ring_front")
    s.move("left", tip + [0, 0, 0.004], duration=0.3)
    s.move("left", tip + [-0.0075, 0, 0.004], duration=0.4)  # caught on the peg: stretched
    s.hold(1.2)
    s.move("left", jaw=JAW_OPEN, duration=0.2)  # let go while it is stretched
    s.hold(0.5)
    total, counts = sc.result()
    (ep,) = sc.scorer.episodes
    release = next(t for t, what, _ in sc.world.events if what == "release:left")
    unheld = next(o for o in sc.observations if not o.ring("ring_front").holders and o.time > 2)
    # Still strained when let go: the release, not the strain, ended the episode.
    assert unheld.ring("ring_front").strain > STRETCH_THRESHOLD
    assert ep.kind == "stretch_on_peg" and ep.end < unheld.time and release - ep.end < 0.002
    assert 1.0 < ep.duration < 2.0
    assert _only(counts, stretch_on_peg=1) and total == 8  # 4 + 4 * ceil(T - 1 s), T in (1, 2)


def test_a_ring_knocked_off_its_peg_onto_the_board_is_dropped_and_the_peg_knocked_down():
    """Ramming the ring's own peg: the peg falls (20), the ring, held by nobody, leaves it and
    lies on the board (a drop, 3); the touch that did it is part of the knock-down."""
    sc = Recorded()
    px, py = B.PEG_XY["peg_front_left"]
    s = sc.script
    s.move("left", [px - 0.011, py, 0.024], sc.world.down_quat(), jaw=0.0, duration=0.7)
    s.move("left", [px - 0.011, py, 0.014], duration=0.4)
    s.move("left", [px + 0.009, py, 0.014], duration=0.3)
    s.hold(0.3)
    s.move("left", [px - 0.012, py, 0.03], duration=0.5)
    s.hold(1.0)
    total, counts = sc.result()
    # Off its peg for good, then on the board: the first observation off the peg may catch it
    # in the air, and a ring asleep at rest makes no contacts, so any observation will do.
    off = [o for o in sc.observations if o.ring("ring_front").threaded_on is None]
    assert off and off[-1] is sc.observations[-1]
    assert any(o.ring("ring_front").touches_board for o in off)
    assert not any(o.ring("ring_front").holders for o in off)
    assert _only(counts, knock_down_peg=1, drop_ring=1) and total == 23, sc.scorer.episodes


def test_a_stretch_on_a_peg_off_its_peg_at_the_end_ends_where_it_left_the_peg():
    """The trial ends 50 ms after the strained ring left the peg (inside merge_gap): the
    episode closes at its last observation on the peg, not at the end time."""
    stream = [
        Observation.from_dict(
            {
                "t": t,
                "rings": {
                    "ring_front": {"holders": ["left"], "strain": 0.03, "touches_peg": t < 1.0}
                },
            }
        )
        for t in (0.5, 0.75, 0.99, 1.01, 1.04)
    ]
    total, (ep,) = score_stream(stream, end_time=2.0)
    assert (ep.kind, ep.start, ep.end, total) == ("stretch_on_peg", 0.5, 0.99, 4)
