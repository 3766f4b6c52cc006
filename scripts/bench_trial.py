"""Usage: python scripts/bench_trial.py [--jobs 1] [--seed 0] [--conditions all]

Run the paper's ten conditions (c = 0.3, 0.2, 0.1, positional, velocity at 0 and 750 ms) headless
with the median participant and print, per condition, whether it completed, its simulated and wall
time, the real-time factor, the weighted error and the errors by kind. With --jobs 1 each trial has
one core to itself, so the real-time factor is the single-core figure.
"""

from __future__ import annotations

import os
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor

os.environ.setdefault("OMP_NUM_THREADS", "1")

from telescale.cli import Parser, nonneg_int, positive_int  # noqa: E402

CONDITIONS = [
    (name, delay)
    for delay in (0.0, 750.0)
    for name in ("c=0.3", "c=0.2", "c=0.1", "positional", "velocity")
]


def _config(name: str, delay_ms: float, seed: int):
    from telescale.board import peg_tops
    from telescale.teleop import ScalingConfig
    from telescale.trial import TrialConfig

    if name.startswith("c="):
        scaling = ScalingConfig(mode="constant", scale=float(name[2:]))
    elif name == "positional":
        scaling = ScalingConfig(
            mode="positional", scale=0.2, peg_tops=tuple(map(tuple, peg_tops()))
        )
    else:
        scaling = ScalingConfig(mode="velocity")
    return TrialConfig(scaling=scaling, delay_s=delay_ms / 1000.0, seed=seed)


def one(job):
    """Run one condition; return its row."""
    from telescale.trial import run_trial

    name, delay, seed = job
    r = run_trial(_config(name, delay, seed))
    kinds = ", ".join(f"{k} {v}" for k, v in r.counts.items() if v) or "-"
    return name, delay, r.completed, r.time_s, r.wall_seconds, r.weighted_error, kinds


def main(argv: list[str] | None = None) -> int:
    """Run and print the table."""
    p = Parser(description="Benchmark headless trials per condition.")
    p.add_argument(
        "--jobs", type=positive_int, default=1, help="parallel trials (1: single-core figures)"
    )
    p.add_argument("--seed", type=nonneg_int, default=0)
    args = p.parse_args(argv)
    jobs = [(n, d, args.seed) for n, d in CONDITIONS]
    with ProcessPoolExecutor(max_workers=args.jobs) as ex:
        rows = list(ex.map(one, jobs))
    print(
        f"{'condition':<12}{'delay':>7}{'done':>6}{'sim s':>8}{'wall s':>8}{'x real':>8}{'error':>7}  errors by kind"
    )
    factors = []
    for name, delay, done, sim, wall, err, kinds in rows:
        factors.append(sim / wall)
        print(
            f"{name:<12}{delay:>5.0f}ms{str(done):>6}{sim:>8.1f}{wall:>8.1f}{sim / wall:>8.1f}{err:>7}  {kinds}"
        )
    print(
        f"real-time factor: median {statistics.median(factors):.1f}x, min {min(factors):.1f}x "
        f"({args.jobs} job(s) on {os.cpu_count()} cores)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
