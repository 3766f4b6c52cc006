"""Learned scaling: the tuner's pieces and a tiny end-to-end run."""

import json

import pytest
from _scripts import assert_one_line_error, run_script

import telescale.commands.tune as tune_scaling  # noqa: E402
from telescale.errors import ConfigError
from telescale.tune import TuneConfig, default_params, evaluate, pareto, trialsets, tune


def test_the_front_keeps_the_points_nothing_beats_on_both_error_and_time():
    pts = [(100, 5), (90, 7), (120, 2), (95, 6), (130, 3), (90, 8)]
    assert pareto(pts) == [1, 3, 0, 2]


def test_training_and_held_out_trials_are_disjoint_and_reproducible():
    cfg = TuneConfig(participants=4, seeds=2, held_out=6)
    train, test = trialsets(cfg)
    assert len(train.pairs) == 8 and len(test.pairs) == 6
    assert not {p for p, _ in train.pairs} & {p for p, _ in test.pairs}
    assert trialsets(cfg) == (train, test)
    one_train, one_test = trialsets(TuneConfig(participant_seed=3, seeds=2, held_out=4))
    assert {p for p, _ in one_train.pairs + one_test.pairs} == {3}
    assert not {s for _, s in one_train.pairs} & {s for _, s in one_test.pairs}


def test_the_defaults_are_the_papers():
    assert default_params("velocity") == {"v1": 0.1, "v2": 100.0, "vel_max_scale": None}
    assert default_params("positional") == {
        "scale": 0.2,
        "k": 100.0,
        "min_scale": 0.5,
        "max_scale": 1.0,
    }


def test_candidates_are_made_valid_policies():
    from telescale.scaling import Scaling
    from telescale.tune import _clean

    v = _clean("velocity", {"v1": 0.3, "v2": 50.0, "vel_max_scale": 0.1})
    assert v["vel_max_scale"] == 0.3
    Scaling.from_params("velocity", **v)
    p = _clean("positional", {"scale": 0.2, "k": 100.0, "min_scale": 0.8, "max_scale": 0.5})
    assert p["max_scale"] == 0.8
    Scaling.from_params("positional", **p)


def test_bad_settings_are_refused():
    for kw in ({"mode": "magic"}, {"budget": 1}, {"held_out": 1}, {"lam": -1.0}):
        with pytest.raises(ConfigError):
            TuneConfig(**kw)


def test_a_tiny_tuning_run_keeps_its_budget_and_compares_on_held_out_trials(tmp_path):
    cfg = TuneConfig(
        mode="constant", participants=1, held_out=2, budget=3, time_limit=4.0, delay_ms=750
    )
    result = tune(cfg, workers=1)
    assert len(result["evaluations"]) == 3
    train, test = trialsets(cfg)
    assert [list(x) for x in test.pairs] == result["held_out"]
    again = evaluate(cfg, default_params("constant"), train, workers=1)  # common random numbers
    assert again.to_dict() == result["defaults"]
    assert result["best"]["objective"] == min(e["objective"] for e in result["evaluations"])
    assert isinstance(result["beats_defaults_held_out"], bool)
    json.dumps(result)  # JSON-ready
    # 4 s is too short to finish: the report says every trial stopped and how it was counted
    assert set(result["held_out_best"]["statuses"]) == {"time_limit"}
    tune_scaling.write_report(result, str(tmp_path))
    text = (tmp_path / "report.md").read_text()
    assert "| best, held out | 2 |" in text and text.count(" | 2 |\n") == 2  # held-out rows
    assert "| defaults, training | 1 |" in text and text.count(" | 1 |\n") == 2
    assert "A trial not finished within 4 s counts its errors so far and 4 s." in text


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--budget", "0"], "--budget: '0' must be > 0"),
        (["--mode", "magic"], "invalid choice: 'magic'"),
        (["--budget", "1"], "budget=1 is invalid"),
    ],
)
def test_bad_tuner_flags_get_a_one_line_error(tmp_path, flags, message):
    r = run_script("tune_scaling.py", "--out", str(tmp_path / "t"), *flags)
    assert_one_line_error(r, message)
    assert not (tmp_path / "t").exists()


def test_the_report_calls_a_lower_held_out_mean_a_win_only_when_it_is_significant():
    def verdict(beats, p):
        return tune_scaling._verdict({"beats_defaults_held_out": beats, "held_out_p": p})

    assert verdict(True, 0.01) == "beat"
    assert verdict(True, 0.49).startswith("score lower than, but not significantly")
    assert verdict(True, float("nan")).startswith("score lower than")
    assert verdict(False, 0.01) == "score significantly worse than"  # overfit
    assert verdict(False, 0.3) == "do not beat"
