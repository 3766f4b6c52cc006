"""Usage: python scripts/reference_trials.py --out DIR [--rev REV] [--jobs 2]
       python scripts/reference_trials.py --compare BEFORE_DIR AFTER_DIR

The check that a refactor changed no result. ``--out`` runs the reference set on this tree (or,
with ``--rev``, on that commit checked out in a temporary git work tree), each trial in a fresh
process, and writes one JSON file per trial into DIR:

- 18 trials through ``scripts/run_trial.py --out`` (its flags and output format are part of what
  is checked): constant (c = 0.3, 0.2, 0.1), positional and velocity (participant seeds 0, 1, 2),
  each at 0 and 750 ms, 150 simulated seconds at most;
- 6 protocol trials of the 17-participant, seed-0 study drawn at random (seed 17), run as the
  study runs them, to its record format.

``--compare`` reads two such folders and prints, per trial, whether the JSON is byte-identical
apart from how and where it was made (``wall_seconds``, ``host``, ``environment``:
``telescale.trial.NOT_RESULTS``) and fields only one side has, such as a ``format_version`` added
by the newer tree, which it lists. When the two sets were made on different machines it says so:
contact-rich trials drift apart between vector widths, so there a difference is no evidence of a
changed code path. Exit status 0 when every trial is identical, 1 when not, 2 on bad input.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from telescale.tools.cli import Parser, fail, positive_int
from telescale.trial import NOT_RESULTS, machine

ROOT = Path(__file__).resolve().parents[1]
TIME_LIMIT = "150"

CLI_TRIALS = [
    *[
        (f"constant-{s}-d{d}", ["--mode", "constant", "--scale", s, "--delay", d, "--seed", str(i)])
        for d in ("0", "750")
        for i, s in enumerate(("0.3", "0.2", "0.1"))
    ],
    *[
        (
            f"{m}-p{p}-d{d}",
            ["--mode", m, "--participant-seed", str(p), "--delay", d, "--seed", str(p)],
        )
        for m in ("positional", "velocity")
        for d in ("0", "750")
        for p in range(3)
    ],
]

_PROTOCOL = """
import json, sys
import numpy as np
from telescale.study import StudyConfig, protocol, run_spec
specs = protocol(StudyConfig(participants=17, seed=0))
specs = [s for s in specs if s.label != "reading"]
pick = np.random.default_rng(17).choice(len(specs), 6, replace=False)
spec = specs[int(pick[int(sys.argv[1])])]
print(json.dumps(run_spec(spec, 300.0), sort_keys=True))
"""


def _env(src: Path) -> dict:
    env = {
        k: v for k, v in os.environ.items() if k not in ("TELESCALE_SCENE", "TELESCALE_POPULATION")
    }
    env.update(PYTHONPATH=str(src), OMP_NUM_THREADS="1")
    return env


def _cli(tree: Path, name: str, flags: list[str], out: Path) -> str:
    target = out / f"{name}.json"
    cmd = [
        sys.executable,
        str(tree / "scripts" / "run_trial.py"),
        *flags,
        "--time-limit",
        TIME_LIMIT,
        "--quiet",
        "--out",
        str(target),
    ]
    r = subprocess.run(cmd, env=_env(tree / "src"), cwd=tree, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{name} failed in {tree}:\n{r.stderr[-2000:]}")
    return name


def _protocol(tree: Path, i: int, out: Path) -> str:
    name = f"protocol-{i}"
    r = subprocess.run(
        [sys.executable, "-c", _PROTOCOL, str(i)],
        env=_env(tree / "src"),
        cwd=tree,
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:
        raise RuntimeError(f"{name} failed in {tree}:\n{r.stderr[-2000:]}")
    (out / f"{name}.json").write_text(r.stdout.strip().splitlines()[-1] + "\n")
    return name


def run_set(tree: Path, out: Path, jobs: int) -> None:
    """The reference set on the tree at ``tree`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futs = [pool.submit(_cli, tree, n, f, out) for n, f in CLI_TRIALS]
        futs += [pool.submit(_protocol, tree, i, out) for i in range(6)]
        for f in futs:
            print(f"  {f.result()}", file=sys.stderr, flush=True)


def _one_sided(a: dict, b: dict, prefix: str = "") -> set[str]:
    """Dotted paths of the fields only one of two records has, at any depth."""
    out = {prefix + k for k in set(a) ^ set(b)}
    for k in set(a) & set(b):
        if isinstance(a[k], dict) and isinstance(b[k], dict):
            out |= _one_sided(a[k], b[k], f"{prefix}{k}.")
    return out


def _strip(d: dict, drop: set[str], prefix: str = "") -> dict:
    return {
        k: (_strip(v, drop, f"{prefix}{k}.") if isinstance(v, dict) else v)
        for k, v in d.items()
        if prefix + k not in drop and k not in NOT_RESULTS
    }


def _machine(record: dict) -> str:
    """Where a reference trial was made: ``environment`` (run_trial.py) or ``host`` (protocol)."""
    return machine(record.get("environment") or record.get("host") or {})


def compare(before: Path, after: Path) -> int:
    """Print the comparison; 0 if every trial is identical apart from wall time."""
    names = sorted(p.name for p in before.glob("*.json"))
    if not names:
        fail(f"--compare: {str(before)!r} holds no reference trial (*.json)")
    bad, machines = 0, (set(), set())
    for n in names:
        if not (after / n).exists():
            print(f"{n}: missing after")
            bad += 1
            continue
        b, a = json.loads((before / n).read_text()), json.loads((after / n).read_text())
        machines[0].add(_machine(b))
        machines[1].add(_machine(a))
        only = sorted(p for p in _one_sided(a, b) if p.split(".")[0] not in NOT_RESULTS)
        same = json.dumps(_strip(b, set(only)), sort_keys=True) == json.dumps(
            _strip(a, set(only)), sort_keys=True
        )
        bad += not same
        extra = f" (fields on one side only: {', '.join(only)})" if only else ""
        print(f"{n}: {'identical' if same else 'DIFFERENT'}{extra}")
    print(f"{len(names) - bad} of {len(names)} identical apart from wall time and machine")
    if machines[0] != machines[1]:
        print(
            f"made on different machines (before: {'; '.join(sorted(machines[0]))}; after: "
            f"{'; '.join(sorted(machines[1]))}): contact-rich trials drift apart between vector "
            "widths, so a difference here need not be the code; run both sets on one machine"
        )
    return 0 if bad == 0 else 1


def main(argv: list[str] | None = None) -> int:
    """Parse and run."""
    p = Parser(prog="reference_trials.py", description="Reference trials: a refactor's check.")
    p.add_argument("--out", default=None, metavar="DIR", help="write the reference set here")
    p.add_argument("--rev", default=None, metavar="REV", help="run the set on this commit")
    p.add_argument("--jobs", type=positive_int, default=2, help="trials at a time")
    p.add_argument("--compare", nargs=2, default=None, metavar=("BEFORE", "AFTER"))
    args = p.parse_args(argv)
    if args.compare:
        b, a = (Path(x) for x in args.compare)
        for x in (b, a):
            if not x.is_dir():
                fail(f"--compare: {str(x)!r} is not a folder of reference trials")
        return compare(b, a)
    if args.out is None:
        fail("give --out DIR (run the set) or --compare BEFORE AFTER")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        fail(f"--out={args.out!r} is invalid: expected a folder, not a file")
    if not args.rev:
        run_set(ROOT, out, args.jobs)
        return 0
    rev = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--verify", "--quiet", args.rev + "^{commit}"],
        capture_output=True,
        text=True,
    )
    if rev.returncode != 0:
        fail(f"--rev={args.rev!r} is invalid: expected a commit of this repository")
    with tempfile.TemporaryDirectory(prefix="telescale-ref-") as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run(
            [
                "git",
                "-C",
                str(ROOT),
                "worktree",
                "add",
                "--detach",
                "-q",
                str(tree),
                rev.stdout.strip(),
            ],
            check=True,
        )
        try:
            run_set(tree, out, args.jobs)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)])
    return 0


if __name__ == "__main__":
    sys.exit(main())
