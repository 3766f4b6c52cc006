"""scripts/reference_trials.py --compare: a refactor's check says identical only when the results are."""

import json

from _scripts import assert_one_line_error, run_script

HERE = {"cpu": "AMD EPYC", "simd": "avx2", "mujoco": "4.1.0", "numpy": "2.4.6"}


def _set(folder, trials: dict) -> str:
    folder.mkdir()
    for name, record in trials.items():
        (folder / f"{name}.json").write_text(json.dumps(record, sort_keys=True) + "\n")
    return str(folder)


def _cli(error: float, wall: float, env: dict) -> dict:
    """A record shaped as run_trial.py --out writes it."""
    return {"weighted_error": error, "status": "completed", "wall_seconds": wall,
            "environment": {"telescale": "0.1", **env}}  # fmt: skip


def _protocol(error: float, wall: float, machine: dict) -> dict:
    """A record shaped as the protocol writes it."""
    return {"key": "p00-d0-s0", "weighted_error": error, "wall_seconds": wall, "host": machine}


def _before(tmp_path) -> str:
    """The set both comparisons start from: one record of each shape, made here."""
    return _set(tmp_path / "a", {"cli": _cli(3.0, 10.0, HERE), "proto": _protocol(1.0, 5.0, HERE)})


def test_wall_time_and_machine_are_not_results_but_a_changed_error_is(tmp_path):
    before = _before(tmp_path)
    after = _set(tmp_path / "b", {"cli": _cli(3.0, 99.0, HERE), "proto": _protocol(1.0, 7.0, HERE)})
    r = run_script("reference_trials.py", "--compare", before, after)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "2 of 2 identical" in r.stdout and "different machines" not in r.stdout

    changed = _set(
        tmp_path / "c", {"cli": _cli(3.5, 10.0, HERE), "proto": _protocol(1.0, 5.0, HERE)}
    )
    r = run_script("reference_trials.py", "--compare", before, changed)
    assert (
        r.returncode == 1
        and "cli.json: DIFFERENT" in r.stdout
        and "proto.json: identical" in r.stdout
    )


def test_sets_from_two_machines_are_compared_and_the_report_says_so(tmp_path):
    other = {**HERE, "cpu": "Intel Xeon", "simd": "avx512f"}
    before = _before(tmp_path)
    after = _set(
        tmp_path / "b", {"cli": _cli(3.0, 10.0, other), "proto": _protocol(2.0, 5.0, other)}
    )
    r = run_script("reference_trials.py", "--compare", before, after)
    assert (
        r.returncode == 1
        and "cli.json: identical" in r.stdout
        and "proto.json: DIFFERENT" in r.stdout
    )
    assert "different machines" in r.stdout and "Intel Xeon (avx512f)" in r.stdout, r.stdout


def test_a_field_only_one_side_has_is_listed_not_counted(tmp_path):
    before = _set(tmp_path / "a", {"cli": _cli(3.0, 10.0, HERE)})
    after = _set(tmp_path / "b", {"cli": {**_cli(3.0, 10.0, HERE), "format_version": 2}})
    r = run_script("reference_trials.py", "--compare", before, after)
    assert r.returncode == 0 and "fields on one side only: format_version" in r.stdout, r.stdout


def test_an_empty_before_folder_is_a_one_line_error(tmp_path):
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    r = run_script("reference_trials.py", "--compare", str(tmp_path / "a"), str(tmp_path / "b"))
    assert_one_line_error(r, "holds no reference trial")
