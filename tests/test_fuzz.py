"""Fuzzing bad input: any flags or master CSV give a valid run or a one-line error, never a traceback."""

import contextlib
import io

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import telescale.commands.trial as run_trial  # noqa: E402
from telescale.errors import ConfigError
from telescale.operator import load_master_csv

FLAGS = [
    "--mode",
    "--scale",
    "--v1",
    "--v2",
    "--k",
    "--min-scale",
    "--max-scale",
    "--delay",
    "--rate",
    "--seed",
    "--participant-seed",
    "--operator",
    "--master",
    "--direction",
    "--time-limit",
    "--max-tip-speed",
    "--max-jaw-speed",
]
VALUES = st.one_of(
    st.sampled_from(
        [
            "constant",
            "positional",
            "velocity",
            "replay",
            "synthetic",
            "left-to-right",
            "up",
            "0",
            "-1",
            "1e9",
            "nan",
            "inf",
            "0.2",
            "750",
            "abc",
            "",
            "/nonexistent.csv",
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10, 10**6).map(str),
    st.text(max_size=8),
)
TOKENS = st.lists(st.one_of(st.sampled_from(FLAGS), VALUES), max_size=8)


def check_flags(argv):
    """Parse and validate like run_trial.py does, without running: a config, or exit 2 with one line."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            args = run_trial.build_parser().parse_args(argv)
            try:
                from telescale.tools.cli import trial_config_from_args

                return trial_config_from_args(args), ""
            except ConfigError as e:
                from telescale.tools.cli import fail

                fail(str(e))
        except SystemExit as e:
            return e.code, err.getvalue()


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(TOKENS)
def test_any_flags_give_a_config_or_a_one_line_error(argv):
    out, text = check_flags(argv)
    if not isinstance(out, int):  # a valid config must also be one that ends
        assert out.time_limit <= 3600 and out.delay_s <= 10
    if isinstance(out, int):
        assert out in (0, 2)
        if out == 2:
            assert text.count("\n") == 1 and text.startswith("error:"), text


CSV_TEXT = st.one_of(
    st.text(max_size=200),
    st.lists(
        st.lists(
            st.one_of(
                st.sampled_from(["left", "right", "0", "1", "0.5", "-1", "nan", "1e308", "x", ""]),
                st.floats().map(repr),
            ),
            min_size=1,
            max_size=11,
        ).map(",".join),
        max_size=6,
    ).map(lambda rows: "\n".join(["t,arm,x,y,z,jaw,qw,qx,qy,qz,clutch", *rows])),
)


@settings(
    max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(CSV_TEXT)
def test_any_master_csv_parses_or_is_a_config_error(tmp_path, text):
    f = tmp_path / "m.csv"
    f.write_text(text)
    try:
        tracks = load_master_csv(f)
    except ConfigError as e:
        assert "\n" not in str(e)
        return
    assert tracks and all(len(tr["t"]) == len(tr["pos"]) for tr in tracks.values())


def test_binary_master_file_is_a_config_error(tmp_path):
    f = tmp_path / "m.csv"
    f.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ConfigError, match="cannot be read"):
        load_master_csv(f)


import telescale.commands.study as run_study  # noqa: E402

STUDY_FLAGS = [
    "--participants",
    "--delays",
    "--seed",
    "--time-limit",
    "--velocity-readings",
    "--workers",
    "--quick",
]
STUDY_VALUES = st.one_of(
    VALUES,
    st.sampled_from(
        ["0,750", "750", "0,,750", "-5,0", "cap=0.3", "si", "per-sample", "cap=0", "cap=x"]
    ),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(st.sampled_from(STUDY_FLAGS), STUDY_VALUES), max_size=8))
def test_any_study_flags_give_a_config_or_a_one_line_error(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            args = run_study.build_parser().parse_args([*argv, "--out", "unused"])
            try:
                cfg = run_study.config_from_args(args)
            except ConfigError as e:
                from telescale.tools.cli import fail

                fail(str(e))
            assert cfg.participants >= 2 and all(d >= 0 for d in cfg.delays_ms)
            return
        except SystemExit as e:
            code, text = e.code, err.getvalue()
    assert code in (0, 2)
    if code == 2:
        assert text.count("\n") == 1 and text.startswith("error:"), text


JSONISH = st.recursive(
    st.one_of(st.none(), st.booleans(), st.floats(), st.integers(), st.text(max_size=6)),
    lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=8), inner, max_size=3)
    ),
    max_leaves=8,
)


def _mutations():
    """A valid population document with one field replaced by arbitrary JSON."""
    from telescale.population import STARTING

    base = STARTING.to_dict()
    paths = [("format_version",), ("distributions",), ("fixed",), ("name",)]
    for k, d in base["distributions"].items():
        paths.append(("distributions", k))
        paths += [("distributions", k, f) for f in d]
    return base, paths


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_any_population_file_loads_or_is_a_one_line_error(data):
    import copy

    from telescale.population import Population

    base, paths = _mutations()
    doc = copy.deepcopy(base)
    path = data.draw(st.sampled_from(paths))
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = data.draw(JSONISH)
    try:
        pop = Population.from_dict(doc)
    except ConfigError as e:
        assert "\n" not in str(e)
        return
    try:  # a loadable population draws participants, or names the parameter a draw broke
        pop.sample(__import__("numpy").random.default_rng(0))
    except ConfigError as e:
        assert "\n" not in str(e)
