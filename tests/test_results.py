"""The committed results are data that today's code opens: every folder in results/ is read
with the code that made its kind, the studies' reports rebuild byte for byte from their records,
and the manifest of the default population's inputs matches the files."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
FOLDERS = sorted(p for p in RESULTS.iterdir() if p.is_dir())


def _manifest_script():
    spec = importlib.util.spec_from_file_location(
        "manifest", ROOT / "scripts" / "population_manifest.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_manifest_names_the_default_populations_inputs_with_their_hashes():
    saved = json.loads((RESULTS / "MANIFEST.json").read_text())
    assert saved == _manifest_script().build()  # every input file's hash as it stands
    # the shipped population is the fit the manifest names, bit for bit
    assert saved["population"]["sha256"] == saved["fit_population"]["sha256"]
    # and every input folder is one the fit's command adds
    named = {e["folder"] for e in saved["inputs"]}
    assert named == {w for w in saved["command"].split() if w.startswith("results/") and
                     not w.endswith((".json", "/"))}  # fmt: skip


def test_every_results_folder_says_what_it_is():
    assert len(FOLDERS) >= 30
    for folder in FOLDERS:
        text = (folder / "README.md").read_text()
        assert text.startswith("# "), folder.name
        assert "python scripts/" in text or "telescale " in text, f"{folder.name}: no command"
        commit = r"\b(?=[0-9a-f]*[0-9])(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}\b"
        assert re.search(commit, text), f"{folder.name}: no commit named"


def _study_config(folder: Path):
    from telescale.channel import ChannelModel
    from telescale.study import StudyConfig

    ident = json.loads((folder / "study.json").read_text())
    names = {f.name for f in dataclasses.fields(StudyConfig)}
    kw = {k: v for k, v in ident.items() if k in names}
    for k in ("delays_ms", "velocity_readings", "scenarios"):
        if k in kw:
            kw[k] = tuple(kw[k])
    if "channel" in kw:
        kw["channel"] = ChannelModel(**kw["channel"])
    return StudyConfig(**kw)


STUDIES = [f for f in FOLDERS if (f / "study.json").exists()]


@pytest.mark.parametrize("folder", STUDIES, ids=lambda f: f.name)
def test_a_committed_study_opens_and_its_report_rebuilds_byte_for_byte(folder):
    from telescale.study import load_trials, study_folder, study_wall
    from telescale.study.report import markdown_table, report, results_csv

    cfg = _study_config(folder)
    records = study_folder(cfg, str(folder)).check()  # the identity and every record
    assert records == load_trials(str(folder / "trials.jsonl"), repair=False)
    wall, protocol_at, timed = study_wall(str(folder))
    assert report(records, cfg, wall, protocol_at, timed) == (folder / "report.md").read_text()
    assert results_csv(records) == (folder / "results.csv").read_text()
    for d in cfg.delays_ms:
        assert markdown_table(records, d) == (folder / f"table_{d:g}ms.md").read_text()


DRAWS = sorted(
    p.parent for p in RESULTS.rglob("*.jsonl") if p.name in ("pool.jsonl", "validation.jsonl")
)


@pytest.mark.parametrize("folder", DRAWS, ids=lambda f: str(f.relative_to(RESULTS)))
def test_a_committed_pool_or_draw_opens(folder):
    from telescale.calibrate import draw_kind, read_draw, validate

    records, population = read_draw(str(folder), "--add")
    assert records and population.dists
    if draw_kind(str(folder)) == "validation":
        report = validate(records, population)
        assert report["cells"]


@pytest.mark.parametrize(
    "path", sorted(RESULTS.rglob("population.json")), ids=lambda p: str(p.relative_to(RESULTS))
)
def test_a_committed_fit_loads(path):
    from telescale.population import Population

    pop = Population.load(str(path))
    assert pop.dists and pop.typical() is not None


@pytest.mark.parametrize(
    "path", sorted(RESULTS.rglob("tuning.json")), ids=lambda p: str(p.relative_to(RESULTS))
)
def test_a_committed_tuning_run_reads_as_strict_json_and_names_its_best(path):
    from telescale.tune import scaling_of

    result = json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"{path}: {c}"))
    cfg = result["config"]
    scaling_of(cfg["mode"], result["best"]["params"])  # today's code builds its best candidate
    assert len(result["held_out"]) == len(result["held_out_best"]["errors"])
