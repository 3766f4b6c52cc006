"""A study of your own policy against c = 0.2, the paper's baseline, on the same synthetic people.

    python examples/custom_policy_study.py --out my_study              # 17 people at 750 ms
    python examples/custom_policy_study.py --out q --participants 2 --time-limit 5   # a smoke run

Each participant does both scenarios (with the protocol's practice and baselines), so the
comparison is paired: the same people, the same seeds, only the mapping differs.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np
from scipy.stats import ttest_rel

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from telescale.study import StudyConfig, run_study  # noqa: E402

POLICY = "examples.speed_curve:SigmoidSpeedScaling"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="the study's folder (resumable)")
    p.add_argument("--participants", type=int, default=17, help="people drawn (17)")
    p.add_argument("--delay", type=float, default=750.0, help="round-trip delay in ms (750)")
    p.add_argument("--time-limit", type=float, default=300.0, help="simulated s per trial (300)")
    p.add_argument("--policy", default=POLICY, help=f"the policy spec ({POLICY})")
    args = p.parse_args(argv)
    cfg = StudyConfig(
        participants=args.participants,
        delays_ms=(args.delay,),
        scenarios=("c=0.2", args.policy),
        time_limit=args.time_limit,
    )
    records = [r for r in run_study(cfg, args.out) if r["label"] != "reading"]
    # a scenario's own trial is labelled with its name (the c = 0.2 baselines are not)
    by = {(r["participant"], r["scenario"]): r for r in records if r["label"] == r["scenario"]}
    people = sorted({p for p, s in by if s == args.policy})
    for metric in ("weighted_error", "time_s"):
        base = np.array([by[(i, "c=0.2")][metric] for i in people], dtype=float)
        mine = np.array([by[(i, args.policy)][metric] for i in people], dtype=float)
        diff = mine - base
        t = ttest_rel(mine, base) if np.any(diff != diff[0]) else None
        p_text = f"p = {t.pvalue:.3g}" if t is not None else "p undefined (no spread)"
        print(
            f"{metric}: c=0.2 {base.mean():.2f}, {args.policy} {mine.mean():.2f} "
            f"(paired difference {diff.mean():+.2f}, {p_text}, {len(people)} people)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
