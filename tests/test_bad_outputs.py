"""Bad output paths and corrupt result folders: a one-line error and exit 2 before any simulation,
and nothing already written is touched."""

import contextlib
import io
import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import calibrate_population  # noqa: E402

import telescale.commands.render as render_trial  # noqa: E402
import telescale.commands.study as run_study  # noqa: E402
import telescale.commands.trial as run_trial  # noqa: E402
from telescale.env import TeleopEnv  # noqa: E402


def _exit(main, argv):
    """(exit code, stderr) of a script's main."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as e:
            code = e.code
    return code, err.getvalue()


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if the script builds an environment: it must refuse before simulating."""

    def refuse(*args, **kwargs):
        raise AssertionError("the script began a simulation before refusing its input")

    monkeypatch.setattr(TeleopEnv, "__init__", refuse)


def _one_line(text, *words):
    assert text.count("\n") == 1 and text.startswith("error:"), text
    for w in words:
        assert w in text, text


@pytest.fixture
def a_file(tmp_path):
    f = tmp_path / "plain.txt"
    f.write_text("keep me\n")
    return f


@pytest.mark.parametrize("flag", ["--out", "--log", "--video"])
def test_trial_output_that_is_a_folder_is_refused_before_simulating(tmp_path, flag, no_simulation):
    code, err = _exit(run_trial.main, ["--time-limit", "300", flag, str(tmp_path)])
    assert code == 2
    _one_line(err, flag, "folder")


@pytest.mark.parametrize("flag", ["--out", "--log", "--video"])
def test_trial_output_under_a_file_is_refused(a_file, flag):
    code, err = _exit(run_trial.main, [flag, str(a_file / "sub" / "r.json")])
    assert code == 2
    _one_line(err, flag, "is a file, not a folder")
    assert a_file.read_text() == "keep me\n"


def test_trial_output_in_an_unwritable_place_is_refused():
    code, err = _exit(run_trial.main, ["--out", "/proc/telescale/r.json"])
    assert code == 2
    _one_line(err, "--out", "not writable")


def test_two_outputs_on_one_file_are_refused(tmp_path):
    f = str(tmp_path / "r.out")
    code, err = _exit(run_trial.main, ["--out", f, "--log", f])
    assert code == 2
    _one_line(err, "--out", "--log", "same file")


def test_render_video_path_is_checked_before_reading_the_log(a_file):
    code, err = _exit(render_trial.main, ["missing.npz", "--video", str(a_file / "v.mp4")])
    assert code == 2
    _one_line(err, "--video")


def test_study_out_that_is_a_file_is_refused(a_file):
    code, err = _exit(run_study.main, ["--quick", "--out", str(a_file)])
    assert code == 2
    _one_line(err, "--out", "is a file")
    assert a_file.read_text() == "keep me\n"


def _tiny(out):
    """The flags of a tiny quick study in ``out``: 2 participants, one delay, 10 ms trials."""
    return [
        "--quick",
        "--participants",
        "2",
        "--delays",
        "0",
        "--time-limit",
        "0.01",
        "--out",
        str(out),
    ]


def _study_folder(tmp_path, trials: bytes | None = None, study: bytes | None = None):
    """A study folder as a first quick run would leave it (identity only), then damaged."""
    out = tmp_path / "s"
    code, err = _exit(
        run_study.main,
        _tiny(out),
    )
    assert code == 0, err
    if trials is not None:
        (out / "trials.jsonl").write_bytes(trials)
    if study is not None:
        (out / "study.json").write_bytes(study)
    return out


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def _good_lines(out):
    return (out / "trials.jsonl").read_bytes().splitlines(keepends=True)


@pytest.mark.parametrize(
    "damage, words",
    [
        (
            lambda lines: lines[:2] + [b"{not json\n"] + lines[2:],
            ["trials.jsonl line 3", "not a JSON"],
        ),
        (lambda lines: [b"[1, 2]\n"] + lines, ["trials.jsonl line 1", "without its 'key'"]),
        (lambda lines: lines + [json.dumps({"x": 1}).encode() + b"\n"], ["without its 'key'"]),
        (
            lambda lines: lines + [json.dumps({"key": "p99-d0-s0", "seed": 1}).encode() + b"\n"],
            ["not a trial of this study"],
        ),
    ],
)
def test_corrupt_trials_are_refused_and_nothing_is_overwritten(tmp_path, damage, words):
    out = _study_folder(tmp_path)
    (out / "trials.jsonl").write_bytes(b"".join(damage(_good_lines(out))))
    before = _snapshot(out)
    code, err = _exit(
        run_study.main,
        _tiny(out),
    )
    assert code == 2
    _one_line(err, *words)
    assert _snapshot(out) == before


@pytest.mark.parametrize(
    "study, words",
    [
        (b"{torn", ["study.json", "not a readable JSON"]),
        (b"[]", ["study.json", "identity"]),
        (json.dumps({"participants": 99}).encode(), ["holds another study"]),
    ],
)
def test_corrupt_or_foreign_study_json_is_refused(tmp_path, study, words):
    out = _study_folder(tmp_path)
    (out / "study.json").write_bytes(study)
    before = _snapshot(out)
    code, err = _exit(
        run_study.main,
        _tiny(out),
    )
    assert code == 2
    _one_line(err, *words)
    assert _snapshot(out) == before


def test_a_torn_last_line_is_still_resumed(tmp_path):
    out = _study_folder(tmp_path)
    lines = _good_lines(out)
    (out / "trials.jsonl").write_bytes(b"".join(lines[:-1]) + lines[-1][:10])
    code, err = _exit(
        run_study.main,
        _tiny(out),
    )
    assert code == 0, err
    assert _good_lines(out) != [] and len(_good_lines(out)) == len(lines)


def test_calibration_output_is_checked_before_the_pool_runs(tmp_path, a_file):
    code, err = _exit(
        calibrate_population.main,
        ["--pool", str(tmp_path / "pool"), "--out", str(a_file / "p.json")],
    )
    assert code == 2
    _one_line(err, "--out")
    assert not (tmp_path / "pool").exists()
    # The fit's memo folder too: a file there is refused before the pool runs.
    code, err = _exit(
        calibrate_population.main,
        ["--pool", str(tmp_path / "pool"), "--out", str(tmp_path / "p.json")]
        + ["--fit-cache", str(a_file)],
    )
    assert code == 2
    _one_line(err, "--fit-cache")
    assert not (tmp_path / "pool").exists() and a_file.read_text() == "keep me\n"


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--operator", "network"], ["--operator network needs --live"]),
        (["--port", "5000"], ["--port applies to --operator network"]),
        (["--window"], ["--window applies to --live"]),
        (["--record-master", "x.csv"], ["--record-master applies to --operator network"]),
        (["--preset", "velocity", "--scale", "0.1"], ["--preset", "drop --scale"]),
        (["--preset", "c=zero"], ["preset 'c=zero' is invalid"]),
        (["--operator", "network", "--live", "--participant-seed", "3"], ["--participant-seed"]),
    ],
)
def test_live_and_preset_flags_that_do_not_fit_are_refused(argv, words, no_simulation):
    code, err = _exit(run_trial.main, argv)
    assert code == 2
    _one_line(err, *words)


def test_rebuilding_a_finished_study_keeps_its_own_wall_time(tmp_path):
    out = _study_folder(tmp_path)
    first = (out / "report.md").read_text()
    runs = json.loads((out / "timing.json").read_text())["runs"]
    assert len(runs) == 1 and runs[0]["trials_run"] == 14
    code, err = _exit(run_study.main, _tiny(out))  # nothing left to run: a rebuild
    assert code == 0, err
    assert json.loads((out / "timing.json").read_text())["runs"] == runs
    wall = [line for line in first.splitlines() if line.startswith("Wall time")]
    assert wall and wall[0] in (out / "report.md").read_text()


def test_a_corrupt_timing_file_is_refused_before_anything_runs(tmp_path):
    out = _study_folder(tmp_path)
    (out / "timing.json").write_text("{oops")
    before = _snapshot(out)
    code, err = _exit(run_study.main, _tiny(out))
    assert code == 2
    _one_line(err, "timing.json")
    assert _snapshot(out) == before
