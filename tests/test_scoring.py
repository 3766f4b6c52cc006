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
