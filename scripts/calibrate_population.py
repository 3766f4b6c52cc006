"""Usage: python scripts/calibrate_population.py --pool calib/ [--participants 36] [--seed 0]

Fit the participant population on the paper's constant-scale conditions only (c = 0.3, 0.2, 0.1 at
0 and 750 ms; Tables 2 and 3) and write it to src/telescale/data/population.json, which studies and
trials then use by default. The pool of simulated participants is resumable: rerun with the same
--pool to continue, or --fit-only to refit without running trials; --add a validation folder to fit
on its people too; --proposal draws the pool from another population than the broad default (for
example one near the last fit, with a newly varied parameter broad). The fit reweights the
simulated people (--method reweight, the default; it may lean on no fewer than --min-ess effective
people, or with --min-ess auto on as many as it can while it predicts every cell in its band;
--loss picks what it minimises) or fits a regression surrogate (--method surrogate). See
telescale.calibrate.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from telescale.errors import ConfigError, TelescaleError
from telescale.tools.cli import (
    Parser,
    check_outputs,
    fail,
    nonneg_int,
    positive_float,
    positive_int,
    trial_bar,
)


def _min_ess(text: str) -> float | str:
    """--min-ess: a number > 0, or auto."""
    if text == "auto":
        return text
    try:
        return positive_float(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r} must be a number > 0 or auto") from None


def main(argv: list[str] | None = None) -> int:
    """Run the pool, fit, write the population file and a report."""
    from telescale.population import PROPOSAL, population_path

    p = Parser(prog="calibrate_population.py", description="Calibrate the population.")
    p.add_argument("--pool", required=True, metavar="DIR", help="pool folder (resumable)")
    p.add_argument(
        "--proposal",
        default=None,
        metavar="JSON",
        help="population file the pool's people are drawn from (default: the broad proposal "
        "of the committed pool, telescale.population.PROPOSAL)",
    )
    p.add_argument("--participants", type=positive_int, default=36)
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--time-limit", type=positive_float, default=300.0)
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help="processes for the pool's trials and the fit's searches (default: every core)",
    )
    p.add_argument("--scheduler", default=None, metavar="ADDRESS")
    p.add_argument("--fit-only", action="store_true", help="refit the trials already in --pool")
    p.add_argument(
        "--add",
        action="append",
        default=[],
        metavar="DIR",
        help="a validation or pool folder whose draw joins the pool for the fit (repeatable)",
    )
    p.add_argument(
        "--method",
        choices=("reweight", "surrogate"),
        default="reweight",
        help="reweight the simulated people (default) or fit a regression surrogate",
    )
    p.add_argument(
        "--min-ess",
        type=_min_ess,
        default=40.0,
        metavar="N|auto",
        help="reweight: the fewest effective participants the fit may lean on (default 40); "
        "auto: the largest of 30, 40, ... whose fit predicts every cell in its band",
    )
    p.add_argument(
        "--loss",
        choices=("band", "se"),
        default="band",
        help="reweight: measure each cell in its acceptance band, with the c = 0.2 750/0 ms "
        "ratio (band, default), or in the paper's standard errors (se: rounds 3-5)",
    )
    p.add_argument(
        "--cross-check",
        action="store_true",
        help="reweight: also fit each random half of the people alone and predict it from the "
        "other half (an honest estimate of the fit's winner's curse, in calibration.md)",
    )
    p.add_argument(
        "--draw-check",
        action="store_true",
        help="reweight: also predict each --add validation draw from every other draw's people "
        "(a test of the reweighting itself, no fit chosen; in calibration.md)",
    )
    p.add_argument(
        "--fit-cache",
        default=None,
        metavar="DIR|off",
        help="reweight: where each of the fit's searches is kept as it finishes, so a fit "
        "stopped part-way resumes with the same result (default: $XDG_CACHE_HOME/telescale/fit "
        "or ~/.cache/telescale/fit; off: keep nothing)",
    )
    p.add_argument(
        "--out", default=None, metavar="JSON", help=f"population file (default {population_path()})"
    )
    p.add_argument(
        "--report-dir",
        default=None,
        metavar="DIR",
        help="where calibration.md goes (default: the --pool folder)",
    )
    args = p.parse_args(argv)
    try:
        from telescale.calibrate import (
            CalibrationConfig,
            combine,
            cross_check,
            draw_check,
            draw_kind,
            fit_population,
            fit_reweighted,
            fit_reweighted_widest,
            pool_folder,
            read_draw,
            run_pool,
            write_report,
        )
        from telescale.io import atomic_path, check_output_dir
        from telescale.memo import Memo, default_dir
        from telescale.population import Population
        from telescale.runner import workers_or_cores

        config = CalibrationConfig(
            participants=args.participants, seed=args.seed, time_limit=args.time_limit
        )
        proposal = Population.load(args.proposal) if args.proposal else PROPOSAL
        out = args.out or population_path()
        check_outputs(out=out)  # before the pool runs, not after
        labels = [args.pool, *args.add]
        checked = [i + 1 for i, f in enumerate(args.add) if draw_kind(f) == "validation"]
        if args.draw_check and (args.method != "reweight" or not checked):
            raise ConfigError(
                f"--draw-check with --method {args.method} and {len(checked)} --add validation "
                "folders is invalid: it needs --method reweight and at least one"
            )
        memo = None
        if args.method == "reweight" and args.fit_cache != "off":
            cache = args.fit_cache or default_dir()
            check_output_dir("--fit-cache", cache)
            memo = Memo(cache)
        t0 = time.perf_counter()
        if args.fit_only:
            records = pool_folder(config, args.pool, proposal).check()
            records = [r for r in records if r["participant"] < config.participants]
        else:
            bar, progress = trial_bar()
            records = run_pool(
                config,
                args.pool,
                workers=args.workers,
                scheduler=args.scheduler,
                progress=progress,
                proposal=proposal,
            )
            bar.close()
        pool_wall = time.perf_counter() - t0
        sources = [(records, proposal)]
        fit_workers = workers_or_cores(args.workers)
        for folder in args.add:
            sources.append(read_draw(folder, "--add"))
        if args.method == "reweight":
            if args.min_ess == "auto":
                population, report = fit_reweighted_widest(
                    sources, loss=args.loss, workers=fit_workers, memo=memo
                )
            else:
                population, report = fit_reweighted(
                    sources, min_ess=args.min_ess, loss=args.loss, workers=fit_workers, memo=memo
                )
            if args.cross_check:
                report["cross_check"] = cross_check(
                    sources, report["min_ess"], loss=args.loss, workers=fit_workers, memo=memo
                )
            if args.draw_check:
                report["draw_check"] = draw_check(sources, checked, labels)
        else:
            records = combine(*(r for r, _ in sources))
            population, report = fit_population(records)
        with atomic_path(out, ".json") as tmp, open(tmp, "w") as f:
            json.dump(population.to_dict(), f, indent=2)
            f.write("\n")
        print(out)
        print(write_report(report, args.report_dir or args.pool))
        print(f"{len(records)} pool trials ({pool_wall / 60:.1f} min), loss {report['loss']:.1f}")
    except TelescaleError as e:
        fail(str(e))
    return 0


if __name__ == "__main__":
    sys.exit(main())
