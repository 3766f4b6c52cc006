"""Populations: drawing, the JSON file format, the default (fitted) file, bad files."""

import json

import numpy as np
import pytest

from telescale.errors import ConfigError
from telescale.population import (
    ORDER,
    PROPOSAL,
    STARTING,
    Dist,
    Population,
    default_population,
    population_path,
    sample_participant,
)


def test_a_population_and_a_seed_give_one_participant():
    a = STARTING.sample(np.random.default_rng(5))
    b = STARTING.sample(np.random.default_rng(5))
    assert a == b
    assert STARTING.sample(np.random.default_rng(6)) != a


def test_draws_follow_the_distributions():
    rng = np.random.default_rng(0)
    people = [PROPOSAL.sample(rng) for _ in range(4000)]
    w = np.array([p.w for p in people])
    v = np.array([p.v_peak for p in people])
    assert np.mean(w) == pytest.approx(PROPOSAL.dists["w"].a, abs=0.02)
    assert np.median(v) == pytest.approx(PROPOSAL.dists["v_peak"].a, rel=0.05)
    assert np.std(np.log(v)) == pytest.approx(PROPOSAL.dists["v_peak"].b, rel=0.05)
    tau = np.array([p.tau_h for p in people])
    assert tau.min() >= 0.08 and tau.max() <= 0.5


def test_json_round_trip_and_centres():
    d = STARTING.with_centres(w=0.4, v_peak=0.5).to_dict()
    back = Population.from_dict(json.loads(json.dumps(d)))
    assert back == STARTING.with_centres(w=0.4, v_peak=0.5)
    t = back.typical()
    assert t.w == 0.4 and t.v_peak == 0.5
    assert list(d["distributions"]) == list(ORDER)


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda d: d.update(format_version=99), "format_version"),
        (lambda d: d["distributions"].pop("w"), "lacks"),
        (lambda d: d["distributions"]["w"].update(kind="cauchy"), "kind"),
        (lambda d: d["distributions"]["w"].update(mean=1.5), "beta"),
        (lambda d: d["distributions"]["v_peak"].update(median="fast"), "numbers"),
        (lambda d: d["fixed"].update(shoe_size=44), "not a Participant field"),
    ],
)
def test_bad_population_files_are_one_line_errors(tmp_path, mutate, match):
    d = STARTING.to_dict()
    mutate(d)
    f = tmp_path / "p.json"
    f.write_text(json.dumps(d))
    with pytest.raises(ConfigError, match=match):
        Population.load(str(f))
    f.write_text("{not json")
    with pytest.raises(ConfigError, match="cannot be read"):
        Population.load(str(f))


def test_the_package_ships_the_fitted_population_and_uses_it_by_default(monkeypatch):
    monkeypatch.delenv("TELESCALE_POPULATION", raising=False)
    pop = default_population()
    assert pop.name == "fitted", population_path()
    assert pop.meta["fitted_on"] == [
        "c=0.3 0 ms",
        "c=0.2 0 ms",
        "c=0.1 0 ms",
        "c=0.3 750 ms",
        "c=0.2 750 ms",
        "c=0.1 750 ms",
    ]
    rng = np.random.default_rng(1)
    assert sample_participant(rng) == pop.sample(np.random.default_rng(1))


def test_population_override_must_exist(monkeypatch, tmp_path):
    monkeypatch.setenv("TELESCALE_POPULATION", str(tmp_path / "missing.json"))
    with pytest.raises(ConfigError, match="does not exist"):
        default_population()


def test_bad_dist_parameters():
    with pytest.raises(ConfigError):
        Dist("lognormal", -1.0, 0.3)
    with pytest.raises(ConfigError):
        Dist("beta", 0.5, 0.0)


def test_delay_behaviours_are_drawn_after_the_others_and_only_where_given():
    from telescale.population import DELAY_BEHAVIOURS, FIT_START, PROPOSAL

    # Without them a population draws exactly what it drew before they existed...
    a = STARTING.sample(np.random.default_rng(3))
    assert (a.sigma_drift, a.impatience, a.jaw_haste, a.bimanual) == (0.0, 0.0, 0.0, 0.0)
    # ... and with them the first nine draws are the same, the behaviours come after.
    b = FIT_START.sample(np.random.default_rng(3))
    assert [getattr(b, k) for k in ORDER] == [getattr(a, k) for k in ORDER]
    assert all(getattr(b, k) > 0 for k in DELAY_BEHAVIOURS)
    assert PROPOSAL.order[-4:] == DELAY_BEHAVIOURS
    back = Population.from_dict(FIT_START.to_dict())
    assert back == FIT_START and back.sample(np.random.default_rng(3)) == b


def test_the_later_fields_are_drawn_last_so_older_populations_draw_the_same_people():
    from dataclasses import replace

    from telescale.population import CREEP, FIT_START, TWIST

    assert FIT_START.order[-2:] == TWIST + CREEP
    for gone in (CREEP, TWIST + CREEP):  # without the creep; without it and the wrist drift
        without = replace(
            FIT_START, dists={n: v for n, v in FIT_START.dists.items() if n not in gone}
        )
        a = without.sample(np.random.default_rng(5))
        b = FIT_START.sample(np.random.default_rng(5))
        assert all(getattr(a, n) == 0.0 < getattr(b, n) for n in gone)
        assert replace(b, **dict.fromkeys(gone, 0.0)) == a


def test_the_default_without_its_later_fields_draws_what_an_older_population_drew():
    from dataclasses import replace

    from telescale.population import LATER_GROUPS

    pop = default_population()  # the fit with round 26 draws every later field but one
    later = [n for group in LATER_GROUPS for n in group if n in pop.dists]
    assert later == list(pop.order[-len(later) :]) and len(later) == 6
    people = [pop.sample(np.random.default_rng(seed)) for seed in range(20)]
    assert all(any(getattr(b, n) > 0 for b in people) for n in later)  # each one drawn
    for k in range(1, len(later) + 1):  # a population from before the last k of them existed
        gone = later[-k:]
        without = replace(pop, dists={n: v for n, v in pop.dists.items() if n not in gone})
        for seed, b in enumerate(people):
            a = without.sample(np.random.default_rng(seed))
            assert replace(b, **dict.fromkeys(gone, 0.0)) == a


def test_a_population_may_not_draw_a_fixed_field_or_an_unknown_one():
    with pytest.raises(ConfigError, match="both draws and fixes"):
        Population("x", STARTING.dists, {**STARTING.fixed, "w": 0.5})
    with pytest.raises(ConfigError, match="draws \\['fitts_a'\\]"):
        Population("x", {**STARTING.dists, "fitts_a": Dist("normal", 0.1, 0.01)}, {})


def test_a_share_of_people_at_zero_draws_and_round_trips():
    from dataclasses import replace

    from telescale.population import FIT_START, Dist, Population

    d = Dist("lognormal", 0.5, 0.6, zero=0.3)
    assert Dist.from_dict(d.to_dict()) == d and d.to_dict()["zero"] == 0.3
    assert "zero" not in Dist("lognormal", 0.5, 0.6).to_dict()  # older files stay as they were
    rng = np.random.default_rng(0)
    draws = np.array([d.draw(rng) for _ in range(4000)])
    assert abs(np.mean(draws == 0) - 0.3) < 0.03 and np.all(draws >= 0)
    assert np.median(draws[draws > 0]) == pytest.approx(0.5, rel=0.1)
    with pytest.raises(ConfigError, match=r"normal zero=0.2 is invalid"):
        Dist("normal", 0.0, 1.0, zero=0.2)
    with pytest.raises(ConfigError, match=r"zero=1.0 is invalid"):
        Dist("beta", 0.5, 4.0, zero=1.0)
    pop = replace(FIT_START, dists={**FIT_START.dists, "caution": d})
    back = Population.from_dict(pop.to_dict())
    assert back.dists["caution"] == d and back.with_zeros(caution=0.1).dists["caution"].zero == 0.1
