"""The README and --help describe every flag of the scripts a user runs, and every scaling preset."""

import re
from pathlib import Path

import pytest

from telescale.presets import PRESETS

ROOT = Path(__file__).resolve().parents[1]
import telescale.commands.study as run_study  # noqa: E402
import telescale.commands.trial as run_trial  # noqa: E402
import telescale.commands.tune as tune_scaling  # noqa: E402

README = (ROOT / "README.md").read_text()
# The README is short; the flags and presets are documented in the docs pages.
DOCS = README + "".join(
    p.read_text() for p in sorted((ROOT / "docs").glob("*.md")) if p.name != "history.md"
)
SCRIPTS = {"run_trial.py": run_trial, "run_study.py": run_study, "tune_scaling.py": tune_scaling}


def _flags(module):
    """(flag, help) of every long option of a script's parser but --help."""
    return [
        (o, a.help)
        for a in module.build_parser()._actions
        for o in a.option_strings
        if o.startswith("--") and o != "--help"
    ]


@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_every_flag_is_in_the_readme_and_explained_by_help(script):
    flags = _flags(SCRIPTS[script])
    assert len(flags) >= 8  # the parser was read
    missing = [f for f, _ in flags if not re.search(re.escape(f) + r"(?![\w-])", DOCS)]
    assert not missing, f"{script}: flags the docs never name: {missing}"
    unexplained = [f for f, h in flags if not h]
    assert not unexplained, f"{script}: flags with no --help text: {unexplained}"


def test_every_preset_is_in_the_readme_and_in_run_trials_help():
    text = run_trial.build_parser().format_help()
    flat = re.sub(r"\s+", " ", text).replace("- ", "-")  # argparse wraps at hyphens
    for name in PRESETS:
        general = re.sub(r"=[0-9.]+$", "=X", name)  # velocity cap=0.2 is velocity cap=X
        assert f"`{name}`" in DOCS or f"`{general}`" in DOCS, f"the docs: {name!r}"
        assert name in flat, f"--help does not name the preset {name!r}"
