"""Calibration: the pool is prefix-stable and the surrogate fit recovers a known population."""

import math

import numpy as np
import pytest

from telescale.calibrate import CONDITIONS, CalibrationConfig, fit_population, pool_specs
from telescale.errors import ConfigError
from telescale.study import PAPER


def test_pool_participants_do_not_depend_on_the_pool_size():
    small = pool_specs(CalibrationConfig(participants=8, seed=3))
    large = pool_specs(CalibrationConfig(participants=12, seed=3))
    assert len(small) == 8 * len(CONDITIONS) and len(large) == 12 * len(CONDITIONS)
    assert [(s.key, s.seed, s.params) for s in small] == [
        (s.key, s.seed, s.params) for s in large[: len(small)]
    ]
    assert {(s.scenario, s.delay_ms) for s in small} == set(CONDITIONS)


def _synthetic_pool(n=30, noise=0.2):
    """A pool whose outcomes are a known function of who the participant is: under delay
    impatient people (small w) err more, and slow hands (v_peak) take longer."""
    rng = np.random.default_rng(0)
    recs = []
    for s in pool_specs(CalibrationConfig(participants=n, seed=1)):
        p = s.params
        e0, _ = PAPER[s.delay_ms][s.scenario]["error"]
        t0, _ = PAPER[s.delay_ms][s.scenario]["time"]
        err = e0 * math.exp(2.0 * (0.5 - p["w"]) * (s.delay_ms > 0) + rng.normal(0, noise))
        time = t0 * (0.25 / p["v_peak"]) ** 0.6 * math.exp(rng.normal(0, noise / 2))
        recs.append(
            {
                "key": s.key,
                "participant": s.participant,
                "delay_ms": s.delay_ms,
                "scenario": s.scenario,
                "status": "completed",
                "weighted_error": err,
                "time_s": time,
                "participant_params": p,
            }
        )
    return recs


def test_fit_brings_the_predicted_means_to_the_paper():
    pop, rep = fit_population(_synthetic_pool(), draws=600, starts=1)
    # The synthetic outcomes equal the paper's at w = 0.5 and v_peak = 0.25: the fit finds them.
    assert pop.dists["w"].a == pytest.approx(0.5, abs=0.12)
    assert pop.dists["v_peak"].a == pytest.approx(0.25, rel=0.2)
    for key, v in rep["predicted"].items():
        fitted, paper = v["fitted"][0], v["paper"][0]
        assert abs(fitted - paper) < 0.25 * paper, key
    assert pop.name == "fitted" and pop.meta["pool_participants"] == 30


def test_fit_needs_a_pool():
    with pytest.raises(ConfigError, match="complete participants"):
        fit_population(_synthetic_pool()[:20])
