"""Usage: python scripts/tune_scaling.py --mode velocity --delay 750 --out tuned/ [--participants 4]
       python scripts/tune_scaling.py --mode constant --delay 750 --participant-seed 3 --out tuned3/

Search a scaling policy's parameters for a population (or one participant) at one delay,
minimising weighted error + lam x time over a training set of trials run with common random
numbers, then compare the best with the paper's defaults on held-out participants and seeds
(telescale.tune). Writes tuning.json (every candidate), pareto.png (the error-time front) and
report.md into --out, each atomically, and prints the comparison.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np

from telescale.errors import TelescaleError
from telescale.interrupt import EXIT_STATUS, Interrupted, interruptible
from telescale.tools.cli import (
    Parser,
    add_config_flags,
    check_outputs,
    config_from_args,
    fail,
    nonneg_float,
    positive_float,
    positive_int,
)


def build_parser() -> Parser:
    """The command line: one flag per field of :class:`telescale.tune.TuneConfig` (its defaults
    and its docstring's help), plus ``--policy``, ``--workers`` and ``--out``."""
    from telescale.tune import SPACES, TuneConfig

    p = Parser(prog="tune_scaling.py", description="Tune a scaling policy's parameters.")
    add_config_flags(
        p,
        TuneConfig,
        flags={"delay_ms": "--delay"},
        types={
            "delay_ms": nonneg_float,
            "lam": nonneg_float,
            "participants": positive_int,
            "seeds": positive_int,
            "held_out": positive_int,
            "budget": positive_int,
            "time_limit": positive_float,
        },
        extra={
            "mode": {"choices": tuple(SPACES), "help": "the policy whose parameters are searched"},
            "delay_ms": {"metavar": "MS"},
            "time_limit": {"metavar": "S"},
        },
    )
    p.add_argument(
        "--policy",
        default=None,
        metavar="SPEC",
        help="search your own policy's parameters instead (package.module:Name; its fields with "
        "bounds, against its own defaults)",
    )
    p.add_argument("--workers", type=positive_int, default=None, help="processes (all cores)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    return p


def _unfinished(evaluation: dict) -> int:
    """Trials of an evaluation that stopped before the task was done (any status but completed;
    records from before statuses were kept count none)."""
    return sum(s != "completed" for s in evaluation.get("statuses", []))


def _p(result: dict) -> float:
    """The held-out paired p, NaN where the trials left nothing to test (null in the JSON)."""
    p = result["held_out_p"]
    return math.nan if p is None else float(p)


def _verdict(result: dict) -> str:
    """How the best did on the held-out trials against the defaults, in words: a lower mean
    objective is not called a win unless the paired t-test says so, and a significantly higher
    one is called a loss (the search overfit its training trials)."""
    p = _p(result)
    if not result["beats_defaults_held_out"]:
        if p < 0.05:
            return "score significantly worse than"
        return "do not beat"
    if p < 0.05:  # False for NaN (identical trials): no evidence
        return "beat"
    return "score lower than, but not significantly below,"


def write_report(result: dict, out: str) -> list[str]:
    """tuning.json, pareto.png and report.md in out; return their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from telescale.io import atomic_path, write_json_atomic
    from telescale.plots import save_figure_atomic
    from telescale.tune import pareto

    os.makedirs(out, exist_ok=True)
    paths = [os.path.join(out, "tuning.json")]
    write_json_atomic(paths[0], result)
    evs = result["evaluations"]
    pts = [(e["time_s"], e["error"]) for e in evs]
    front = pareto(pts)
    fig, ax = plt.subplots(figsize=(6.4, 4.6), dpi=130)
    ax.scatter(*zip(*pts, strict=True), s=18, color="0.6", label="candidates (training)")
    ax.plot(*zip(*[pts[i] for i in front], strict=True), "-o", color="C0", ms=4, label="front")
    d, b = result["defaults"], result["best"]
    ax.scatter([d["time_s"]], [d["error"]], marker="*", s=180, color="C3", label="paper defaults")
    ax.scatter([b["time_s"]], [b["error"]], marker="D", s=60, color="C2", label="best objective")
    cfg = result["config"]
    ax.set_xlabel("mean time (s)")
    ax.set_ylabel("mean weighted error")
    ax.set_title(f"{cfg['mode']} at {cfg['delay_ms']:g} ms: error vs time (lam = {cfg['lam']:g})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(save_figure_atomic(fig, os.path.join(out, "pareto.png")))
    plt.close(fig)
    hb, hd = result["held_out_best"], result["held_out_defaults"]
    fmt = lambda p: ", ".join(f"{k} {'none' if v is None else f'{v:.4g}'}" for k, v in p.items())  # noqa: E731
    who = (
        f"participant seed {cfg['participant_seed']}"
        if cfg["participant_seed"] is not None
        else f"{cfg['participants']} participant(s) drawn from the population"
    )
    lines = [
        f"# Tuned {cfg['mode']} scaling at {cfg['delay_ms']:g} ms",
        "",
        f"Objective: weighted error + {cfg['lam']:g} x time (s), mean over the trials. Training: "
        f"{who}, {cfg['seeds']} seed(s) each ({len(result['train'])} trials, the same for every "
        f"candidate); {len(evs)} candidates (Sobol design, then Nelder-Mead). Held out: "
        f"{len(result['held_out'])} trials the search never saw.",
        "",
        f"- paper defaults: {fmt(d['params'])}",
        f"- best: {fmt(b['params'])}",
        "",
        "| | trials | objective | weighted error | time (s) | not finished |",
        "|---|---|---|---|---|---|",
        *(
            f"| {name} | {len(e['errors'])} | {e['objective']:.2f} | {e['error']:.2f} | "
            f"{e['time_s']:.1f} | {_unfinished(e)} |"
            for name, e in (
                ("defaults, training", d),
                ("best, training", b),
                ("defaults, held out", hd),
                ("best, held out", hb),
            )
        ),
        "",
        f"A trial not finished within {cfg['time_limit']:g} s counts its errors so far and "
        f"{cfg['time_limit']:g} s.",
        "",
        f"On the held-out trials the best parameters {_verdict(result)} the defaults: "
        f"objective {hb['objective']:.2f} vs {hd['objective']:.2f} "
        f"(paired t-test p = {_p(result):.3g}).",
        "",
        "![error-time front](pareto.png)",
        "",
    ]
    path = os.path.join(out, "report.md")
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write("\n".join(lines))
    paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    """Parse, tune, write."""
    args = build_parser().parse_args(argv)
    try:
        from telescale.tune import TuneConfig, tune

        cfg = config_from_args(TuneConfig, args, mode=args.policy or args.mode)
        check_outputs(out_dir=args.out)

        def show(i: int, ev) -> None:
            p = ", ".join(f"{k}={v:.4g}" for k, v in ev.params.items() if v is not None)
            print(
                f"[{i}/{cfg.budget}] {p}: objective {ev.objective:.2f} "
                f"(error {np.mean(ev.errors):.2f}, time {np.mean(ev.times):.1f} s)",
                flush=True,
            )

        with interruptible():
            result = tune(cfg, workers=args.workers, progress=show)
        for path in write_report(result, args.out):
            print(path)
        hb, hd = result["held_out_best"], result["held_out_defaults"]
        print(
            f"held out: best {hb['objective']:.2f} vs defaults {hd['objective']:.2f} "
            f"(p = {_p(result):.3g})"
        )
    except TelescaleError as e:
        fail(str(e))
    except (Interrupted, KeyboardInterrupt) as e:
        sys.stderr.write(f"interrupted: {e or 'stopped'}; nothing written\n")
        return EXIT_STATUS
    return 0


if __name__ == "__main__":
    sys.exit(main())
