"""The validation draw: fresh people from a fitted population, in the design of a pool, checked against the paper and against the fit's predictions."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import asdict

import numpy as np

from telescale.calibrate.loss import PAPER_RATIO_C02, RATIO_FLOOR, fit_band, paper_band
from telescale.calibrate.pool import CONDITIONS, METRICS, CalibrationConfig, pool_specs
from telescale.errors import ConfigError, require
from telescale.paper import PAPER
from telescale.population import (
    Population,
)

# -- the validation draw ---------------------------------------------------------------------------

VALIDATION_SEED = 1  # the pool is seed 0: a validation draw is fresh people


_DRAW_KINDS = {"pool": "proposal", "validation": "population"}  # stem: its identity's key


def draw_kind(folder: str) -> str | None:
    """Which draw :func:`read_draw` reads from ``folder``: "pool" (pool.jsonl and pool.json,
    first) or "validation" (validation.jsonl and validation.json); None if neither."""
    for stem in _DRAW_KINDS:
        if all(os.path.isfile(os.path.join(folder, f"{stem}.{x}")) for x in ("jsonl", "json")):
            return stem
    return None


def read_draw(folder: str, flag: str) -> tuple[list[dict], Population]:
    """A draw's records and the population its people were drawn from, from a pool folder
    (pool.jsonl, and pool.json's proposal) or a validation folder (validation.jsonl, and
    validation.json's population); ``flag`` names the folder in the one-line error."""
    from telescale.runner import load_records

    stem = draw_kind(folder)
    if stem is not None:
        key = _DRAW_KINDS[stem]
        records, identity = (os.path.join(folder, f"{stem}.{x}") for x in ("jsonl", "json"))
        try:
            with open(identity) as f:
                population = Population.from_dict(json.load(f)[key])
        except (OSError, ValueError, KeyError, TypeError):
            raise ConfigError(
                f"{identity} is invalid: expected a {stem} identity with its {key}"
            ) from None
        return load_records(records), population
    raise ConfigError(
        f"{flag} {folder!r} is invalid: expected a folder with pool.jsonl and pool.json, or "
        "validation.jsonl and validation.json"
    )


def validation_folder(config: CalibrationConfig, population: Population, out_dir: str):
    """A validation draw's result folder: ``validation.json`` (the draw and the population) and
    ``validation.jsonl``."""
    from telescale.runner import ResultFolder

    return ResultFolder(
        out_dir,
        identity_file="validation.json",
        identity={"validation": asdict(config), "population": population.to_dict()},
        records_file="validation.jsonl",
        what="validation draw",
        flag="--out",
    )


def run_validation(
    config: CalibrationConfig,
    population: Population,
    out_dir: str,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int, dict], None] | None = None,
) -> list[dict]:
    """Run (or resume) a fresh draw of ``config.participants`` people from ``population`` in the
    six constant-scale conditions, the pool's design; return its records."""
    from telescale.study import run_spec

    return validation_folder(config, population, out_dir).run(
        run_spec,
        pool_specs(config, population, label="validation"),
        config.time_limit,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
    )


DELAY_KINDS = ("drop_ring", "stretch_handoff", "stretch_on_peg")


def validate(records: list[dict], population: Population) -> dict:
    """The issue's must-holds on a validation draw: each cell's mean error and time within 25 %
    of the paper's (or its standard error, sd / sqrt(17), where wider); the fit's prediction
    (``population.meta["predicted"]``) within 15 % of the draw's mean (or two of its standard
    errors); ring drops and a stretch in the 750 ms cells; a 750/0 ms error ratio >= 2 at
    c = 0.2. Diverged trials are left out."""

    predicted = population.meta.get("predicted", {})
    cells, checks = {}, {}
    for scenario, delay in CONDITIONS:
        name = f"{scenario} {delay:g} ms"
        cell = [r for r in records if r["scenario"] == scenario and r["delay_ms"] == delay]
        rs = [r for r in cell if r["status"] != "diverged"]
        row: dict = {"n": len(rs), "diverged": len(cell) - len(rs)}
        for metric, key in METRICS:
            y = np.array([r[key] for r in rs], dtype=float)
            mean = float(y.mean()) if len(y) else math.nan
            sd = float(y.std(ddof=1)) if len(y) > 1 else math.nan
            se = sd / math.sqrt(len(y)) if len(y) > 1 else math.nan
            p_mean, p_sd = PAPER[delay][scenario][metric]
            p_band = paper_band(p_mean, p_sd)
            pred = predicted.get(name, {}).get(metric)
            f_band = float(fit_band(mean, se)) if len(y) > 1 else math.nan
            row[metric] = {
                "mean": mean,
                "sd": sd,
                "se": se,
                "paper": [p_mean, p_sd],
                "paper_band": p_band,
                "near_paper": bool(abs(mean - p_mean) <= p_band),
                "predicted": None if pred is None else pred[0],
                "fit_band": f_band,
                "fit_holds": None if pred is None else bool(abs(pred[0] - mean) <= f_band),
            }
        row["kinds"] = {
            k: int(sum(r["counts"].get(k, 0) for r in rs)) for k in (*DELAY_KINDS, "touch_ground")
        }
        cells[name] = row
    late = [cells[f"{s} 750 ms"]["kinds"] for s, d in CONDITIONS if d == 750.0]
    drops = sum(k["drop_ring"] for k in late)
    stretches = sum(k["stretch_handoff"] + k["stretch_on_peg"] for k in late)
    e0, e750 = cells["c=0.2 0 ms"]["error"]["mean"], cells["c=0.2 750 ms"]["error"]["mean"]
    ratio = e750 / e0 if e0 > 0 else math.inf
    checks["cells near the paper"] = all(
        c[m]["near_paper"] for c in cells.values() for m, _ in METRICS
    )
    checks["fit predicts the draw"] = bool(predicted) and all(
        c[m]["fit_holds"] for c in cells.values() for m, _ in METRICS
    )
    checks["ring drops at 750 ms"] = drops > 0
    checks["stretches at 750 ms"] = stretches > 0
    checks["c=0.2 750/0 ms error ratio >= 2"] = bool(ratio >= RATIO_FLOOR)
    participants = len({r["participant"] for r in records})
    return {
        "participants": participants,
        "trials": len(records),
        "cells": cells,
        "drops_750": drops,
        "stretches_750": stretches,
        "ratio_c02": ratio,
        "checks": checks,
    }


def paper_replica_chance(
    participants: int, draws: int = 20000, seed: int = 0, sd_scale: float = 1.0
) -> dict:
    """How often a draw of ``participants`` people who behave exactly as the paper's would meet
    the near-the-paper must-hold: each cell's mean error and time drawn from a gamma with the
    paper's mean and sd (times ``sd_scale``), cells independent, ``draws`` simulated draws.
    Returns each cell's chance (keys "c=0.2 750 ms error", ...), "all cells" and "all cells and
    the ratio" (the c = 0.2 750/0 ms error ratio >= 2 as well): the power of the must-hold for a
    population that is right, the yardstick for reading a validation draw's misses."""

    require(participants >= 2, "participants", participants, "an integer >= 2")
    require(draws >= 1, "draws", draws, "an integer >= 1")
    require(sd_scale > 0, "sd_scale", sd_scale, "a number > 0")
    rng = np.random.default_rng(seed)
    out: dict = {}
    means: dict = {}
    every = np.ones(draws, dtype=bool)
    for scenario, delay in CONDITIONS:
        for metric, _ in METRICS:
            p_mean, p_sd = PAPER[delay][scenario][metric]
            sd = p_sd * sd_scale
            # a gamma's mean is shape x scale, its variance shape x scale^2; the mean of n draws
            # is a gamma of n x shape (the sum) divided by n
            shape, scale = (p_mean / sd) ** 2, sd**2 / p_mean
            m = rng.gamma(participants * shape, scale, size=draws) / participants
            near = np.abs(m - p_mean) <= paper_band(p_mean, p_sd)
            name = f"{scenario} {delay:g} ms {metric}"
            out[name], means[name] = float(near.mean()), m
            every &= near
    ratio = means["c=0.2 750 ms error"] / means["c=0.2 0 ms error"]
    out["all cells"] = float(every.mean())
    out["all cells and the ratio"] = float((every & (ratio >= RATIO_FLOOR)).mean())
    return out


def write_validation_report(report: dict, records: list[dict], out_dir: str) -> str:
    """validation.md: the draw's cells beside the paper's and the fit's predictions, the
    must-holds, the delay error kinds and the scale each reading of Eq. 5 gives these hands."""
    from telescale.hands import scale_by_reading_lines
    from telescale.io import atomic_path

    def mark(ok) -> str:
        return "-" if ok is None else ("yes" if ok else "**no**")

    lines = [
        "# Validation draw",
        "",
        f"{report['participants']} participants drawn afresh from the fitted population (not the "
        f"pool), each in the six constant-scale conditions: {report['trials']} trials. Diverged "
        "trials are left out of every statistic.",
        "",
        "| condition | metric | draw mean ± sd (n) | paper | within 25 % / SE | fit's prediction "
        "| within 15 % / 2 SE |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, c in report["cells"].items():
        for metric, _ in METRICS:
            m = c[metric]
            pred = "-" if m["predicted"] is None else f"{m['predicted']:.3g}"
            lines.append(
                f"| {name} | {metric} | {m['mean']:.3g} ± {m['sd']:.3g} ({c['n']}) | "
                f"{m['paper'][0]:.3g} ± {m['paper'][1]:.3g} | {mark(m['near_paper'])} | {pred} | "
                f"{mark(m['fit_holds'])} |"
            )
    lines += [
        "",
        "Error kinds summed over each cell's trials:",
        "",
        "| condition | "
        + " | ".join(k.replace("_", " ") for k in (*DELAY_KINDS, "touch_ground"))
        + " |",
        "|---|" + "---|" * (len(DELAY_KINDS) + 1),
    ]
    for name, c in report["cells"].items():
        lines.append(f"| {name} | " + " | ".join(str(v) for v in c["kinds"].values()) + " |")
    lines += [
        "",
        "## Must hold",
        "",
        *(f"- {k}: {mark(v)}" for k, v in report["checks"].items()),
        f"- (ring drops {report['drops_750']} and stretches {report['stretches_750']} in the 750 ms "
        f"cells; c = 0.2 750/0 ms error ratio {report['ratio_c02']:.2f}, paper {PAPER_RATIO_C02})",
        "",
        *scale_by_reading_lines(records, "this draw's trials"),
    ]
    path = os.path.join(out_dir, "validation.md")
    with atomic_path(path, ".md") as tmp, open(tmp, "w") as f:
        f.write("\n".join(lines))
    return path
