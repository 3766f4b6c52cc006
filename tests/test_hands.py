"""Master hand-speed statistics and the scale each reading of Eq. 5 gives them."""

import numpy as np
import pytest

from telescale.hands import MOVING, HandSpeed, scale_by_reading, scale_by_reading_lines
from telescale.scaling import VelocityFilter


def test_hand_speed_is_the_eq6_filter_split_into_holding_and_moving():
    rate = 1000.0
    t = np.arange(3000) / rate
    x = np.where(t < 1.0, 0.0, np.where(t < 2.0, 0.1 * (t - 1.0), 0.1))  # rest, 0.1 m/s, rest
    m = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    h = HandSpeed(rate, m[0])
    for part in np.array_split(m, 7):  # block by block = all at once
        h.add(part)
    s = h.stats()
    speeds = np.linalg.norm(VelocityFilter(rate, m[0]).update_many(m), axis=1)
    assert s["ticks"] == 3000
    assert s["holding_share"] == pytest.approx(np.mean(speeds < MOVING), abs=1e-6)
    assert s["moving"]["p50"] == pytest.approx(0.1, rel=1e-6)
    assert s["holding"]["p95"] == pytest.approx(0.0, abs=1e-9)
    assert HandSpeed(rate, m[0]).stats()["moving"] == {}


def test_every_trial_result_carries_its_hands_speed():
    from telescale import preset
    from telescale.trial import TrialConfig, run_trial

    r = run_trial(TrialConfig(scaling=preset("c=0.2"), time_limit=3.0, seed=1))
    assert set(r.hands) == {"left", "right"}
    assert r.hands["left"]["ticks"] == 3000
    assert 0 <= r.hands["left"]["holding_share"] <= 1


def test_scale_by_reading_reads_rest_corrective_and_ballistic_speeds():
    arm = {"holding": {"p50": 0.006}, "moving": {"p25": 0.04, "p95": 0.4}}
    recs = [{"hands": {"left": arm, "right": arm}, "status": "completed"}] * 3
    recs.append({"hands": {}, "status": "completed"})  # a record of before: not counted
    s = scale_by_reading(recs)
    assert s["n"] == 3
    assert s["scales"]["per-ms (default)"]["at rest"] == pytest.approx(0.1006)
    assert s["scales"]["si"]["at rest"] == pytest.approx(0.7)  # tremor alone: the 0.7
    assert s["scales"]["si"]["ballistic"] == pytest.approx(40.1)
    assert s["scales"]["si, cap=0.3"]["ballistic"] == 0.3
    text = "\n".join(scale_by_reading_lines(recs))
    assert "| scale, si | 0.7 | 4.1 | 40.1 |" in text
    assert scale_by_reading_lines([{"status": "completed"}]) == []
