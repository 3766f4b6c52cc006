"""Usage: python scripts/calibrate_population.py --pool calib/ [--participants 36] [--seed 0]

Fit the participant population on the paper's constant-scale conditions only (c = 0.3, 0.2, 0.1 at
0 and 750 ms; Tables 2 and 3) and write it to src/telescale/data/population.json, which studies and
trials then use by default. The pool of simulated participants is resumable: rerun with the same
--pool to continue, or --fit-only to refit without running trials. See telescale.calibrate.
"""

from __future__ import annotations

import json
import os
import sys
import time

from telescale.errors import TelescaleError
from telescale.tools.cli import (
    Parser,
    check_outputs,
    fail,
    nonneg_int,
    positive_float,
    positive_int,
    trial_bar,
)


def main(argv: list[str] | None = None) -> int:
    """Run the pool, fit, write the population file and a report."""
    from telescale.population import population_path

    p = Parser(prog="calibrate_population.py", description="Calibrate the population.")
    p.add_argument("--pool", required=True, metavar="DIR", help="pool folder (resumable)")
    p.add_argument("--participants", type=positive_int, default=36)
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--time-limit", type=positive_float, default=300.0)
    p.add_argument("--workers", type=positive_int, default=None)
    p.add_argument("--scheduler", default=None, metavar="ADDRESS")
    p.add_argument("--fit-only", action="store_true", help="refit the trials already in --pool")
    p.add_argument(
        "--add",
        action="append",
        default=[],
        metavar="DIR",
        help="a validation folder whose draw joins the pool for the fit (repeatable)",
    )
    p.add_argument(
        "--out", default=None, metavar="JSON", help=f"population file (default {population_path()})"
    )
    args = p.parse_args(argv)
    try:
        from telescale.calibrate import (
            CalibrationConfig,
            combine,
            fit_population,
            pool_folder,
            run_pool,
            write_report,
        )
        from telescale.io import atomic_path

        config = CalibrationConfig(
            participants=args.participants, seed=args.seed, time_limit=args.time_limit
        )
        out = args.out or population_path()
        check_outputs(out=out)  # before the pool runs, not after
        t0 = time.perf_counter()
        if args.fit_only:
            records = pool_folder(config, args.pool).check()
            records = [r for r in records if r["participant"] < config.participants]
        else:
            bar, progress = trial_bar()
            records = run_pool(
                config, args.pool, workers=args.workers, scheduler=args.scheduler, progress=progress
            )
            bar.close()
        pool_wall = time.perf_counter() - t0
        if args.add:
            from telescale.runner import load_records

            added = []
            for folder in args.add:
                path = os.path.join(folder, "validation.jsonl")
                if not os.path.isfile(path):
                    fail(f"--add {folder!r} is invalid: expected a folder with validation.jsonl")
                added.append(load_records(path))
            records = combine(records, *added)
        population, report = fit_population(records)
        with atomic_path(out, ".json") as tmp, open(tmp, "w") as f:
            json.dump(population.to_dict(), f, indent=2)
            f.write("\n")
        print(out)
        print(write_report(report, args.pool))
        print(f"{len(records)} pool trials ({pool_wall / 60:.1f} min), loss {report['loss']:.1f}")
    except TelescaleError as e:
        fail(str(e))
    return 0


if __name__ == "__main__":
    sys.exit(main())
