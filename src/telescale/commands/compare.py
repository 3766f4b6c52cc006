"""Usage: python scripts/compare_trials.py BEFORE.jsonl AFTER.jsonl [--tolerance 0.10] [--alpha 0.05]

The paired equivalence check of two runs of the same study protocol (for example the committed
``docs/study/trials.jsonl`` and a rerun on changed physics): trials are paired by key (same
participant, delay, step, seed), extra readings and diverged trials are left out, and per scenario
and delay it prints, as a Markdown table, the mean weighted error and mean time before and after,
their relative difference and the paired t-test p-value, then how often the completed flag
agrees. A cell passes when both means lie within the tolerance of the before value and neither
difference is significant (p >= alpha). Exit status 0 whether or not cells pass; 2 on bad input.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np
from scipy import stats

from telescale.errors import TelescaleError
from telescale.study import load_trials
from telescale.tools.cli import Parser, fail


def _p(before: np.ndarray, after: np.ndarray) -> float:
    if len(before) < 2 or np.array_equal(before, after):
        return 1.0
    p = float(stats.ttest_rel(before, after).pvalue)
    return 1.0 if math.isnan(p) else p  # constant differences: nothing to test


_FIELDS = {  # field -> (types, what the one-line error says it must be)
    "key": (str, "a string"),
    "seed": (int, "an integer"),
    "scenario": (str, "a string"),
    "delay_ms": ((int, float), "a finite number"),
    "status": (str, "a string"),
    "completed": (bool, "true or false"),
    "weighted_error": ((int, float), "a finite number"),
    "time_s": ((int, float), "a finite number"),
}


def _check_records(path: str, records: list[dict]) -> None:
    """The one-line error for a record compare cannot read: a field missing, of the wrong type,
    or a number that is not finite."""
    for i, r in enumerate(records, start=1):
        if r.get("label") == "reading":
            continue
        for name, (kind, expected) in _FIELDS.items():
            v = r.get(name)
            ok = (
                name in r and isinstance(v, kind) and not (kind is not bool and isinstance(v, bool))
            )
            if ok and isinstance(v, float) and not math.isfinite(v):
                ok = False
            if not ok:
                have = "missing" if name not in r else f"{v!r}"
                fail(f"{path} record {i} ({r.get('key')!r}): {name} is {have}: expected {expected}")


def compare(before: list[dict], after: list[dict], tol: float, alpha: float) -> list[str]:
    """Markdown lines of the comparison."""
    b = {r["key"]: r for r in before if r.get("label") != "reading"}
    a = {r["key"]: r for r in after if r.get("label") != "reading"}
    keys = sorted(set(a) & set(b))
    if not keys:
        fail("no trial key is in both files: expected two runs of the same protocol")
    for k in keys:
        if a[k]["seed"] != b[k]["seed"]:
            fail(f"trial {k} has seed {b[k]['seed']} before and {a[k]['seed']} after: not paired")
    ok = [k for k in keys if a[k]["status"] != "diverged" and b[k]["status"] != "diverged"]
    cells: dict[tuple[str, float], list[str]] = {}
    for k in ok:
        cells.setdefault((b[k]["scenario"], b[k]["delay_ms"]), []).append(k)
    lines = [
        f"{len(keys)} paired protocol trials, {len(keys) - len(ok)} left out as diverged "
        f"(before or after); a cell passes with both means within {tol:.0%} and p >= {alpha}.",
        "",
        "| scenario | delay | n | error before | error after | diff | p | time before (s) "
        "| time after (s) | diff | p | passes |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    passed = 0
    for (scen, delay), ks in sorted(cells.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        eb = np.array([b[k]["weighted_error"] for k in ks], float)
        ea = np.array([a[k]["weighted_error"] for k in ks], float)
        tb = np.array([b[k]["time_s"] for k in ks], float)
        ta = np.array([a[k]["time_s"] for k in ks], float)
        de = (ea.mean() - eb.mean()) / eb.mean() if eb.mean() else math.inf * (ea.mean() > 0)
        dt = (ta.mean() - tb.mean()) / tb.mean()
        pe, pt = _p(eb, ea), _p(tb, ta)
        good = abs(de) <= tol and abs(dt) <= tol and pe >= alpha and pt >= alpha
        passed += good
        lines.append(
            f"| {scen} | {delay:g} ms | {len(ks)} | {eb.mean():.2f} | {ea.mean():.2f} | "
            f"{de:+.0%} | {pe:.2g} | {tb.mean():.1f} | {ta.mean():.1f} | {dt:+.0%} | {pt:.2g} | "
            f"{'yes' if good else 'no'} |"
        )
    same = sum(a[k]["completed"] == b[k]["completed"] for k in keys)
    eb_all = np.array([b[k]["weighted_error"] for k in ok], float)
    ea_all = np.array([a[k]["weighted_error"] for k in ok], float)
    tb_all = np.array([b[k]["time_s"] for k in ok], float)
    ta_all = np.array([a[k]["time_s"] for k in ok], float)
    lines += [
        "",
        f"All trials: error {eb_all.mean():.2f} before, {ea_all.mean():.2f} after "
        f"(paired p = {_p(eb_all, ea_all):.2g}); time {tb_all.mean():.1f} s before, "
        f"{ta_all.mean():.1f} s after (paired p = {_p(tb_all, ta_all):.2g}).",
        f"Cells passing: {passed} of {len(cells)}. Completed flag the same in {same} of "
        f"{len(keys)} trials ({same / len(keys):.1%}).",
    ]
    return lines


def main(argv: list[str] | None = None) -> int:
    """Parse, compare, print."""
    p = Parser(prog="compare_trials.py", description="Paired equivalence of two study runs.")
    p.add_argument("before", metavar="BEFORE.jsonl")
    p.add_argument("after", metavar="AFTER.jsonl")
    p.add_argument("--tolerance", type=float, default=0.10, help="relative tolerance (0.10)")
    p.add_argument("--alpha", type=float, default=0.05, help="significance level (0.05)")
    args = p.parse_args(argv)
    if not 0 < args.tolerance < 1:
        fail(f"--tolerance={args.tolerance} is invalid: expected a number between 0 and 1")
    if not 0 < args.alpha < 1:
        fail(f"--alpha={args.alpha} is invalid: expected a number between 0 and 1")
    try:
        for path in (args.before, args.after):
            os.stat(path)  # a missing file is an error here, not an empty run
        # Read only: a study still running may be writing its last line.
        before = load_trials(args.before, repair=False)
        after = load_trials(args.after, repair=False)
    except (OSError, ValueError, TelescaleError, KeyError) as e:
        fail(str(e).splitlines()[0])
    for path, records in ((args.before, before), (args.after, after)):
        _check_records(path, records)
    print("\n".join(compare(before, after, args.tolerance, args.alpha)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
