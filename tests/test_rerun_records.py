"""scripts/rerun_records.py: selected records rerun on the current code, the rest kept byte for byte."""

import json

import pytest
from _scripts import assert_one_line_error, run_script

from telescale.population import default_population
from telescale.study.protocol import TrialSpec, run_spec
from telescale.trial import SIMD_TIERS, host

LIMIT = "0.5"  # seconds of trial: enough for a real record, fast enough for the default suite


def _rerun(src, where: str, out, *args: str):
    """rerun_records.py on ``src`` at the tests' short trial limit, with one worker."""
    return run_script(
        "rerun_records.py", str(src), "--where", where, "--out", str(out),
        "--time-limit", LIMIT, "--workers", "1", *args,
    )  # fmt: skip


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    """Two real records (0.5 s trials), the second with its error tampered (7 instead of 0)."""
    params = default_population().typical().to_dict()
    specs = [
        TrialSpec(0, 0.0, 0, "c=0.3", "baseline_pre", 11, params),
        TrialSpec(1, 750.0, 1, "c=0.1", "c=0.1", 12, params),
    ]
    recs = [run_spec(s, float(LIMIT)) for s in specs]
    recs[1]["weighted_error"] = 7
    path = tmp_path_factory.mktemp("rerun") / "records.jsonl"
    path.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in recs))
    return path


def test_a_rerun_replaces_only_the_selected_records_and_says_what_changed(records, tmp_path):
    out = tmp_path / "new.jsonl"
    r = _rerun(records, "key:p01-d750-s1", out)
    assert r.returncode == 0, r.stderr
    before, after = records.read_bytes().splitlines(), out.read_bytes().splitlines()
    assert after[0] == before[0]  # not selected: the same bytes
    assert json.loads(after[1])["weighted_error"] == 0  # what the trial really scores
    assert "1 records rerun (key:p01-d750-s1), 0 the same bit for bit, 1 changed" in r.stdout
    assert "weighted error -7 in all" in r.stdout and "| 7 -> 0 |" in r.stdout
    assert r.stdout.rstrip().endswith("| weighted_error |")  # the one field that differs
    assert not (tmp_path / "new.jsonl.reruns").exists()
    assert "made elsewhere" not in r.stdout  # both records were made on this machine
    # Rerun everything in place: the corrected file reproduces bit for bit.
    r = _rerun(out, "all", out)
    assert r.returncode == 0, r.stderr
    assert "2 records rerun (all), 2 the same bit for bit, 0 changed" in r.stdout
    assert out.read_bytes() == b"".join(line + b"\n" for line in after)  # nothing rewritten


@pytest.mark.parametrize(
    "args, needle",
    [
        (("--where", "kind:strech"), "--where term 'kind:strech' is invalid"),
        (("--where", "status:gave_up"), "--where term 'status:gave_up' is invalid"),
        (("--where", "key:"), "--where term 'key:' is invalid"),
        (
            ("--where", "all", "--set", "home_by_view=2"),
            "--set: home_by_view=2.0 is invalid: expected in [0, 1]",
        ),
        (
            ("--where", "all", "--set", "homing=1"),
            "--set 'homing=1' is invalid: expected FIELD=VALUE",
        ),
        (
            ("--where", "all", "--set", "caution=x"),
            "--set 'caution=x' is invalid: 'x' is not a number",
        ),
    ],
)
def test_bad_selections_and_settings_are_one_line_errors_and_write_nothing(
    records, tmp_path, args, needle
):
    out = tmp_path / "new.jsonl"
    r = run_script("rerun_records.py", str(records), *args, "--out", str(out))
    assert_one_line_error(r, needle)
    assert not out.exists()


def test_a_missing_records_file_is_a_one_line_error(tmp_path):
    r = run_script(
        "rerun_records.py", str(tmp_path / "none.jsonl"), "--where", "all",
        "--out", str(tmp_path / "x.jsonl"),
    )  # fmt: skip
    assert_one_line_error(r, "RECORDS.jsonl=")


def test_set_reruns_the_same_people_with_a_parameter_changed(records, tmp_path):
    out = tmp_path / "probe.jsonl"
    r = _rerun(records, "key:p00-d0-s0", out, "--set", "home_by_view=1", "--set", "caution=2")
    assert r.returncode == 0, r.stderr
    probe = json.loads(out.read_bytes().splitlines()[0])
    assert probe["participant_params"]["home_by_view"] == 1.0
    assert probe["participant_params"]["caution"] == 2.0
    assert probe["seed"] == 11 and probe["key"] == "p00-d0-s0"  # the same person, seed and cell
    assert "With home_by_view = 1, caution = 2" in r.stdout
    assert "| c=0.3 0 ms | 1 |" in r.stdout


def test_records_made_on_another_machine_are_named_and_kept_when_only_the_host_differs(
    records, tmp_path
):
    lines = records.read_bytes().splitlines()
    first = json.loads(lines[0])
    assert first["host"] == host()  # each record says where it was made
    elsewhere = {**first, "host": {**first["host"], "cpu": "Other CPU", "simd": "sse4_2"}}
    unnamed = {k: v for k, v in json.loads(lines[1]).items() if k != "host"}
    unnamed["weighted_error"] = 0  # undo the fixture's tampering: only the host is missing
    src = tmp_path / "old.jsonl"
    src.write_bytes(
        b"".join(json.dumps(r, sort_keys=True).encode() + b"\n" for r in (elsewhere, unnamed))
    )
    out = tmp_path / "new.jsonl"
    r = _rerun(src, "all", out)
    assert r.returncode == 0, r.stderr
    assert "2 records rerun (all), 2 the same bit for bit, 0 changed" in r.stdout
    assert out.read_bytes() == src.read_bytes()  # a different host alone rewrites no line
    assert (
        "2 of the 2 records were made elsewhere (1 on a machine they do not name; "
        "1 on Other CPU (sse4_2))" in r.stdout
    )
    here = host()
    assert f"this machine is {here['cpu']} ({here['simd']})" in r.stdout


def test_host_names_the_processor_its_vector_width_and_the_builds():
    import mujoco
    import numpy as np

    h = host()
    assert set(h) == {"cpu", "simd", "mujoco", "numpy"} and h["cpu"]
    assert h["simd"] in (*SIMD_TIERS, "")
    assert (h["mujoco"], h["numpy"]) == (mujoco.__version__, np.__version__)
    h["cpu"] = "changed"
    assert host()["cpu"] != "changed"  # each call a fresh dict: a caller cannot edit the cache
