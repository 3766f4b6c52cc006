"""Usage: python scripts/bench_fit.py [--against REV] [--repeats 3] [--floor 100] [--starts 2]
                                   [--workers 1]

Wall time of a reweighted population fit (``telescale.calibrate.fit_reweighted``, the fit of
``calibrate_population.py --fit-only``) on the committed people: pool 6 (``docs/calibration_6``,
48 participants) and the validation rounds 12-16, at one floor of effective participants and
``--starts`` Nelder-Mead starts, with the reach search after it, on ``--workers`` processes (a
tree whose fit cannot use them runs on one, and the output says so). Each run is a fresh process.

Without --against, ``--repeats`` runs on this tree: the median wall time. With --against REV, an
A/B in one run on one machine: REV is checked out in a temporary git work tree and the fit runs
``--repeats`` times on each tree, alternating before/after; it prints both medians, their ratio,
and whether the two trees fitted the same population to the last bit (a speed change must not
move a fit). The data are this tree's in both. The bare ``mj_step`` rate of this tree's scene is
printed beside the times, to read them against the machine's speed (the fit steps no physics).
"""

from __future__ import annotations

import os
import statistics
import sys
from pathlib import Path

from bench_trial import ROOT, _run, bare_rate, checkout

from telescale.tools.cli import Parser, positive_float, positive_int

ROUNDS = (12, 13, 14, 15, 16)

_FIT = """
import hashlib, inspect, json, sys, time
from telescale.calibrate import CalibrationConfig, fit_reweighted, pool_folder
from telescale.population import Population
from telescale.runner import load_records
docs, floor, starts, workers = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
if "workers" not in inspect.signature(fit_reweighted).parameters:
    workers = 1  # a tree from before the fit could use processes
proposal = Population.load(f"{docs}/calibration_6/proposal.json")
config = CalibrationConfig(participants=48, seed=14)
pool = [r for r in pool_folder(config, f"{docs}/calibration_6", proposal).check()
        if r["participant"] < 48]
sources = [(pool, proposal)]
for n in sys.argv[5:]:
    with open(f"{docs}/validation_{n}/validation.json") as f:
        population = Population.from_dict(json.load(f)["population"])
    sources.append((load_records(f"{docs}/validation_{n}/validation.jsonl"), population))
t0 = time.perf_counter()
extra = {"workers": workers} if workers > 1 else {}
pop, report = fit_reweighted(sources, min_ess=floor, starts=starts, **extra)
wall = time.perf_counter() - t0
text = json.dumps({"population": pop.to_dict(), "reach": report["reach"]}, sort_keys=True)
print(json.dumps({"wall": wall, "people": report["pool_participants"], "workers": workers,
                  "ess": report["ess"], "digest": hashlib.sha256(text.encode()).hexdigest()}))
"""


def fit(src: Path, args) -> dict:
    """One fit on the tree whose package is under ``src``, in a fresh process."""
    docs = str(ROOT / "results")
    return _run(
        _FIT, src, docs, str(args.floor), str(args.starts), str(args.workers), *map(str, ROUNDS)
    )


def main(argv: list[str] | None = None) -> int:
    """Parse and run."""
    p = Parser(prog="bench_fit.py", description="Benchmark a reweighted fit (optionally A/B).")
    p.add_argument("--against", default=None, metavar="REV", help="A/B against this commit")
    p.add_argument("--repeats", type=positive_int, default=3, help="runs per tree (median)")
    p.add_argument(
        "--floor", type=positive_float, default=100.0, help="fewest effective participants"
    )
    p.add_argument("--starts", type=positive_int, default=2, help="Nelder-Mead starts")
    p.add_argument("--workers", type=positive_int, default=1, help="processes for the fit")
    args = p.parse_args(argv)
    after = ROOT / "src"
    print(
        f"bare mj_step: {bare_rate(after)['rate']:.0f} steps/s (this tree's scene); "
        f"{os.cpu_count()} cores; floor {args.floor:g}, {args.starts} starts, "
        f"{args.workers} worker(s), "
        f"pool 6 and rounds {ROUNDS[0]}-{ROUNDS[-1]}"
    )
    if not args.against:
        runs = [fit(after, args) for _ in range(args.repeats)]
        walls = [r["wall"] for r in runs]
        print(
            f"fit on {runs[0]['people']} people ({runs[0]['ess']:.1f} effective): median "
            f"{statistics.median(walls):.1f} s (min {min(walls):.1f}, max {max(walls):.1f}, "
            f"{args.repeats} runs)"
        )
        return 0
    with checkout(args.against) as (commit, tree):
        runs: dict[str, list[dict]] = {"b": [], "a": []}
        for k in range(args.repeats):
            order = (("b", tree / "src"), ("a", after))
            for tag, src in order if k % 2 == 0 else order[::-1]:
                runs[tag].append(fit(src, args))
                print(
                    f"  repeat {k + 1}: {'before' if tag == 'b' else 'after '} "
                    f"{runs[tag][-1]['wall']:6.1f} s",
                    file=sys.stderr,
                    flush=True,
                )
    mb = statistics.median(r["wall"] for r in runs["b"])
    ma = statistics.median(r["wall"] for r in runs["a"])
    same = {r["digest"] for r in runs["b"] + runs["a"]}
    wb, wa = runs["b"][0]["workers"], runs["a"][0]["workers"]
    print(
        f"before = {commit[:7]} ({wb} worker(s)), after = this tree ({wa}); "
        f"{args.repeats} alternating repeats\n"
        f"fit on {runs['a'][0]['people']} people: before {mb:.1f} s, after {ma:.1f} s, "
        f"{mb / ma:.2f}x; fitted populations "
        + ("identical" if len(same) == 1 else f"DIFFER ({len(same)} distinct)")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
