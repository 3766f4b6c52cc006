"""The in-silico study: protocol, statistics, resumable execution, outputs."""

import json
import os

import numpy as np
import pytest

from telescale.errors import ConfigError
from telescale.study import (
    SCENARIOS,
    StudyConfig,
    best_counts,
    load_trials,
    markdown_table,
    paired_table,
    protocol,
    results_csv,
    run_study,
    write_outputs,
)


def test_protocol_follows_the_paper():
    cfg = StudyConfig(participants=4, delays_ms=(0.0, 750.0), seed=1)
    specs = protocol(cfg)
    assert len(specs) == 4 * 2 * 7
    orders = set()
    for p in range(4):
        for d in (0.0, 750.0):
            block = [s for s in specs if s.participant == p and s.delay_ms == d]
            assert [s.step for s in block] == list(range(7))
            assert block[0].label == "baseline_pre" and block[-1].label == "baseline_post"
            assert block[0].scenario == block[-1].scenario == "c=0.2"
            middle = tuple(s.scenario for s in block[1:6])
            assert sorted(middle) == sorted(SCENARIOS)
            orders.add(middle)
            # one participant, one parameter set across conditions (feel error aside)
            base = {k: v for k, v in block[0].params.items() if k != "feel_error"}
            assert all(
                {k: v for k, v in s.params.items() if k != "feel_error"} == base for s in block
            )
    assert len(orders) > 1  # orders are drawn per participant and delay
    assert [s.key for s in protocol(cfg)] == [s.key for s in specs]  # deterministic
    assert [s.seed for s in protocol(cfg)] == [s.seed for s in specs]


def test_practice_shrinks_the_feel_error():
    specs = protocol(StudyConfig(participants=3, delays_ms=(0.0,), seed=2, feel_sigma=0.3))
    for p in range(3):
        block = [s for s in specs if s.participant == p]
        pre, post = block[0].params["feel_error"], block[-1].params["feel_error"]
        assert abs(post) < abs(pre) or pre == post == 0.0


def _records():
    rng = np.random.default_rng(0)
    recs = []
    for p in range(6):
        for i, s in enumerate(SCENARIOS):
            recs.append(
                {
                    "key": f"p{p}-{i}",
                    "participant": p,
                    "delay_ms": 750.0,
                    "step": i + 1,
                    "scenario": s,
                    "label": s,
                    "seed": 0,
                    "status": "completed",
                    "completed": True,
                    "time_s": 100.0 + 10 * i + rng.normal(),
                    "weighted_error": float(20 - 3 * i + p % 2),
                    "counts": {"touch_peg": 1},
                }
            )
    return recs


def test_paired_statistics_match_scipy():
    from scipy import stats

    recs = _records()
    t = paired_table(recs, 750.0)
    a = [r["time_s"] for r in recs if r["scenario"] == "c=0.1"]
    b = [r["time_s"] for r in recs if r["scenario"] == "c=0.3"]
    assert t["c=0.1"]["time"][0] == pytest.approx(np.mean(a))
    assert t["c=0.1"]["time"][1] == pytest.approx(np.std(a, ddof=1))
    assert t["c=0.1"]["p_time_vs_c=0.3"] == pytest.approx(stats.ttest_rel(a, b).pvalue)
    assert t["c=0.3"]["p_time_vs_c=0.3"] is None
    counts = best_counts(recs, 750.0)
    assert counts["velocity"][0] == 6 and counts["positional"][1] == 6  # lowest errors


def test_bad_study_config():
    with pytest.raises(ConfigError, match="participants"):
        StudyConfig(participants=1)
    with pytest.raises(ConfigError, match="delays_ms"):
        StudyConfig(delays_ms=(-1.0,))


def _strip(recs):
    return sorted(
        json.dumps({k: v for k, v in r.items() if k != "wall_seconds"}, sort_keys=True)
        for r in recs
    )


def test_tiny_study_resumes_after_a_torn_line_without_duplicates(tmp_path):
    cfg = StudyConfig(participants=2, delays_ms=(0.0,), seed=3, time_limit=1.0)
    out = tmp_path / "s"
    first = run_study(cfg, str(out), workers=1)
    assert len(first) == 14
    path = out / "trials.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    # lose the last three trials and leave half of a fourth line behind, as a SIGKILL would
    path.write_text("".join(lines[:10]) + lines[10][: len(lines[10]) // 2])
    assert len(load_trials(str(path))) == 10 and path.read_text().endswith("\n")
    path.write_text("".join(lines[:10]) + lines[10][: len(lines[10]) // 2])
    again = run_study(cfg, str(out), workers=1)
    assert _strip(again) == _strip(first)
    assert len(path.read_text().splitlines()) == 14
    assert results_csv(again) == results_csv(first)
    written = write_outputs(again, cfg, str(out))
    for name in (
        "results.csv",
        "table_0ms.md",
        "report.md",
        "figures/fig4_scale_map.png",
        "figures/fig5_best_counts.png",
        "figures/fig6_boxplots.png",
    ):
        assert str(out / name) in written and os.path.getsize(out / name) > 0


def test_a_different_study_in_the_same_folder_is_refused(tmp_path):
    run_study(
        StudyConfig(participants=2, delays_ms=(0.0,), seed=3, time_limit=0.5),
        str(tmp_path),
        workers=1,
    )
    with pytest.raises(ConfigError, match="another study"):
        run_study(
            StudyConfig(participants=2, delays_ms=(0.0,), seed=4, time_limit=0.5),
            str(tmp_path),
            workers=1,
        )


def test_dask_cluster_gives_the_same_trials_as_local_processes(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    cfg = StudyConfig(participants=2, delays_ms=(750.0,), seed=5, time_limit=1.0)
    local = run_study(cfg, str(tmp_path / "local"), workers=2)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        remote = run_study(cfg, str(tmp_path / "dask"), scheduler=cluster.scheduler_address)
    assert _strip(local) == _strip(remote)


def test_velocity_readings_are_extra_trials_that_leave_the_protocol_alone():
    base = protocol(StudyConfig(participants=3, delays_ms=(0.0, 750.0), seed=2))
    more = protocol(
        StudyConfig(participants=3, delays_ms=(0.0, 750.0), seed=2, velocity_readings=("cap=0.3",))
    )
    proto = [s for s in more if s.label != "reading"]
    assert [(s.key, s.scenario, s.seed, s.params) for s in proto] == [
        (s.key, s.scenario, s.seed, s.params) for s in base
    ]
    extra = [s for s in more if s.label == "reading"]
    assert len(extra) == 6 and {s.scenario for s in extra} == {"velocity cap=0.3"}
    assert len({s.key for s in more}) == len(more)
    with pytest.raises(ConfigError, match="velocity reading"):
        StudyConfig(velocity_readings=("cap=zero",))


def test_a_study_refuses_to_resume_with_another_population(tmp_path, monkeypatch):
    from telescale.population import STARTING

    cfg = StudyConfig(participants=2, delays_ms=(0.0,), seed=3, time_limit=0.3)
    a = tmp_path / "a.json"
    a.write_text(json.dumps(STARTING.to_dict()))
    monkeypatch.setenv("TELESCALE_POPULATION", str(a))
    run_study(cfg, str(tmp_path / "s"), workers=1)
    b = tmp_path / "b.json"
    b.write_text(json.dumps(STARTING.with_centres(w=0.4).to_dict()))
    monkeypatch.setenv("TELESCALE_POPULATION", str(b))
    with pytest.raises(ConfigError, match="population"):
        run_study(cfg, str(tmp_path / "s"), workers=1)


@pytest.mark.slow  # 15 s or more on 2 cores: CI runs it with -m slow
def test_killed_study_resumes_to_the_same_results(tmp_path):
    """SIGKILL the whole study (workers too) at random moments, rerun it until it finishes: the
    results.csv must equal an uninterrupted run's, with no duplicate or torn line."""
    import signal
    import subprocess
    import sys

    script = os.path.join(os.path.dirname(__file__), "..", "scripts", "run_study.py")
    args = ["--participants", "2", "--delays", "0", "--seed", "7", "--time-limit", "3.0"]

    def run(out, kill_after=None):
        p = subprocess.Popen(
            [sys.executable, script, *args, "--out", str(out), "--workers", "2"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )
        if kill_after is None:
            _, err = p.communicate(timeout=300)
            assert p.returncode == 0, err.decode()[-2000:]
            return True
        try:
            p.wait(timeout=kill_after)
            return p.returncode == 0
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            return False

    import time

    clean = tmp_path / "clean"
    t0 = time.perf_counter()
    run(clean)
    wall = time.perf_counter() - t0
    killed = tmp_path / "killed"
    rng = np.random.default_rng(0)
    kills = 0
    for _ in range(12):
        # Kill within the first 20-45 % of a whole run's time (start-up included), so that one run
        # never gets through more than about a third of the trials: at least 3 kills, whatever
        # the machine's speed.
        if run(killed, kill_after=float(rng.uniform(0.2, 0.45)) * wall):
            break
        kills += 1
        lines = (
            (killed / "trials.jsonl").read_bytes().split(b"\n")
            if (killed / "trials.jsonl").exists()
            else []
        )
        keys = [json.loads(x)["key"] for x in lines[:-1] if x]
        assert len(keys) == len(set(keys))  # never a duplicate
    else:
        run(killed)
    if not (killed / "results.csv").exists():
        run(killed)
    assert kills >= 3
    assert (killed / "results.csv").read_text() == (clean / "results.csv").read_text()
    recs = load_trials(str(killed / "trials.jsonl"))
    assert len(recs) == 14 and len({r["key"] for r in recs}) == 14


def test_diverged_trials_are_excluded_visibly():
    from telescale.study import report

    recs = _records()
    bad = next(r for r in recs if r["scenario"] == "velocity" and r["participant"] == 0)
    bad.update(status="diverged", weighted_error=-1, reason="bad acceleration (MuJoCo warning)")
    t = paired_table(recs, 750.0)
    others = [r for r in recs if r["scenario"] == "velocity" and r["status"] == "completed"]
    assert t["velocity"]["n"] == len(others)
    assert t["velocity"]["error"][0] == pytest.approx(
        np.mean([r["weighted_error"] for r in others])
    )
    text = report(recs, StudyConfig(participants=6, delays_ms=(750.0,)))
    assert "1 diverged and are excluded from every statistic" in text
    assert f"- {bad['key']} (velocity): bad acceleration (MuJoCo warning)" in text


def test_the_report_rates_only_the_trials_its_wall_time_covers():
    # A sitting stopped before it recorded its time, or trials put into the folder from another
    # study of the same specs, leave records the wall time did not simulate: the rate is of the
    # timed trials, and no workers-busy share is made up from the others' worker time.
    from telescale.study import report

    recs = [dict(r, wall_seconds=30.0) for r in _records()]  # 30 trials, 15 worker-min
    cfg = StudyConfig(participants=6, delays_ms=(750.0,))
    whole = report(recs, cfg, wall_s=600.0, timed_trials=len(recs))
    assert "Wall time 10.0 min (3.0 trials/min)." in whole
    assert "that is 1.50 workers busy" in whole
    assert whole == report(recs, cfg, wall_s=600.0)  # all timed is the default
    part = report(recs, cfg, wall_s=120.0, timed_trials=12)
    assert (
        "Wall time 2.0 min for the 12 trials the timed runs simulated (6.0 trials/min); the other 18"
        in part
    )
    assert "workers busy on" not in part
    assert "18 of the trials were not simulated in the timed runs" in part


def test_the_table_has_a_p_column_only_for_the_references_the_study_ran():
    # A comparison or sweep without c = 0.3 had a "p err vs 0.3" column of n/a in every row.
    from telescale.study import report

    recs = _records()
    cfg = StudyConfig(participants=6, delays_ms=(750.0,))
    both = report(recs, cfg)
    assert "p err vs 0.3 (sim / paper) | p err vs 0.2 (sim / paper) |" in both
    without = report([r for r in recs if r["scenario"] != "c=0.3"], cfg)
    assert "p err vs 0.3" not in without
    row = next(line for line in without.splitlines() if line.startswith("| velocity |"))
    assert row.endswith(" / 0.00114 |")  # the paper's p against c = 0.2, not against c = 0.3
    assert row.count("|") == 9  # 8 cells: the 7 columns and the one p column
    # and Table 2's layout likewise: p against c = 0.2 for error and for time, none against c = 0.3
    table = markdown_table([r for r in recs if r["scenario"] != "c=0.3"], 750.0)
    assert "p vs c = 0.3" not in table and table.count("p vs c = 0.2") == 2
    assert "p vs c = 0.3 | p vs c = 0.2 |" in markdown_table(recs, 750.0)


def test_report_and_csv_do_not_depend_on_the_order_trials_finished_in():
    # Trials finish in whatever order the workers take; the outputs are rebuilt from the records.
    from telescale.study import report

    path = os.path.join(os.path.dirname(__file__), "..", "results", "study_27", "trials.jsonl")
    records = load_trials(path)
    cfg = StudyConfig(
        participants=17,
        delays_ms=(0.0, 750.0),
        seed=0,
        velocity_readings=("si", "cap=0.3"),
    )
    shuffled = [records[i] for i in np.random.default_rng(3).permutation(len(records))]
    assert report(shuffled, cfg) == report(records, cfg)
    assert results_csv(shuffled) == results_csv(records)
    assert "incomplete at" in report(records, cfg)  # the list whose order this guards is there


def _cell(delay, errors):
    """Records of one delay: per scenario, one participant per error value given."""
    recs = []
    for s, errs in errors.items():
        for p, e in enumerate(errs):
            recs.append(
                {
                    "key": f"p{p:02d}-d{delay:g}-{s}",
                    "participant": p,
                    "delay_ms": delay,
                    "step": 1 + SCENARIOS.index(s),
                    "scenario": s,
                    "label": s,
                    "seed": 0,
                    "status": "completed",
                    "completed": True,
                    "time_s": 100.0 + p,
                    "weighted_error": float(e),
                    "counts": {},
                }
            )
    return recs


def _verdict(found, start):
    (hit,) = [(ok, ev) for text, ok, ev in found if text.startswith(start)]
    return hit


def test_a_finding_is_reproduced_only_in_the_papers_direction_and_a_null_only_by_p_over_005():
    from telescale.study import findings

    rng = np.random.default_rng(0)
    base = rng.normal(10, 1, 12)
    errors = {s: base + rng.normal(0, 0.01, 12) for s in SCENARIOS}
    # 750 ms: the paper has c = 0.1 with less error than c = 0.3 (p = 0.015). Here it has more,
    # significantly: the wrong direction is not a reproduction.
    errors["c=0.1"] = errors["c=0.3"] + 3 + rng.normal(0, 0.1, 12)
    found = findings(_cell(750.0, errors))
    ok, ev = _verdict(found, "750 ms (calibrated): c=0.1 has less error than c=0.3")
    assert ok is False and "p = <0.0001" in ev
    # The same difference in the paper's direction is one.
    errors["c=0.1"] = errors["c=0.3"] - 3 + rng.normal(0, 0.1, 12)
    ok, _ = _verdict(
        findings(_cell(750.0, errors)), "750 ms (calibrated): c=0.1 has less error than c=0.3"
    )
    assert ok is True
    # A null result of the paper (c = 0.2 vs c = 0.3 at 750 ms, p = 0.305) is reproduced by a
    # p >= 0.05, and not by a significant difference.
    ok, _ = _verdict(
        findings(_cell(750.0, errors)),
        "750 ms (calibrated): no significant difference in error between c=0.2",
    )
    assert ok is True
    errors["c=0.2"] = errors["c=0.3"] - 2 + rng.normal(0, 0.1, 12)
    ok, _ = _verdict(
        findings(_cell(750.0, errors)),
        "750 ms (calibrated): no significant difference in error between c=0.2",
    )
    assert ok is False
    assert all("(prediction)" in t for t, _, _ in found if "positional" in t or "velocity" in t)


def test_the_learning_check_leaves_diverged_trials_out():
    from telescale.study import learning_check

    recs = []
    for p in range(6):
        for label, err in (("baseline_pre", 5.0 + p), ("baseline_post", 4.0 + p + 0.1 * (p % 2))):
            recs.append(
                {
                    "participant": p,
                    "delay_ms": 0.0,
                    "label": label,
                    "status": "completed",
                    "weighted_error": err,
                    "time_s": 50.0 + p,
                }
            )
    clean = learning_check(recs, 0.0)
    recs[1] = {**recs[1], "status": "diverged", "weighted_error": -1}  # p0's last baseline
    dropped = learning_check(recs, 0.0)
    assert clean["n"] == 6 and dropped["n"] == 5
    assert dropped["p_error"] == pytest.approx(learning_check(recs[2:], 0.0)["p_error"])


def test_a_study_of_other_scenarios_keeps_the_baselines_and_its_own_order():
    cfg = StudyConfig(participants=3, delays_ms=(0.0, 500.0, 1000.0), scenarios=SWEEP)
    specs = protocol(cfg)
    assert len(specs) == 3 * 3 * (2 + len(SWEEP))
    for p in range(3):
        for d in (0.0, 500.0, 1000.0):
            block = [s for s in specs if s.participant == p and s.delay_ms == d]
            assert [s.label for s in (block[0], block[-1])] == ["baseline_pre", "baseline_post"]
            assert sorted(s.scenario for s in block[1:-1]) == sorted(SWEEP)
    # The paper's default is unchanged by the field: same keys and seeds as without it.
    paper = StudyConfig(participants=3)
    assert [s.seed for s in protocol(paper)] == [
        s.seed for s in protocol(StudyConfig(participants=3, scenarios=SCENARIOS))
    ]


SWEEP = ("positional-arms", "velocity-positional", "c=0.15")


def test_bad_scenarios_are_refused():
    for bad in ((), ("c=0.2", "c=0.2"), ("nope",)):
        with pytest.raises(ConfigError, match="scenario"):
            StudyConfig(scenarios=bad)
    with pytest.raises(ConfigError, match="delays_ms"):
        StudyConfig(delays_ms=(750.0, 750.0))


def test_the_paper_scenarios_leave_a_study_folders_identity_as_before(tmp_path, monkeypatch):
    from telescale.study import study_folder

    committed = os.path.join(os.path.dirname(__file__), "..", "results", "study_27", "study.json")
    with open(committed) as f:
        saved = json.load(f)
    # The committed study's population, and no extra readings (its per-sample reading is today's
    # velocity): the options added since (scenarios, equal_practice) leave the identity as it was.
    pop = tmp_path / "population.json"
    pop.write_text(json.dumps(saved["population"]))
    monkeypatch.setenv("TELESCALE_POPULATION", str(pop))
    cfg = StudyConfig(participants=17, delays_ms=(0.0, 750.0))
    assert study_folder(cfg, str(tmp_path)).identity == {**saved, "velocity_readings": []}
    other = study_folder(StudyConfig(participants=2, scenarios=SWEEP), str(tmp_path)).identity
    assert other["scenarios"] == list(SWEEP)


def test_the_sweep_gives_means_and_t_intervals_per_scenario_and_delay(tmp_path):
    from scipy import stats

    from telescale.study import delay_sweep_figure, sweep

    errors = {0.0: [1, 2, 3, 6], 500.0: [4, 4, 5, 9], 1000.0: [7, 9, 12, 12]}
    recs = []
    for d, errs in errors.items():
        recs += _cell(d, {"c=0.2": errs, "velocity": [e + 1 for e in errs]})
    out = sweep(recs)
    assert list(out) == ["c=0.2", "velocity"]
    c = out["c=0.2"]
    assert list(c["delay"]) == [0.0, 500.0, 1000.0] and list(c["n"]) == [4, 4, 4]
    v = np.array(errors[500.0], float)
    half = stats.t.ppf(0.975, 3) * v.std(ddof=1) / 2
    assert c["mean"][1] == pytest.approx(5.5)
    assert (c["lo"][1], c["hi"][1]) == pytest.approx((5.5 - half, 5.5 + half))
    assert out["velocity"]["mean"] == pytest.approx(c["mean"] + 1)
    path = delay_sweep_figure(recs, str(tmp_path / "sweep.png"))
    assert os.path.getsize(path) > 10_000


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--scenarios", "nope"], "'nope' is not a scenario"),
        (["--scenarios", "c=0.2,c=0.2"], "names a scenario twice"),
        (["--delays", "750,750"], "delays_ms"),
        (["--jitter", "2000"], "--jitter 2000 is invalid: expected 0 to 1000 ms"),
        (["--loss", "0.7"], "--loss 0.7 is invalid: expected 0 to 0.5"),
        (["--burst", "0.2"], "--burst 0.2 needs --loss P > 0"),
    ],
)
def test_bad_study_flags_get_a_one_line_error(tmp_path, flags, message):
    from _scripts import assert_one_line_error, run_script

    assert_one_line_error(run_script("run_study.py", "--out", str(tmp_path / "s"), *flags), message)
    assert not os.path.exists(tmp_path / "s")


def test_equal_practice_gives_every_mode_the_constant_scales_practice():
    from telescale.study import StudyConfig, protocol

    base = StudyConfig(participants=2, delays_ms=(750.0,))
    even = StudyConfig(participants=2, delays_ms=(750.0,), equal_practice=True)

    def feel(config):
        return {(s.key, s.scenario): s.params["feel_error"] for s in protocol(config)}

    a, b = feel(base), feel(even)
    assert a.keys() == b.keys()
    for (key, scenario), fa in a.items():
        if scenario.startswith("c="):
            assert b[(key, scenario)] == fa  # the constant scale's practice is unchanged
        else:  # the others start with it too: less feel error left
            assert abs(b[(key, scenario)]) < abs(fa) or fa == 0.0


def test_the_reports_population_section_says_what_the_fit_was_made_on(tmp_path, monkeypatch):
    from telescale.population import default_population
    from telescale.study.report import _population_lines

    pop = default_population().to_dict()  # the committed fit: reweighted simulated people
    path = tmp_path / "pop.json"
    path.write_text(json.dumps(pop))
    monkeypatch.setenv("TELESCALE_POPULATION", str(path))
    monkeypatch.chdir(tmp_path)
    line = _population_lines()[2]
    n, eff = pop["meta"]["pool_participants"], pop["meta"]["effective_participants"]
    assert f"{n} simulated people, {eff:g} effective" in line and "?" not in line
    assert "(`pop.json`," in line  # the file the study was given, not the packaged one
    monkeypatch.delenv("TELESCALE_POPULATION")
    assert "(`telescale/data/population.json`," in _population_lines()[2]
    monkeypatch.setenv("TELESCALE_POPULATION", str(path))
    surrogate = {"method": "surrogate", "pool_participants": 30, "pool_trials": 180}
    path.write_text(json.dumps({**pop, "meta": surrogate}))
    assert "pool of 30 participants, 180 trials" in _population_lines()[2]


def test_a_study_over_a_network_pairs_with_the_ideal_one_and_reports_what_the_network_did(
    tmp_path,
):
    from telescale.channel import ChannelModel
    from telescale.study import report

    net = ChannelModel(jitter_s=0.005, loss=0.1, burst_s=0.05)
    ideal = StudyConfig(
        participants=2, delays_ms=(250.0,), seed=4, time_limit=1.0, scenarios=("c=0.2",)
    )
    rough = StudyConfig(
        participants=2,
        delays_ms=(250.0,),
        seed=4,
        time_limit=1.0,
        scenarios=("c=0.2",),
        channel=net,
    )
    # the same people and seeds over any network: the two studies pair trial by trial
    assert protocol(rough) == protocol(ideal)
    assert [s.params for s in protocol(rough)] == [s.params for s in protocol(ideal)]
    recs = run_study(rough, str(tmp_path / "rough"), workers=1)
    assert len(recs) == 6
    for r in recs:
        cmd = r["link"]["commands"]
        assert cmd["sent"] >= 900 and 0 < cmd["lost"] < cmd["sent"]  # 1 s of 1 kHz commands
        assert cmd["stale"] > 0  # 5 ms jitter on 1 ms packets reorders them
    ident = json.loads((tmp_path / "rough" / "study.json").read_text())
    assert ident["channel"]["loss"] == 0.1 and ident["channel"]["burst_s"] == 0.05
    text = report(recs, rough)
    assert (
        "one-way delay jitter of SD 5 ms, independent per packet; 0.1 of packets lost in bursts"
        in text
    )
    row = next(line for line in text.splitlines() if line.startswith("| 250 | c=0.2 | 6 |"))
    assert row.split(" | ")[4] == str(sum(r["link"]["commands"]["lost"] for r in recs))
    # an ideal study's folder keeps the identity it always had, and refuses the rough study
    plain = run_study(ideal, str(tmp_path / "ideal"), workers=1)
    assert "channel" not in json.loads((tmp_path / "ideal" / "study.json").read_text())
    assert all("link" not in r for r in plain) and "## Network" not in report(plain, ideal)
    with pytest.raises(ConfigError):
        run_study(rough, str(tmp_path / "ideal"), workers=1)
