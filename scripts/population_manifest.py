"""Usage: python scripts/population_manifest.py [--check]

Writes (or, with --check, verifies) results/MANIFEST.json: what the default population
(src/telescale/data/population.json) was fitted on. It names the fit's folder, the command, and
every input folder (the pools and validation rounds), each data file with its SHA-256, so that a
changed or missing input is seen. Exit status 0 when the manifest matches the files, 1 when not.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MANIFEST = ROOT / "results" / "MANIFEST.json"
POPULATION = "src/telescale/data/population.json"
FIT = "results/calibration_12/with_round26"
VALIDATED_BY = "results/validation_27"
DATA = {
    "pool": ("pool.json", "pool.jsonl", "proposal.json"),
    "draw": ("validation.json", "validation.jsonl"),
}
COMMAND = (
    "python scripts/calibrate_population.py --pool results/calibration_6 "
    "--proposal results/calibration_6/proposal.json --participants 48 --seed 14 --fit-only "
    + " ".join(f"--add results/validation_{n}" for n in range(12, 27))
    + " "
    + " ".join(f"--add results/calibration_{n}" for n in range(7, 13))
    + " --min-ess auto --cross-check --draw-check --workers 2"
    + f" --out {FIT}/population.json --report-dir {FIT}/"
)


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def inputs() -> list[dict]:
    """Every input folder of the default fit, in its command's order."""
    out = [{"folder": "results/calibration_6", "kind": "pool", "role": "pool 6 (people 0-47)"}]
    out += [{"folder": f"results/validation_{n}", "kind": "draw", "role": f"validation round {n}"}
            for n in range(12, 27)]  # fmt: skip
    out += [{"folder": "results/calibration_7", "kind": "draw", "role": "pool 7 (a draw of a fit)"}]
    out += [{"folder": f"results/calibration_{n}", "kind": "pool", "role": f"pool {n}"}
            for n in range(8, 13)]  # fmt: skip
    return out


def build() -> dict:
    """The manifest as the files stand."""
    folders = []
    for entry in inputs():
        files = {name: sha256(ROOT / entry["folder"] / name) for name in DATA[entry["kind"]]}
        folders.append({**entry, "files": files})
    pop = ROOT / POPULATION
    return {
        "what": "the inputs of the default population's fit (docs/fit.md)",
        "population": {"file": POPULATION, "sha256": sha256(pop), "fit": FIT},
        "fit_population": {
            "file": f"{FIT}/population.json",
            "sha256": sha256(ROOT / FIT / "population.json"),
        },
        "command": COMMAND,
        "validated_by": VALIDATED_BY,
        "inputs": folders,
    }


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv not in ([], ["--check"]):
        print(f"error: {' '.join(argv)!r} is invalid: expected no flag or --check", file=sys.stderr)
        return 2
    now = build()
    if argv == ["--check"]:
        saved = json.loads(MANIFEST.read_text())
        if saved != now:
            print("results/MANIFEST.json does not match the files: rerun this script and say why")
            return 1
        print("results/MANIFEST.json matches the files")
        return 0
    MANIFEST.write_text(json.dumps(now, indent=1) + "\n")
    print(MANIFEST)
    return 0


if __name__ == "__main__":
    sys.exit(main())
