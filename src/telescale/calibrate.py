"""Calibrating the participant population on the paper's constant-scale conditions.

1. **Pool.** ``participants`` people are drawn from the broad :data:`~telescale.population.PROPOSAL`
   population. Each runs the six constant-scale conditions of Tables 2 and 3 (c = 0.3, 0.2, 0.1 at
   0 and 750 ms) as full physics trials, with the feel error a study participant would have after
   the protocol's practice. Records go to ``pool.jsonl`` one line at a time (resumable, like a
   study). Validation draws (fresh people from a fitted population, same design) may join it.
2. **Fit.** The centres (median or mean) of the :data:`~telescale.population.FITTED` distributions
   are chosen to bring the population's mean error and time in each of the six conditions to the
   paper's, in units of the paper's standard error (sd / sqrt(17)); the standard deviations enter
   with a quarter of the weight; a weak prior keeps unidentified directions at the starting values
   and the fit may not leave 1.5 proposal sigmas. Two ways to say what a population would do:

   - **Reweighting** (:func:`fit_reweighted`, the default). Every simulated person, from whichever
     draw, is read as a sample of the mixture of the draws' populations (multiple importance
     sampling, balance heuristic); a candidate population's cell means and sds are the
     self-normalised importance-weighted ones. No model stands between parameters and outcomes,
     so the prediction is unbiased up to the self-normalisation; its noise is the effective
     sample size (Kish), which the fit keeps at ``min_ess`` or more, and every prediction carries
     its standard error.
   - **Surrogate** (:func:`fit_population`). Per condition, ridge regressions of log(1 + weighted
     error) and log(time) on the standardised parameters (linear and square terms; leave-one-out
     R^2 reported), averaged over 3,000 common-random-number draws of the population with the
     residuals resampled. Kept for comparison: on this operator its error models explain little
     (R^2 < 0.4) and it did not predict its validation draws.

Positional and velocity scaling never enter: they are the study's predictions.
"""

from __future__ import annotations

import functools
import json
import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from telescale.errors import ConfigError, require
from telescale.memo import Memo
from telescale.operator.synthetic import Participant
from telescale.population import (
    CREEP,
    FIT_START,
    FITTED,
    LATER_GROUPS,
    LATER_STARTS,
    PERCEPTION,
    PROPOSAL,
    TWIST,
    Population,
)

__all__ = [
    "CONDITIONS",
    "CalibrationConfig",
    "combine",
    "cross_check",
    "draw_check",
    "field_effects",
    "fit_population",
    "fit_reweighted",
    "log_density",
    "FitFamily",
    "PLAIN_FAMILY",
    "Reweighted",
    "fit_family",
    "pool_folder",
    "draw_kind",
    "read_draw",
    "pool_specs",
    "run_pool",
    "run_validation",
    "validate",
    "validation_folder",
    "write_validation_report",
]

_DEFAULTS = Participant().to_dict()  # what a record from before a field existed had

CONDITIONS = (
    ("c=0.3", 0.0),
    ("c=0.2", 0.0),
    ("c=0.1", 0.0),
    ("c=0.3", 750.0),
    ("c=0.2", 750.0),
    ("c=0.1", 750.0),
)
METRICS = (("error", "weighted_error"), ("time", "time_s"))


@dataclass(frozen=True, kw_only=True)
class CalibrationConfig:
    """The calibration pool.

    Attributes:
        participants: pool size (people drawn from the proposal population).
        seed: pool seed.
        time_limit: simulated seconds per trial.
        feel_error_scale: the practice-decayed share of the study's feel error a pool trial keeps
            (exp(-(practice_s + scenario_practice_s) / tau_learn) with the study defaults).
    """

    participants: int = 36
    seed: int = 0
    time_limit: float = 300.0
    feel_sigma: float = 0.25
    feel_error_scale: float = math.exp(-120.0 / 60.0)

    def __post_init__(self) -> None:
        require(
            isinstance(self.participants, int) and self.participants >= 8,
            "participants",
            self.participants,
            "an integer >= 8 (the surrogate needs a pool)",
        )
        require(isinstance(self.seed, int) and self.seed >= 0, "seed", self.seed, "an integer >= 0")
        require(self.time_limit > 0, "time_limit", self.time_limit, "> 0")


def pool_specs(config: CalibrationConfig, population: Population = PROPOSAL, label: str = "pool"):
    """The pool's trials: every participant (drawn from ``population``, by default the proposal)
    in every constant-scale condition. A validation draw is the same design from the fitted
    population with another seed."""
    from telescale.study import TrialSpec

    specs = []
    for i, ss in enumerate(np.random.SeedSequence(config.seed).spawn(config.participants)):
        rng = np.random.default_rng(ss)
        person = population.sample(rng)
        feel = float(np.clip(rng.normal(0.0, config.feel_sigma), -0.6, 1.5))
        params = {**person.to_dict(), "feel_error": feel * config.feel_error_scale}
        for k, (scenario, delay) in enumerate(CONDITIONS):
            seed = int(rng.integers(0, 2**31 - 1))
            specs.append(TrialSpec(i, delay, k, scenario, label, seed, params))
    return specs


def pool_folder(config: CalibrationConfig, out_dir: str, proposal: Population = PROPOSAL):
    """The pool's result folder: ``pool.json`` and ``pool.jsonl``; ``proposal``, the population
    its people are drawn from, is part of its identity."""
    from telescale.runner import ResultFolder

    # Participant i is the same whatever the pool size (SeedSequence.spawn), so a pool may grow or
    # be fitted on its first participants: the size is not part of the pool's identity.
    want = {"calibration": asdict(config), "proposal": proposal.to_dict()}
    want["calibration"].pop("participants")

    def same(have: dict, want: dict) -> bool:
        cal = have.get("calibration")
        if not isinstance(cal, dict):
            return False
        have = {**have, "calibration": {k: v for k, v in cal.items() if k != "participants"}}
        return have == want

    return ResultFolder(
        out_dir,
        identity_file="pool.json",
        identity=want,
        records_file="pool.jsonl",
        what="pool",
        flag="--pool",
        same=same,
    )


def run_pool(
    config: CalibrationConfig,
    out_dir: str,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int, dict], None] | None = None,
    proposal: Population = PROPOSAL,
) -> list[dict]:
    """Run (or resume) the pool, drawn from ``proposal``, into out_dir/pool.jsonl and return its
    records."""
    from telescale.study import run_spec

    records = pool_folder(config, out_dir, proposal).run(
        run_spec,
        pool_specs(config, proposal),
        config.time_limit,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        check_specs=False,  # a pool may hold more participants than this fit uses
    )
    return [r for r in records if r["participant"] < config.participants]


def combine(*sources: list[dict]) -> list[dict]:
    """Records of several draws (the pool, earlier validation draws) as one pool for the fit:
    each source's participants renumbered after the previous sources', so that two people never
    share a number. The alternation the fidelity issue allows: a validation draw that the fit
    failed to predict joins the pool, the fit is redone, and a fresh draw validates it."""
    out, base = [], 0
    for records in sources:
        ids = sorted({r["participant"] for r in records})
        new = {p: base + i for i, p in enumerate(ids)}
        out += [{**r, "participant": new[r["participant"]]} for r in records]
        base += len(ids)
    return out


def _complete_people(records: list[dict]) -> tuple[dict[int, dict], list[int]]:
    """Each participant's records by (scenario, delay), diverged trials left out, and the
    participants with every constant-scale cell (sorted)."""
    by_person: dict[int, dict] = {}
    for r in records:
        if r.get("status") != "diverged":
            by_person.setdefault(r["participant"], {})[(r["scenario"], r["delay_ms"])] = r
    people = sorted(p for p, cells in by_person.items() if len(cells) == len(CONDITIONS))
    return by_person, people


def field_effects(records: list[dict], population: Population, fields: list[str]) -> dict:
    """What the drawn fields did in a draw: each constant-scale cell's metric regressed (least
    squares) on the fields, each on its drawing scale (log for a lognormal, logit for a beta)
    and standardised within the draw, so a coefficient is the change per standard deviation of
    the field among these people, with its standard error. A field some people have at exactly
    0 (a distribution with a ``zero`` share) is two columns: ``field:zero``, the change for being
    at 0 rather than above it, and ``field``, per sd among those above 0. Also each cell's mean
    in the halves below and above every field's median (for a field with people at 0: at 0 and
    above 0). Only complete people (all six cells, none diverged) count. An association within
    one draw, not a fit: fields drawn independently make it a controlled comparison, and its
    noise is the standard error."""
    for k in fields:
        require(k in population.dists, "field", k, f"one of the fields drawn: {population.order}")
    by_person, people = _complete_people(records)
    n = len(people)
    columns, cols, lower, at_zero = [], [], {}, []
    for k in fields:
        v = np.array(
            [next(iter(by_person[p].values()))["participant_params"][k] for p in people], float
        )
        kind = population.dists[k].kind
        at0 = (v == 0.0) if kind != "normal" else np.zeros(n, bool)
        s = np.where(at0, 0.5, v)  # any value inside the support; replaced below
        logs = _logs(kind, s)
        s = logs[0] - logs[1] if kind == "beta" else logs[0]
        if at0.any():
            require((~at0).sum() >= 3, "field", k, "a field with at least 3 people above 0 to read")
            above = s[~at0]
            z = (s - above.mean()) / max(float(above.std(ddof=1)), 1e-12)
            columns += [k + _ZERO, k]
            cols += [at0.astype(float), np.where(at0, 0.0, z)]
            lower[k] = at0
            at_zero.append(k)
        else:
            columns.append(k)
            cols.append((s - s.mean()) / max(float(s.std(ddof=1)), 1e-12))
            lower[k] = s <= np.median(s)
    require(n >= len(columns) + 3, "people", n, f">= {len(columns) + 3} complete participants")
    design = np.column_stack([np.ones(n), *cols])
    cov = np.linalg.pinv(design.T @ design)
    cells = {}
    for c, d in CONDITIONS:
        for m, key in METRICS:
            y = np.array([float(by_person[p][(c, d)][key]) for p in people])
            beta = cov @ design.T @ y
            resid = y - design @ beta
            s2 = float(resid @ resid) / max(n - design.shape[1], 1)
            se = np.sqrt(np.diag(cov) * s2)
            cells[f"{c} {d:g} ms {m}"] = {
                "mean": float(y.mean()),
                "effects": {
                    k: (float(beta[j + 1]), float(se[j + 1])) for j, k in enumerate(columns)
                },
                "halves": {
                    k: (float(y[low].mean()), float(y[~low].mean())) for k, low in lower.items()
                },
            }
    return {
        "people": n,
        "fields": list(fields),
        "columns": columns,
        "at_zero": at_zero,
        "cells": cells,
    }


# -- the fit's units (both fits) and the surrogate -------------------------------------------------


# The fit's standardised units: the broad proposal's distributions, and for the perception noise
# the wrists' drift and the creep, which that proposal does not draw, a lognormal as broad about
# FIT_START's medians (z = +-1.5: a fifth to 4.5 times the median); for the later fields the
# same about LATER_STARTS (a beta's with concentration 1: z = +-1.5 spans means 0.11-0.89).
_LATER = PERCEPTION + TWIST + CREEP
_BOX = {
    **PROPOSAL.dists,
    **{k: replace(FIT_START.dists[k], b=1.0) for k in _LATER},
    **{k: replace(d, b=1.0) for k, d in LATER_STARTS.items()},
}
# The surrogate fits the centres it can regress on: the committed pool fixes the perception noise
# and has no wrist drift or creep.
SURROGATE_FITTED = tuple(k for k in FITTED if k not in _LATER)


def _to_z(name: str, values: np.ndarray) -> np.ndarray:
    """A parameter on the fit's standardised scale (log for lognormal, logit for beta)."""
    d = _BOX[name]
    if d.kind == "lognormal":
        return (np.log(values) - math.log(d.a)) / d.b
    if d.kind == "beta":
        v = np.clip(values, 1e-4, 1 - 1e-4)
        return (np.log(v / (1 - v)) - math.log(d.a / (1 - d.a))) / _logit_unit(d)
    return (values - d.a) / d.b


def _logit_unit(d) -> float:
    """One standardised unit of a beta parameter on the logit scale: four proposal standard
    deviations, so that z is comparable with the other kinds'."""
    return math.sqrt(d.a * (1 - d.a) / (d.b + 1)) * 4.0


def _features(z: np.ndarray, squares: bool = True) -> np.ndarray:
    parts = [np.ones((len(z), 1)), z] + ([z**2] if squares else [])
    return np.concatenate(parts, axis=1)


@dataclass
class _Ridge:
    coef: np.ndarray
    resid: np.ndarray
    cv_r2: float
    squares: bool
    alpha: float

    def predict(self, z: np.ndarray) -> np.ndarray:
        return _features(z, self.squares) @ self.coef


def _ridge(
    z: np.ndarray, y: np.ndarray, alphas=(0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0)
) -> _Ridge:
    """Ridge regression, linear or linear-and-square terms, its penalty and terms chosen by
    leave-one-out error (closed form through the hat matrix); the intercept is not penalised.
    Where the parameters explain nothing, the largest penalty wins and the surrogate is about
    the pool's mean: the fit then cannot move that outcome, which is the honest answer."""
    ss = float(np.sum((y - y.mean()) ** 2))
    best = None
    for squares in (False, True):
        x = _features(z, squares)
        for alpha in alphas:
            pen = alpha * np.eye(x.shape[1])
            pen[0, 0] = 0.0
            inv = np.linalg.inv(x.T @ x + pen)
            coef = inv @ x.T @ y
            hat = np.einsum("ij,jk,ik->i", x, inv, x)
            resid = y - x @ coef
            loo = float(np.sum((resid / (1.0 - hat)) ** 2))
            if best is None or loo < best[0]:
                best = (loo, coef, resid, squares, alpha)
    loo, coef, resid, squares, alpha = best
    return _Ridge(coef, resid, 1.0 - loo / ss if ss > 0 else math.nan, squares, alpha)


def _pool_table(records: list[dict]) -> tuple[np.ndarray, dict]:
    """Participants' standardised parameters and per-condition outcomes (complete people only)."""
    by_person: dict[int, dict] = {}
    for r in records:
        if r.get("status") == "diverged":
            continue
        by_person.setdefault(r["participant"], {})[(r["scenario"], r["delay_ms"])] = r
    people = sorted(p for p, cells in by_person.items() if len(cells) == len(CONDITIONS))
    if len(people) < 8:
        raise ConfigError(f"the pool has {len(people)} complete participants: need >= 8")
    params = [next(iter(by_person[p].values()))["participant_params"] for p in people]
    z = np.column_stack([_to_z(k, np.array([q[k] for q in params])) for k in SURROGATE_FITTED])
    outcomes = {
        (c, m): np.array([by_person[p][c][key] for p in people], dtype=float)
        for c in CONDITIONS
        for m, key in METRICS
    }
    return z, outcomes


def _transform(metric: str, y: np.ndarray) -> np.ndarray:
    return np.log1p(y) if metric == "error" else np.log(y)


def _inverse(metric: str, y: np.ndarray) -> np.ndarray:
    return np.expm1(y) if metric == "error" else np.exp(y)


class _Draws:
    """Fixed uniforms (draws, len(SURROGATE_FITTED)) and their quantiles under any population's
    distributions. A beta quantile costs a root search per draw, too slow for every step of the
    fit, so for each beta parameter the quantiles are tabulated once on a fine grid of means (in
    logit, over the fit's whole box) and interpolated: within 1e-5 of the exact quantile."""

    GRID = 481

    def __init__(self, u: np.ndarray) -> None:
        from scipy import special

        self.u = u
        self.normal = special.ndtri(u)  # standard normal quantiles, once
        self._tables: dict[tuple[int, float], tuple[np.ndarray, np.ndarray]] = {}

    def _beta(self, j: int, kappa: float, mean: float) -> np.ndarray:
        from scipy import special

        if (j, kappa) not in self._tables:
            d = _BOX[SURROGATE_FITTED[j]]
            mid, half = math.log(d.a / (1 - d.a)), 2.0 * _logit_unit(d)  # beyond the 1.5 box
            logits = np.linspace(mid - half, mid + half, self.GRID)
            means = 1.0 / (1.0 + np.exp(-logits))
            rows = np.array(
                [special.betaincinv(m * kappa, (1 - m) * kappa, self.u[:, j]) for m in means]
            )
            self._tables[j, kappa] = (logits, rows)
        logits, rows = self._tables[j, kappa]
        x = math.log(mean / (1 - mean))
        if not logits[0] <= x <= logits[-1]:  # outside the tabulated box: exact
            return special.betaincinv(mean * kappa, (1 - mean) * kappa, self.u[:, j])
        k = min(int((x - logits[0]) / (logits[1] - logits[0])), self.GRID - 2)
        w = (x - logits[k]) / (logits[k + 1] - logits[k])
        return rows[k] * (1 - w) + rows[k + 1] * w

    def z(self, pop: Population) -> np.ndarray:
        """Standardised fitted parameters of a population at these draws."""
        cols = []
        for j, k in enumerate(SURROGATE_FITTED):
            d = pop.dists[k]
            if d.kind == "lognormal":
                v = d.a * np.exp(d.b * self.normal[:, j])
            elif d.kind == "beta":
                v = self._beta(j, d.b, d.a)
            else:
                v = np.clip(d.a + d.b * self.normal[:, j], d.lo, d.hi)
            cols.append(_to_z(k, v))
        return np.column_stack(cols)


def predict_population(
    models: dict, pop: Population, u: np.ndarray | _Draws, ridx: np.ndarray
) -> dict:
    """Predicted mean and sd of each condition's metrics for a population, at fixed uniforms u
    (draws, len(SURROGATE_FITTED))."""
    z = (u if isinstance(u, _Draws) else _Draws(u)).z(pop)
    out = {}
    for (c, m), model in models.items():
        base = model.predict(z)
        r = model.resid[ridx % len(model.resid)]
        y = _inverse(m, base + r)
        out[(c, m)] = (float(np.mean(y)), float(np.std(y, ddof=1)))
    return out


def _centre_z(k: str, centre: float) -> float:
    return float(_to_z(k, np.array([centre]))[0])


def _from_centre_z(k: str, zc: float) -> float:
    kind, x, y = _centre_scale(k)
    if kind == "lognormal":
        return float(x * math.exp(zc * y))
    if kind == "beta":
        logit = zc * x + y
        return float(1.0 / (1.0 + math.exp(-logit)))
    return float(x + zc * y)


@functools.cache
def _centre_scale(k: str) -> tuple[str, float, float]:
    """What :func:`_from_centre_z` needs of field ``k``'s box, worked out once: (kind, median,
    sigma) of a lognormal, (kind, logit unit, logit of the mean) of a beta, (kind, mean, sd)."""
    d = _BOX[k]
    if d.kind == "beta":
        return d.kind, _logit_unit(d), math.log(d.a / (1 - d.a))
    return d.kind, d.a, d.b


def _paper_loss(pred: dict) -> float:
    """Squared distance of predicted (mean, sd, ...) per cell from the paper's, in units of its
    standard errors (the sd's with a quarter of the weight)."""
    from telescale.study import PAPER

    n_paper = 17
    total = 0.0
    for (cond, metric), v in pred.items():
        mean, sd = v[0], v[1]
        p_mean, p_sd = PAPER[cond[1]][cond[0]][metric]
        se = p_sd / math.sqrt(n_paper)
        se_sd = p_sd / math.sqrt(2 * (n_paper - 1))
        total += ((mean - p_mean) / se) ** 2 + 0.25 * ((sd - p_sd) / se_sd) ** 2
    return total


def paper_band(p_mean: float, p_sd: float) -> float:
    """How near a cell's mean must come to the paper's: 25 % of its mean, or its standard error
    (sd / sqrt(17)) where that is wider (the issue's must-hold)."""
    return max(0.25 * p_mean, p_sd / math.sqrt(17))


PAPER_RATIO_C02 = 2.95  # the paper's c = 0.2 750/0 ms error ratio (Tables 2, 3: 13.2 / 4.47)
RATIO_FLOOR = 2.0  # the must-hold on it


def _band_loss(pred: dict) -> float:
    """Distance of predicted cells from the paper's in units of each cell's acceptance band
    (:func:`paper_band`), steeper once past three quarters of it, so that every cell counts as
    much as the must-hold counts it; plus the c = 0.2 750/0 ms error ratio in units of a quarter
    of the paper's, steeper below ``RATIO_FLOOR`` + 0.3; plus the sds, a quarter weight on
    their relative error (the studies' tests lean on them; no must-hold does)."""
    total = 0.0
    for cell, v in pred.items():
        p_mean, p_sd, band = _paper_cell(cell)
        x = abs(v[0] - p_mean) / band
        total += x**2 + 10.0 * max(0.0, x - 0.75) ** 2 + 0.25 * ((v[1] - p_sd) / p_sd) ** 2
    e0 = pred[(("c=0.2", 0.0), "error")][0]
    ratio = pred[(("c=0.2", 750.0), "error")][0] / max(e0, 1e-9)
    total += ((ratio - PAPER_RATIO_C02) / (0.25 * PAPER_RATIO_C02)) ** 2
    return total + 10.0 * max(0.0, RATIO_FLOOR + 0.3 - ratio) ** 2


@functools.cache
def _paper_cell(cell: tuple) -> tuple[float, float, float]:
    """The paper's mean, sd and acceptance band (:func:`paper_band`) of a cell ((scenario,
    delay), metric), looked up once: the band loss runs per fit step."""
    from telescale.study import PAPER

    (scenario, delay), metric = cell
    p_mean, p_sd = PAPER[delay][scenario][metric]
    return p_mean, p_sd, paper_band(p_mean, p_sd)


LOSSES = {"band": _band_loss, "se": _paper_loss}
_LOSS_WORDS = {
    "band": "squared distances in each cell's acceptance band, the c = 0.2 ratio, the sds",
    "se": "squared standard errors",
}


DRAW_PEOPLE = 51  # the validation rounds' draw size since round 10


def _draw_var(sd: float, se: float, people: int) -> float:
    """The variance of a fresh draw's mean of ``people`` about a prediction with standard error
    ``se`` and the people's spread ``sd``: se^2 + sd^2 / people."""
    require(people >= 1, "people", people, ">= 1")
    return se**2 + sd**2 / people


def draw_chance(
    mean: float, sd: float, se: float, p_mean: float, p_sd: float, people: int = DRAW_PEOPLE
) -> float:
    """The chance that a fresh draw of ``people`` lands a cell's mean in its acceptance band
    (:func:`paper_band` about the paper's ``p_mean``), for a prediction ``mean`` with its own
    standard error ``se`` and the people's spread ``sd``: the draw's mean taken as normal about
    the prediction with variance se^2 + sd^2 / people (the central limit; a heavy-tailed cell of
    51 trials is only roughly so). A prediction on its band's edge gives one half."""
    from scipy import special

    band = paper_band(p_mean, p_sd)
    s = math.sqrt(_draw_var(sd, se, people))
    if s == 0:
        return float(abs(mean - p_mean) <= band)
    return float(
        special.ndtr((p_mean + band - mean) / s) - special.ndtr((p_mean - band - mean) / s)
    )


def ratio_chance(
    delayed: tuple, live: tuple, floor: float = RATIO_FLOOR, people: int = DRAW_PEOPLE
) -> float:
    """The chance that a fresh draw of ``people`` gives a c = 0.2 750/0 ms error ratio of at
    least ``floor``, for predictions ``delayed`` and ``live`` of the two cells' (mean, sd, se):
    each draw mean normal about its prediction as in :func:`draw_chance`, the ratio's variance by
    the delta method, (var1 + ratio^2 var0) / m0^2 (the two cells' draw errors taken as
    independent)."""
    from scipy import special

    (m1, sd1, se1), (m0, sd0, se0) = delayed[:3], live[:3]
    var1, var0 = _draw_var(sd1, se1, people), _draw_var(sd0, se0, people)
    if m0 <= 0:
        return 1.0 if m1 > 0 else 0.0
    ratio = m1 / m0
    s = math.sqrt(var1 + ratio**2 * var0) / m0
    if s == 0:
        return float(ratio >= floor)
    return float(special.ndtr((ratio - floor) / s))


def _tables(
    pred: dict,
    start_pred: dict,
    fitted: Population,
    names: tuple[str, ...] = FITTED,
    start: Population = FIT_START,
) -> dict:
    """The report's predicted-beside-paper and centres tables."""
    from telescale.study import PAPER

    return {
        "predicted": {
            f"{c[0]} {c[1]:g} ms {m}": {
                "fitted": [round(v, 2) for v in pred[(c, m)]],
                "starting": [round(v, 2) for v in start_pred[(c, m)]],
                "paper": list(PAPER[c[1]][c[0]][m]),
            }
            for (c, m) in pred
        },
        "centres": {
            k: {"fitted": _value_of(fitted, k), "starting": _value_of(start, k)} for k in names
        },
    }


def fit_population(
    records: list[dict], *, draws: int = 3000, starts: int = 4, seed: int = 0
) -> tuple[Population, dict]:
    """Fit the SURROGATE_FITTED centres of the FIT_START population to the paper; return it and a
    report."""
    from scipy import optimize

    z, outcomes = _pool_table(records)
    models = {k: _ridge(z, _transform(k[1], y)) for k, y in outcomes.items()}
    rng = np.random.default_rng(seed)
    names = SURROGATE_FITTED
    u = _Draws(rng.uniform(1e-6, 1 - 1e-6, size=(draws, len(names))))
    ridx = rng.integers(0, 1 << 30, size=draws)
    family = FitFamily(FIT_START, names)
    population, z0 = family.at, family.z0()

    def loss(zc: np.ndarray) -> float:
        if np.any(np.abs(zc) > 1.5):
            return 1e6 + 1e3 * float(np.sum(np.maximum(np.abs(zc) - 1.5, 0) ** 2))
        pred = predict_population(models, population(zc), u, ridx)
        return _paper_loss(pred) + float(np.sum(((zc - z0) / 1.0) ** 2))

    inits = [z0] + [np.clip(rng.normal(0, 0.7, len(names)), -1.4, 1.4) for _ in range(starts - 1)]
    best = None
    for s in inits:
        res = optimize.minimize(
            loss, s, method="Nelder-Mead", options={"maxiter": 4000, "xatol": 1e-3, "fatol": 1e-3}
        )
        if best is None or res.fun < best.fun:
            best = res
    assert best is not None
    fitted = population(best.x)
    pred = predict_population(models, fitted, u, ridx)
    fitted = Population(
        "fitted",
        fitted.dists,
        fitted.fixed,
        {
            "method": "telescale.calibrate (surrogate fit on a simulated pool)",
            "fitted_on": [f"{c} {d:g} ms" for c, d in CONDITIONS],
            "pool_participants": int(len(z)),
            "pool_trials": len(records),
            "loss": round(float(best.fun), 3),
            # What the fit predicts for each condition, kept with the population so that a
            # validation draw can be held to it (scripts/validate_population.py).
            "predicted": {
                f"{c} {d:g} ms": {m: [round(v, 3) for v in pred[((c, d), m)]] for m, _ in METRICS}
                for c, d in CONDITIONS
            },
        },
    )
    start_pred = predict_population(models, FIT_START, u, ridx)
    report = {
        "loss": float(best.fun),
        "pool_participants": int(len(z)),
        "cv_r2": {f"{c[0]} {c[1]:g} ms {m}": round(mod.cv_r2, 3) for (c, m), mod in models.items()},
        **_tables(pred, start_pred, fitted, names),
    }
    return fitted, report


# -- the reweighted fit ----------------------------------------------------------------------------


_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
_LATER_FIELDS = tuple(k for group in LATER_GROUPS for k in group)


def _logs(kind: str, x: np.ndarray) -> tuple[np.ndarray, ...]:
    """What :func:`log_density` takes of one field's values for a distribution of ``kind``: log x
    (lognormal), log x and log(1 - x) of x clipped into (0, 1) (beta), or x itself (normal)."""
    x = np.asarray(x, dtype=float)
    if kind == "lognormal":
        with np.errstate(divide="ignore"):  # a person at 0: handled by log_density's zero mask
            return (np.log(x),)
    if kind == "beta":
        x = np.clip(x, 1e-12, 1 - 1e-12)
        return np.log(x), np.log1p(-x)
    return (x,)


def log_density(
    pop: Population, params: dict[str, np.ndarray], logs: dict | None = None
) -> np.ndarray:
    """Log density of participants' drawn parameters (arrays by name) under ``pop``: the sum over
    the fields it draws. A clipped normal is taken as its normal density (its clipped mass, at
    bounds many sds out, is never hit by the fields the fit moves). Closed forms, no scipy.stats:
    the fit evaluates this some 10^6 times, so ``logs`` (a dict, filled here) keeps each field's
    :func:`_logs` by (field, kind) for the next call on the same ``params``: the same numbers,
    computed once.

    The later fields (``LATER_GROUPS``) are measured against a point mass at 0 as well as length:
    a person at 0 has density ``zero`` under a distribution with that share at 0 (and none under
    one without), a person not at 0 has ``1 - zero`` times the continuous density, and a
    population that does not draw such a field has all its people at 0 (density 1 there, none
    elsewhere). So draws from before a field existed and draws of it are one mixture."""
    from scipy import special

    out = np.zeros(len(np.asarray(params[pop.order[0]])))
    for k in pop.order:
        d = pop.dists[k]
        t = logs.get((k, d.kind)) if logs is not None else None
        if t is None:
            t = _logs(d.kind, params[k])
            if logs is not None:
                logs[(k, d.kind)] = t
        if k in _LATER_FIELDS:
            term = _add_log_density(np.zeros_like(out), d, t, special)
            out += _with_zeros(term, _zeros(params, k, logs), d.zero)
        else:
            out = _add_log_density(out, d, t, special)
    for k in _LATER_FIELDS:
        if k in params and k not in pop.dists:
            out = np.where(_zeros(params, k, logs), out, -np.inf)
    return out


def _zeros(params: dict, k: str, logs: dict | None) -> np.ndarray:
    """Which people have field ``k`` at exactly 0 (kept in ``logs`` like the logs)."""
    z = logs.get((k, "zero")) if logs is not None else None
    if z is None:
        z = np.asarray(params[k]) == 0.0
        if logs is not None:
            logs[(k, "zero")] = z
    return z


def _add_log_density(out: np.ndarray, d, t: tuple, special) -> np.ndarray:
    """``out`` plus the continuous log density of ``d`` at the logs ``t`` (in place)."""
    a = math.log(d.a) if d.kind == "lognormal" else d.a
    out += _density_terms(d.kind, t, a, d.b, math.log(d.b), special)
    return out


def _density_terms(kind: str, t: tuple, a, b, log_b, special) -> np.ndarray:
    """The continuous log density of a ``kind`` at the logs ``t`` (:func:`_logs`), with
    parameters ``a`` (log of the median for a lognormal), ``b`` and log ``b``: scalars, or
    columns for a stack of fields' rows. Elementwise, so a row's bits are the same either way."""
    # A person at 0 in a later field (log 0 = -inf) may give nan here: _with_zeros replaces it.
    if kind == "lognormal":
        (lx,) = t
        with np.errstate(invalid="ignore"):
            e = lx + log_b + _HALF_LOG_2PI
            e += 0.5 * ((lx - a) / b) ** 2
        return np.negative(e)
    if kind == "beta":
        lx, l1x = t
        p, q = a * b, (1.0 - a) * b
        with np.errstate(invalid="ignore"):  # (p - 1) * -inf at p = 1
            return (p - 1.0) * lx + (q - 1.0) * l1x - special.betaln(p, q)
    (x,) = t
    return np.negative((log_b + _HALF_LOG_2PI) + 0.5 * ((x - a) / b) ** 2)


def _with_zeros(term: np.ndarray, at_0: np.ndarray, zero: float) -> np.ndarray:
    """A later field's log density term with its share ``zero`` of people at 0: ``zero`` for
    each person at 0, ``1 - zero`` times the continuous density for the others (with no share,
    a person at 0 has none)."""
    if zero > 0.0:
        return np.where(at_0, math.log(zero), term + math.log1p(-zero))
    if at_0.any():
        return np.where(at_0, -np.inf, term)
    return term


class _FamilyDensity:
    """:func:`log_density` of fixed people under ``family.at(zc)``, as a function of zc: the same
    operations on the same numbers in the same order, so the same bits (tests/test_calibrate.py),
    with each kind's fields stacked into one matrix instead of a Population of validated Dists
    and a numpy call per field and step, and only the rows of fields that moved since the last
    call recomputed. A reweighted fit evaluates it some 10^5 times per search, most of them in
    Powell's line searches along one field; building the population and the per-field calls
    were most of each evaluation."""

    def __init__(self, family: FitFamily, params: dict[str, np.ndarray]) -> None:
        start = family.start
        if set(params) != set(start.order):  # as Reweighted keeps them: the family's fields
            raise ValueError(f"params {sorted(params)} are not the fields of {start.name!r}")
        self.family = family
        self.order = start.order
        dists = [start.dists[k] for k in self.order]
        self.n = len(np.asarray(params[self.order[0]]))
        self.where = {k: j for j, k in enumerate(self.order)}
        self.a0 = [d.a for d in dists]
        self.zero0 = [d.zero for d in dists]
        self.rows = {
            kind: [j for j, d in enumerate(dists) if d.kind == kind]
            for kind in ("lognormal", "beta", "normal")
        }
        logs = {
            kind: [_logs(kind, params[self.order[j]]) for j in js] for kind, js in self.rows.items()
        }
        self.lx = {
            kind: np.array([t[0] for t in ts]).reshape(len(ts), self.n) for kind, ts in logs.items()
        }
        self.l1x = np.array([t[1] for t in logs["beta"]]).reshape(-1, self.n)
        b = np.array([d.b for d in dists])
        self.b = {kind: b[js][:, None] for kind, js in self.rows.items()}
        self.log_b = {
            kind: np.array([math.log(dists[j].b) for j in js])[:, None]
            for kind, js in self.rows.items()
        }
        self.later = [
            (j, np.asarray(params[k]) == 0.0)
            for j, k in enumerate(self.order)
            if k in _LATER_FIELDS
        ]
        # The last call's (centre, share at 0) per field and its terms: the next call's rows.
        self._key: list[tuple[float, float]] = []
        self._terms: np.ndarray | None = None

    def __call__(self, zc: np.ndarray) -> np.ndarray:
        centres, zeros = self.family.values(zc)
        a, zero = list(self.a0), list(self.zero0)
        for k, v in centres.items():
            a[self.where[k]] = v
        for k, v in zeros.items():
            zero[self.where[k]] = v
        key = list(zip(a, zero, strict=True))
        if self._terms is None:
            self._terms = np.empty((len(self.order), self.n))
            changed = set(range(len(self.order)))
        else:  # a line search moves one direction, often one field: only its row is recomputed
            changed = {
                j for j, (now, was) in enumerate(zip(key, self._key, strict=True)) if now != was
            }
        self._key = key
        for kind, js in self.rows.items():
            pos = [i for i, j in enumerate(js) if j in changed]
            if pos:
                rows = [js[i] for i in pos]
                self._terms[rows] = self._kind_terms(kind, pos, [a[j] for j in rows])
        for j, at_0 in self.later:
            if j in changed:  # log_density's term starts from zeros
                self._terms[j] = _with_zeros(0.0 + self._terms[j], at_0, zero[j])
        return np.add.reduce(self._terms, axis=0)  # row by row, in order, as log_density adds

    def _kind_terms(self, kind: str, pos: list[int], a: list[float]) -> np.ndarray:
        """The signed log-density terms of the rows ``pos`` of one kind (log_density's
        arithmetic, elementwise, so a row's bits do not depend on which others come with it)."""
        from scipy import special

        if kind == "lognormal":
            a = [math.log(v) for v in a]
        t = (self.lx[kind][pos], self.l1x[pos]) if kind == "beta" else (self.lx[kind][pos],)
        b, log_b = self.b[kind][pos], self.log_b[kind][pos]
        return _density_terms(kind, t, np.array(a)[:, None], b, log_b, special)


@dataclass(frozen=True)
class FitFamily:
    """The populations a reweighted fit searches: ``start`` with the centres of ``names`` moved
    (in the fit's standardised units); a name ``"caution:zero"`` moves that distribution's share
    of people at 0 (on the logit scale, :data:`_ZERO_UNIT` per unit)."""

    start: Population
    names: tuple[str, ...]

    @property
    def partial(self) -> tuple[str, ...]:
        """The fields whose share at 0 is fitted: some draws drew them, others did not."""
        return tuple(k.removesuffix(_ZERO) for k in self.names if k.endswith(_ZERO))

    def at(self, zc: np.ndarray) -> Population:
        """``start`` with the centres (and shares at 0) of ``names`` at standardised values zc."""
        centres, zeros = self.values(zc)
        pop = self.start.with_centres(**centres)
        return pop.with_zeros(**zeros) if zeros else pop

    def values(self, zc: np.ndarray) -> tuple[dict[str, float], dict[str, float]]:
        """The centres and the shares at 0, by field, that standardised values zc stand for."""
        centres, zeros = {}, {}
        for k, v in zip(self.names, zc, strict=True):
            if k.endswith(_ZERO):
                zeros[k.removesuffix(_ZERO)] = 1.0 / (1.0 + math.exp(-_ZERO_UNIT * v))
            else:
                centres[k] = _from_centre_z(k, v)
        return centres, zeros

    def z0(self) -> np.ndarray:
        """The starting centres, standardised."""
        return np.array([_z_of(self.start, k) for k in self.names])


_ZERO = ":zero"
_ZERO_UNIT = 2.0  # z = +-1.5 spans shares at 0 of 0.05-0.95


def _value_of(pop: Population, name: str) -> float:
    """A FitFamily name's value in ``pop``: a centre, or a share at 0 (a field it does not draw:
    all at 0)."""
    if name.endswith(_ZERO):
        k = name.removesuffix(_ZERO)
        return pop.dists[k].zero if k in pop.dists else 1.0
    return pop.dists[name].centre()


def _z_of(pop: Population, name: str) -> float:
    """A FitFamily name's value in ``pop``, standardised."""
    value = _value_of(pop, name)
    if name.endswith(_ZERO):
        share = min(max(value, 1e-6), 1.0 - 1e-6)
        return math.log(share / (1.0 - share)) / _ZERO_UNIT
    return _centre_z(name, value)


# Draws without the later fields are fitted without them (every pool before pool 8).
PLAIN_FAMILY = FitFamily(FIT_START, FITTED)


def fit_family(populations: list[Population]) -> FitFamily:
    """The family a fit on draws from ``populations`` searches: FIT_START's, with each group of
    later fields (the post-error slowing, homing by the view: ``LATER_GROUPS``) that any draw
    drew, started at ``LATER_STARTS`` and its centres fitted too. If some draws drew a group and
    others did not (whose people all had it at 0), or a draw had people at 0 in it, the fitted
    population has a share of people at 0 in each of its fields, fitted as well (started at a
    half): a population of people some of whom have the behaviour, which both kinds of draw
    sample (:func:`log_density`)."""
    extra: tuple[str, ...] = ()
    partial: tuple[str, ...] = ()
    dists = dict(FIT_START.dists)
    for group in LATER_GROUPS:
        drawn = [all(k in pop.dists for k in group) for pop in populations]
        if not any(drawn):
            continue
        extra += group
        for k in group:
            dists[k] = LATER_STARTS[k]
            some_at_0 = any(pop.dists[k].zero > 0 for pop in populations if k in pop.dists)
            if not all(drawn) or some_at_0:
                partial += (k,)
                dists[k] = replace(LATER_STARTS[k], zero=0.5)
    if not extra:
        return PLAIN_FAMILY
    start = Population(f"{FIT_START.name}, {', '.join(extra)}", dists, FIT_START.fixed)
    return FitFamily(start, FITTED + extra + tuple(k + _ZERO for k in partial))


@dataclass
class Reweighted:
    """Simulated people from one or more draws, each draw with the population it came from, read
    as one sample of the balance-heuristic mixture of those populations (multiple importance
    sampling, Veach & Guibas 1995). Any other population's expected outcome is then a weighted
    mean of what these people did: no model of how outcomes depend on parameters, so it cannot be
    wrong the way a regression is, only noisy; its noise is the effective sample size."""

    params: dict[str, np.ndarray]
    outcomes: dict[tuple, np.ndarray]
    log_q: np.ndarray
    draws: list[tuple[str, int]]
    family: FitFamily = PLAIN_FAMILY
    # log_density's logs of these people's fields, filled as populations ask for them
    _logs: dict = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_sources(cls, sources: list[tuple[list[dict], Population]]) -> Reweighted:
        params: dict[str, list] = {}
        outcomes: dict[tuple, list] = {(c, m): [] for c in CONDITIONS for m, _ in METRICS}
        counts = []
        family = fit_family([pop for _, pop in sources])
        start, partial = family.start, family.partial
        for records, pop in sources:
            missing = [k for k in start.order if k not in pop.dists and k not in partial]
            if missing:
                raise ConfigError(
                    f"draw from {pop.name!r} does not draw {missing}: cannot reweight"
                )
            by_person, people = _complete_people(records)
            for p in people:
                q = next(iter(by_person[p].values()))["participant_params"]
                for k, v in start.fixed.items():  # a field the fit never moves must agree
                    got = float(q.get(k, _DEFAULTS[k]))
                    if got != v:
                        raise ConfigError(
                            f"draw from {pop.name!r} has {k}={got:g} where the fit fixes "
                            f"{v:g}: cannot reweight"
                        )
                for k in start.order:
                    v = q.get(k, _DEFAULTS[k]) if k in partial else q[k]
                    params.setdefault(k, []).append(float(v))
                for c in CONDITIONS:
                    for m, key in METRICS:
                        outcomes[(c, m)].append(float(by_person[p][c][key]))
            counts.append(len(people))
        n = sum(counts)
        if n < 8:
            raise ConfigError(f"the pool has {n} complete participants: need >= 8")
        x = {k: np.array(v) for k, v in params.items()}
        parts = [
            math.log(c / n) + log_density(pop, x)
            for (_, pop), c in zip(sources, counts, strict=True)
            if c
        ]
        log_q = np.logaddexp.reduce(np.vstack(parts), axis=0)
        return cls(
            x,
            {k: np.array(v) for k, v in outcomes.items()},
            log_q,
            [(pop.name, c) for (_, pop), c in zip(sources, counts, strict=True)],
            family,
        )

    @functools.cached_property
    def _table(self) -> tuple[list, np.ndarray]:
        """The outcomes as one (people, cells) matrix, stacked once: predict runs per fit step."""
        keys = list(self.outcomes)
        return keys, np.column_stack([self.outcomes[k] for k in keys])

    @property
    def people(self) -> int:
        return len(self.log_q)

    def subset(self, idx: np.ndarray) -> Reweighted:
        """These people at the indices ``idx``: a random subset of a sample of the mixture is
        still one, so their mixture density stands."""
        idx = np.asarray(idx)
        return Reweighted(
            {k: v[idx] for k, v in self.params.items()},
            {k: v[idx] for k, v in self.outcomes.items()},
            self.log_q[idx],
            [("a subset", len(idx))],
            self.family,
        )

    def weights(self, pop: Population) -> np.ndarray:
        """Self-normalised importance weights of these people for ``pop``."""
        return self._normalised(log_density(pop, self.params, self._logs) - self.log_q)

    def weights_at(self, zc: np.ndarray) -> np.ndarray:
        """``weights(family.at(zc))``, the same bits, without building the population: what the
        fit's searches evaluate."""
        return self._normalised(self._density(zc) - self.log_q)

    @functools.cached_property
    def _density(self) -> _FamilyDensity:
        return _FamilyDensity(self.family, self.params)

    @staticmethod
    def _normalised(lw: np.ndarray) -> np.ndarray:
        w = np.exp(lw - lw.max())
        return w / w.sum()

    @staticmethod
    def ess(w: np.ndarray) -> float:
        """Kish's effective sample size of normalised weights."""
        return float(1.0 / np.sum(w**2))

    def predict(self, pop: Population | None, w: np.ndarray | None = None) -> dict:
        """Each condition's metric under ``pop`` (or with weights ``w`` already computed for it,
        when ``pop`` may be None): (mean, sd, standard error of the mean)."""
        w = self.weights(pop) if w is None else w
        keys, y = self._table
        mean = w @ y
        dev2 = (y - mean) ** 2
        var = (w @ dev2) / max(1.0 - float(np.sum(w**2)), 1e-9)
        se = np.sqrt((w**2) @ dev2)
        return {
            k: (float(mean[i]), math.sqrt(float(var[i])), float(se[i])) for i, k in enumerate(keys)
        }

    def joint_chance(
        self,
        w: np.ndarray,
        people: int = DRAW_PEOPLE,
        draws: int = 20000,
        seed: int = 0,
        floor: float = RATIO_FLOOR,
    ) -> tuple[float, float]:
        """The chance that a fresh draw of ``people`` lands every cell in its band at once, and
        that and the c = 0.2 750/0 ms ratio at least ``floor``, by resampling these people with
        the weights ``w``: each draw's people are drawn whole, so the cells keep the correlation
        they have through the same people, and their tails as the pool has them (no normal
        approximation). The weights' own noise (the prediction's standard error) enters by a
        Bayesian bootstrap: every batch of draws resamples from the weights times one Dirichlet
        draw (Rubin 1981). In sample, it flatters itself as the predictions do. Deterministic in
        ``seed``."""
        c = self.must_hold_chance(w, people, draws, seed, floor)
        return c["near"], c["near_and_ratio"]

    def must_hold_chance(
        self,
        w: np.ndarray,
        people: int = DRAW_PEOPLE,
        draws: int = 20000,
        seed: int = 0,
        floor: float = RATIO_FLOOR,
    ) -> dict[str, float]:
        """The chance that a fresh draw of ``people`` meets each of the validation's must-holds
        on these cells, resampled as :meth:`joint_chance` does (the same draws, so its "near"
        is ``joint_chance``'s first number, bit for bit): "near" (every cell in its paper band),
        "predicts" (the prediction from ``w`` within :func:`fit_band` of every cell's draw mean,
        as :func:`validate` checks it), "ratio" (the c = 0.2 750/0 ms error ratio at least
        ``floor``), "near_and_ratio" and "all" (all three). What a draw of that size can show
        of a fit that is right: with cells this skewed the draw's two standard errors miss its
        own population's mean more often than one time in twenty, because a draw without the
        tail has both a low mean and a small sd. In sample, it flatters itself."""
        require(people >= 1, "people", people, ">= 1")
        require(draws >= 1, "draws", draws, ">= 1")
        keys, y = self._table
        lo = np.array([_paper_cell(k)[0] - _paper_cell(k)[2] for k in keys])
        hi = np.array([_paper_cell(k)[0] + _paper_cell(k)[2] for k in keys])
        pred = w @ y
        i1 = keys.index((("c=0.2", 750.0), "error"))
        i0 = keys.index((("c=0.2", 0.0), "error"))
        rng = np.random.default_rng(seed)
        batch = 100
        count = dict.fromkeys(("near", "predicts", "ratio", "near_and_ratio", "all"), 0)
        done = 0
        while done < draws:
            n = min(batch, draws - done)
            wb = w * rng.exponential(size=len(w))
            cum = np.cumsum(wb)
            idx = np.searchsorted(cum, rng.random((n, people)) * cum[-1], side="right")
            drawn = y[np.minimum(idx, len(w) - 1)]  # (n, people, cells)
            means = drawn.mean(axis=1)
            if people > 1:
                se = drawn.std(axis=1, ddof=1) / math.sqrt(people)
            else:  # one person has no standard error, and validate() no band: never holds
                se = np.full_like(means, np.nan)
            near = np.all((means >= lo) & (means <= hi), axis=1)
            predicts = np.all(np.abs(pred - means) <= fit_band(means, se), axis=1)
            ratio = means[:, i1] >= floor * means[:, i0]
            for k, ok in (
                ("near", near),
                ("predicts", predicts),
                ("ratio", ratio),
                ("near_and_ratio", near & ratio),
                ("all", near & predicts & ratio),
            ):
                count[k] += int(ok.sum())
            done += n
        return {k: v / draws for k, v in count.items()}


REACH_TARGETS = (
    ("c=0.3 750 ms error", ((("c=0.3", 750.0), "error"),)),
    ("c=0.2 750 ms error", ((("c=0.2", 750.0), "error"),)),
    ("c=0.1 750 ms error", ((("c=0.1", 750.0), "error"),)),
    ("c=0.2 750/0 ms error ratio", ((("c=0.2", 750.0), "error"), (("c=0.2", 0.0), "error"))),
)


def _draw_centres(
    sources: list[tuple[list[dict], Population]], family: FitFamily
) -> list[np.ndarray]:
    """The centres of the family's names in each draw's population, as points of the fit's box
    (a field the draw did not draw at the family's start)."""
    out = []
    for _, pop in sources:
        z = family.z0()
        for i, k in enumerate(family.names):
            if k in pop.dists or k.endswith(_ZERO):
                z[i] = _z_of(pop, k)
        out.append(np.clip(z, -1.45, 1.45))
    return out


def _reach(
    rw: Reweighted,
    starts: list[np.ndarray],
    min_ess: float,
    workers: int = 1,
    memo: Memo | None = None,
) -> dict:
    """How far the simulated people let a population of this family go: for each 750 ms error
    cell (and the c = 0.2 750/0 ms ratio), the largest value any centres in the fit's box reach
    while the effective sample stays >= ``min_ess``, whatever that does to the other cells
    (Nelder-Mead from each of ``starts``, a soft barrier; the targets on ``workers``
    processes). An upper bound on what a refit of these centres
    on these people could give: a paper value beyond it is out of the operator's reach, which
    then is the mechanisms' shortfall, not the fit's."""
    from telescale.study import PAPER

    tops = _map(
        _reach_target,
        [(rw, starts, min_ess, keys) for _, keys in REACH_TARGETS],
        workers,
        memo,
    )
    out = {}
    for (name, keys), x in zip(REACH_TARGETS, tops, strict=True):
        pop = rw.family.at(x)
        (c, d), _ = keys[0]
        paper = PAPER[d][c]["error"][0]
        if len(keys) == 2:
            paper /= PAPER[0.0][c]["error"][0]
        out[name] = {
            "reach": round(_reach_value(rw.predict(pop), keys), 3),
            "paper": round(paper, 3),
            "ess": round(rw.ess(rw.weights(pop)), 1),
        }
    return out


def _reach_value(pred: dict, keys) -> float:
    if len(keys) == 1:
        return pred[keys[0]][0]
    return pred[keys[0]][0] / max(pred[keys[1]][0], 1e-9)


def _reach_target(rw: Reweighted, starts, min_ess: float, keys) -> np.ndarray:
    """The centres (standardised) at which one of :func:`_reach`'s targets is largest."""
    from scipy import optimize

    def neg(zc: np.ndarray) -> float:
        if np.any(np.abs(zc) > 1.5):
            return 1e6
        w = rw.weights_at(zc)
        pen = 10.0 * max(0.0, min_ess - rw.ess(w)) ** 2
        return -_reach_value(rw.predict(None, w), keys) + pen

    runs = [
        optimize.minimize(neg, z, method="Nelder-Mead", options={"maxiter": 3000}) for z in starts
    ]
    return min(runs, key=lambda r: r.fun).x


def _map(fn, calls: list[tuple], workers: int, memo: Memo | None = None) -> list:
    """``[fn(*args) for args in calls]``, on up to ``workers`` processes when more than one: the
    fit's pieces are deterministic, so the results are the same bits either way. With a
    ``memo``, a call it holds is read back instead of run, and each call run is kept there as
    soon as it finishes, so an interrupted fit resumes (:mod:`telescale.memo`)."""
    out = [memo.get(fn, a) if memo is not None else None for a in calls]
    todo = [i for i, r in enumerate(out) if r is None]

    def done(i: int, result) -> None:
        out[i] = result
        if memo is not None:
            memo.put(fn, calls[i], result)

    if workers <= 1 or len(todo) <= 1:
        for i in todo:
            done(i, fn(*calls[i]))
        return out
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(min(workers, len(todo)), mp_context=ctx) as pool:
        futures = {pool.submit(fn, *calls[i]): i for i in todo}
        for f in as_completed(futures):
            done(futures[f], f.result())
    return out


def fit_reweighted(
    sources: list[tuple[list[dict], Population]],
    *,
    min_ess: float = 40.0,
    starts: int = 8,
    seed: int = 0,
    loss: str = "band",
    workers: int = 1,
    memo: Memo | None = None,
) -> tuple[Population, dict]:
    """Fit the FITTED centres of FIT_START (with the post-error slowing's too if the draws drew
    it: :func:`fit_family`) to the paper's constant-scale cells by reweighting the
    simulated people of ``sources`` (each a draw's records and the population it was drawn
    from): the same loss as :func:`fit_population`, on importance-weighted means and sds instead
    of a surrogate's, with a barrier that keeps the effective sample size at ``min_ess`` or more
    (a fit cannot go where too few of the simulated people are). Its predictions carry their
    standard errors.

    ``loss``: ``"band"`` (default) measures each cell in its acceptance band and adds the
    c = 0.2 750/0 ms error ratio (:func:`_band_loss`); ``"se"`` is the surrogate's loss, in the
    paper's standard errors with the sds at a quarter weight (:func:`_paper_loss`; rounds 3-5
    of the validation were fitted with it). The report says what these people can reach
    (:func:`_reach`, its searches on ``workers`` processes). A ``memo`` keeps each search's
    result as it finishes and reads back those it holds (:mod:`telescale.memo`): the same
    result, resumable."""
    fitted, report, rw, zc = _fit_reweighted(sources, min_ess, starts, seed, loss, memo)
    report["reach"] = _reach_from(rw, zc, sources, min_ess, workers, memo)
    return fitted, report


def _reach_from(
    rw: Reweighted,
    zc: np.ndarray,
    sources,
    min_ess: float,
    workers: int = 1,
    memo: Memo | None = None,
) -> dict:
    """:func:`_reach`, searched from a fit's centres ``zc`` and from the centres of each draw's
    population (within the box)."""
    starts = [zc, *_draw_centres(sources, rw.family)]
    return _reach(rw, starts, min_ess, workers, memo)


def _fit_reweighted(
    sources, min_ess: float, starts: int, seed: int, loss: str, memo: Memo | None = None
):
    """:func:`fit_reweighted` without the reach: the population, the report, the reweighted
    people and the fitted centres (standardised)."""
    rw = Reweighted.from_sources(sources)
    ((x, fun),) = _map(_fit_on, [(rw, min_ess, starts, seed, loss)], 1, memo)
    return _fitted(rw, x, fun, min_ess, loss)


def _fitted(rw: Reweighted, best_x: np.ndarray, best_fun: float, min_ess: float, loss: str):
    """:func:`_fit_reweighted`'s outputs from the centres ``best_x`` its search found."""
    fitted = rw.family.at(best_x)
    w = rw.weights(fitted)
    pred = rw.predict(None, w)
    ess = rw.ess(w)
    start_pred = rw.predict(rw.family.start)
    fitted = Population(
        "fitted",
        fitted.dists,
        fitted.fixed,
        {
            "method": "telescale.calibrate (importance-reweighted fit on simulated people)",
            "loss_kind": loss,
            "fitted_on": [f"{c} {d:g} ms" for c, d in CONDITIONS],
            "pool_participants": rw.people,
            "pool_draws": [{"population": name, "participants": n} for name, n in rw.draws],
            "effective_participants": round(ess, 1),
            "loss": round(best_fun, 3),
            "predicted": {
                f"{c} {d:g} ms": {
                    m: [round(v, 3) for v in pred[((c, d), m)][:2]] for m, _ in METRICS
                }
                for c, d in CONDITIONS
            },
            "predicted_se": {
                f"{c} {d:g} ms": {m: round(pred[((c, d), m)][2], 3) for m, _ in METRICS}
                for c, d in CONDITIONS
            },
        },
    )
    must_hold = {n: rw.must_hold_chance(w, n) for n in (DRAW_PEOPLE, 2 * DRAW_PEOPLE)}
    joint = must_hold[DRAW_PEOPLE]  # joint_chance(w)'s draws, not drawn again
    report = {
        "method": "reweighted",
        "loss_kind": loss,
        "loss": best_fun,
        "joint_chance": {"all": joint["near"], "all_and_ratio": joint["near_and_ratio"]},
        "must_hold_chance": {str(n): c for n, c in must_hold.items()},
        "pool_participants": rw.people,
        "draws": rw.draws,
        "ess": ess,
        "ess_starting": rw.ess(rw.weights(rw.family.start)),
        "min_ess": min_ess,
        **_tables(pred, start_pred, fitted, rw.family.names, rw.family.start),
    }
    return fitted, report, rw, best_x


def _fit_on(
    rw: Reweighted, min_ess: float, starts: int, seed: int, loss: str
) -> tuple[np.ndarray, float]:
    """The fitted centres (standardised) of a reweighted fit on the people ``rw``, and its loss."""
    from scipy import optimize

    require(min_ess >= 2, "min_ess", min_ess, ">= 2")
    require(loss in LOSSES, "loss", loss, f"one of {sorted(LOSSES)}")
    cell_loss = LOSSES[loss]
    require(min_ess < rw.people, "min_ess", min_ess, f"< the {rw.people} simulated people")
    z0 = rw.family.z0()

    def objective(zc: np.ndarray) -> float:
        if np.any(np.abs(zc) > 1.5):
            return 1e6 + 1e3 * float(np.sum(np.maximum(np.abs(zc) - 1.5, 0) ** 2))
        w = rw.weights_at(zc)
        ess = rw.ess(w)
        total = cell_loss(rw.predict(None, w)) + float(np.sum((zc - z0) ** 2))
        return total + (10.0 * (min_ess - ess) ** 2 if ess < min_ess else 0.0)

    rng = np.random.default_rng(seed)
    # The starting centres and a few random points about them; each Nelder-Mead run is polished
    # by Powell's method.
    inits = [z0] + [np.clip(rng.normal(0, 0.7, len(z0)), -1.4, 1.4) for _ in range(starts - 1)]
    best = None
    for s in inits:
        res = optimize.minimize(
            objective,
            s,
            method="Nelder-Mead",
            options={"maxiter": 6000, "xatol": 1e-4, "fatol": 1e-4},
        )
        res = optimize.minimize(
            objective, res.x, method="Powell", options={"maxiter": 6000, "xtol": 1e-4, "ftol": 1e-6}
        )
        if best is None or res.fun < best.fun:
            best = res
    assert best is not None
    return best.x, float(best.fun)


def cross_check(
    sources: list[tuple[list[dict], Population]],
    min_ess: float,
    *,
    starts: int = 8,
    seed: int = 0,
    loss: str = "band",
    workers: int = 1,
    memo: Memo | None = None,
) -> dict:
    """An honest check of a reweighted fit's predictions (two-fold cross-fitting). A reweighted
    fit chooses its weights by the very outcomes it then averages, so it favours people whose
    one trial in a heavy-tailed cell came out as wanted, and its prediction overstates what a
    fresh draw of the fitted population does (the winner's curse of rounds 8 and 11). Here the
    people are split at random (``seed``) into two halves; each half is fitted alone (at half
    the floor ``min_ess``), and each half's fit is predicted from the other half's people, whose
    outcomes took no part in choosing it: an unbiased estimate of that population's cells, as a
    fresh draw would measure them, from people the fit never saw.

    Returns per cell (``"c=0.2 750 ms error"``) the two folds' in-sample and out-of-sample
    means, their averages and the curse (in-sample less out-of-sample), with each fold's
    effective participants in and out of sample. A curse at half the people bounds the full
    fit's from above: the fewer people a fit leans on, the larger its curse. The two halves are
    fitted on up to ``workers`` processes (kept in and read back from ``memo``, if given)."""
    from telescale.study import PAPER

    rw = Reweighted.from_sources(sources)
    half = min_ess / 2
    order = np.random.default_rng(seed).permutation(rw.people)
    halves = [
        rw.subset(np.sort(order[: rw.people // 2])),
        rw.subset(np.sort(order[rw.people // 2 :])),
    ]
    folds = []
    fits = _map(_fit_on, [(h, half, starts, seed, loss) for h in halves], workers, memo)
    for k in (0, 1):
        zc, _ = fits[k]
        pop = rw.family.at(zc)
        inside, outside = halves[k], halves[1 - k]
        w_in, w_out = inside.weights(pop), outside.weights(pop)
        folds.append(
            {
                "in": inside.predict(pop, w_in),
                "out": outside.predict(pop, w_out),
                "ess_in": inside.ess(w_in),
                "ess_out": outside.ess(w_out),
            }
        )

    def mean_of(side: str, key: tuple) -> float:
        return float(np.mean([f[side][key][0] for f in folds]))

    # The out-of-sample means as a population's predictions, held to the bands by band_misses.
    honest = {
        f"{c} {d:g} ms": {m: [mean_of("out", ((c, d), m))] for m, _ in METRICS}
        for c, d in CONDITIONS
    }
    misses = set(band_misses(honest))
    cells = {}
    for c, d in CONDITIONS:
        for m, _ in METRICS:
            key, name = ((c, d), m), f"{c} {d:g} ms {m}"
            in_mean, out_mean = mean_of("in", key), honest[f"{c} {d:g} ms"][m][0]
            cells[name] = {
                "in": [f["in"][key][0] for f in folds],
                "out": [f["out"][key][0] for f in folds],
                "in_mean": in_mean,
                "out_mean": out_mean,
                "out_se": math.hypot(*(f["out"][key][2] for f in folds)) / 2,
                "curse": in_mean - out_mean,
                "paper": PAPER[d][c][m][0],
                "out_in_band": name not in misses,
            }
    return {
        "people": [h.people for h in halves],
        "min_ess": half,
        "seed": seed,
        "ess_in": [f["ess_in"] for f in folds],
        "ess_out": [f["ess_out"] for f in folds],
        "cells": cells,
    }


def draw_check(
    sources: list[tuple[list[dict], Population]], checked: list[int], labels: list[str]
) -> dict:
    """How well the reweighting predicts whole draws it has not seen: each draw ``checked``
    (indices into ``sources``, named by ``labels``) is left out and its own population's cells
    predicted from every other draw's people, beside what its people did. Unlike
    :func:`cross_check` no fit is chosen here, so it tests the estimator, not the fit: a cell
    whose differences lean one way, round after round, is one where the mixture of the other
    draws does not stand for a draw's population (too few people like its people, or records
    that do not come from the same simulation). Each difference's standard error joins the
    prediction's (from the weights) and the draw's (its sd over sqrt(n)). The draws' predictions
    share most of their people, so a cell's mean difference over the draws has a standard error
    (``lean``, taken as if they were independent) that is a lower bound."""
    if not checked:
        raise ConfigError(
            f"checked={checked!r} is invalid: expected at least one draw to leave out"
        )
    draws, diffs = [], {}
    for i in checked:
        records, pop = sources[i]
        others = Reweighted.from_sources([s for j, s in enumerate(sources) if j != i])
        own = Reweighted.from_sources([(records, pop)])
        w = others.weights(pop)
        pred, drawn = others.predict(pop, w), own.predict(pop)
        cells = {}
        for c, d in CONDITIONS:
            for m, _ in METRICS:
                key, name = ((c, d), m), f"{c} {d:g} ms {m}"
                se = math.hypot(pred[key][2], drawn[key][2])
                cells[name] = {
                    "predicted": pred[key][0],
                    "predicted_se": pred[key][2],
                    "drawn": drawn[key][0],
                    "drawn_se": drawn[key][2],
                    "z": (pred[key][0] - drawn[key][0]) / se if se > 0 else 0.0,
                }
                diffs.setdefault(name, []).append((pred[key][0] - drawn[key][0], se))
        draws.append(
            {"label": labels[i], "people": own.people, "ess": others.ess(w), "cells": cells}
        )
    lean = {}
    for name, ds in diffs.items():
        d = np.array([x for x, _ in ds])
        se = np.array([x for _, x in ds])
        lean[name] = {
            "mean": float(d.mean()),
            "se": float(math.sqrt(float(np.sum(se**2))) / len(d)),
            "within_2se": int(np.sum(np.abs(d) <= 2 * se)),
        }
    return {"draws": draws, "lean": lean}


def band_misses(predicted: dict) -> list[str]:
    """The cells of a population's predictions (its ``meta["predicted"]``) that lie outside
    their acceptance band (:func:`paper_band`), as "c=0.2 750 ms time"."""
    from telescale.study import PAPER

    misses = []
    for scenario, delay in CONDITIONS:
        name = f"{scenario} {delay:g} ms"
        for metric, _ in METRICS:
            p_mean, p_sd = PAPER[delay][scenario][metric]
            if abs(predicted[name][metric][0] - p_mean) > paper_band(p_mean, p_sd):
                misses.append(f"{name} {metric}")
    return misses


AUTO_FLOORS = (30, 40, 50, 60, 70, 80, 90, 100, 120, 140, 160, 200, 250, 300)


def fit_reweighted_widest(
    sources: list[tuple[list[dict], Population]],
    *,
    floors=AUTO_FLOORS,
    starts: int = 8,
    seed: int = 0,
    loss: str = "band",
    workers: int = 1,
    memo: Memo | None = None,
) -> tuple[Population, dict]:
    """:func:`fit_reweighted` leaning on as many people as it can afford (``--min-ess auto``):
    fit at each floor below the number of simulated people in turn and keep the last whose fit
    reaches its floor and predicts every cell in its band, stopping at the first that does not.
    A reweighted fit chooses its weights by the outcomes, so it favours people whose one trial
    in a heavy-tailed cell happened to come out as wanted; the more people it leans on, the less
    (docs/design.md). If even the first floor's fit misses, that fit is returned and the report
    says so. ``report["floors"]`` lists each floor tried with its effective size and misses.
    With ``workers`` > 1 that many floors are fitted at once (those past the stopping floor are
    thrown away), and the reach's searches too: the same result, sooner. A ``memo`` keeps each
    floor's fit and each search as it finishes (:mod:`telescale.memo`)."""
    rw = Reweighted.from_sources(sources)
    tried = [f for f in floors if f < rw.people]
    require(bool(tried), "floors", tuple(floors), f"a floor below the {rw.people} simulated people")
    chosen, log = None, []
    for floor, (x, fun) in _floor_fits(rw, tried, starts, seed, loss, workers, memo):
        result = _fitted(rw, x, fun, floor, loss)
        pop, rep, *_ = result
        misses = band_misses(pop.meta["predicted"])
        reached = rep["ess"] >= 0.99 * floor
        log.append({"floor": floor, "ess": rep["ess"], "misses": misses, "reached": reached})
        good = reached and not misses
        if good or chosen is None:  # the first floor's fit is kept if none is in band
            chosen = (floor, result)
        if not good:
            break
    floor, (population, report, rw, zc) = chosen
    report["reach"] = _reach_from(rw, zc, sources, floor, workers, memo)
    report["floors"] = log
    report["floor_chosen"] = floor
    return population, report


def _floor_fits(
    rw: Reweighted,
    floors: list,
    starts: int,
    seed: int,
    loss: str,
    workers: int,
    memo: Memo | None = None,
):
    """(floor, :func:`_fit_on`'s result) for each floor in turn, fitted ``workers`` floors at a
    time as the caller asks for them: a caller that stops early wastes at most one batch."""
    n = max(workers, 1)
    for b in range(0, len(floors), n):
        batch = floors[b : b + n]
        fits = _map(_fit_on, [(rw, f, starts, seed, loss) for f in batch], workers, memo)
        yield from zip(batch, fits, strict=True)


def write_report(report: dict, out_dir: str) -> str:
    """Write calibration.md (fit quality, predicted vs paper) into out_dir; return its path."""
    from telescale.io import atomic_path

    reweighted = report.get("method") == "reweighted"
    if reweighted:
        draws = ", ".join(f"{n} from {name!r}" for name, n in report["draws"])
        head = [
            f"Simulated people: {report['pool_participants']} ({draws}), each in the six "
            "constant-scale conditions. Method: importance reweighting (the draws read as one "
            "sample of their populations' mixture): a population's outcome is the weighted mean "
            "of what these people did, with no model between. Effective participants at the "
            f"fit: {report['ess']:.1f} (at the starting population: {report['ess_starting']:.1f}).",
        ]
    else:
        head = [
            f"Pool: {report['pool_participants']} participants from the proposal population, "
            "each in the six constant-scale conditions.",
        ]
    lines = [
        "# Population calibration",
        "",
        *head,
        "",
        "Fitted on those conditions only; positional and velocity scaling are predictions of "
        "the study.",
        "",
        f"Loss ({_LOSS_WORDS[report.get('loss_kind', 'se')]}, plus prior): {report['loss']:.2f}",
        "",
        "## Fitted centres",
        "",
        "| parameter | starting | fitted |",
        "|---|---|---|",
    ]
    for k, v in report["centres"].items():
        name = f"{k.removesuffix(_ZERO)}: share of people at 0" if k.endswith(_ZERO) else k
        lines.append(f"| {name} | {v['starting']:.4g} | {v['fitted']:.4g} |")
    if reweighted:
        lines += [
            "",
            "## Reweighted: population mean ± sd (standard error of the mean) beside the paper",
            "",
            f"| condition | starting population | fitted population | paper | a draw of "
            f"{DRAW_PEOPLE} in band |",
            "|---|---|---|---|---|",
        ]
        everything = 1.0
        for k, v in report["predicted"].items():
            s, f, p = v["starting"], v["fitted"], v["paper"]
            chance = draw_chance(f[0], f[1], f[2], p[0], p[1])
            everything *= chance
            lines.append(
                f"| {k} | {s[0]:.3g} ± {s[1]:.3g} ({s[2]:.2g}) | {f[0]:.3g} ± {f[1]:.3g} "
                f"({f[2]:.2g}) | {p[0]:.3g} ± {p[1]:.3g} | {100 * chance:.0f} % |"
            )
        lines += [
            "",
            f"Last column: the chance that a fresh draw of {DRAW_PEOPLE} people from the fitted "
            "population lands the cell in its band, if the fit's prediction is right within its "
            "standard error (the draw's mean taken as normal; the in-sample prediction flatters "
            f"itself, see the cross-check). All twelve at once: {100 * everything:.0f} % "
            "(cells taken as independent).",
        ]
        pr = report["predicted"]
        if "c=0.2 750 ms error" in pr and "c=0.2 0 ms error" in pr:
            ratio = ratio_chance(
                pr["c=0.2 750 ms error"]["fitted"], pr["c=0.2 0 ms error"]["fitted"]
            )
            lines[-1] += (
                f" The c = 0.2 750/0 ms ratio at least {RATIO_FLOOR:g}: {100 * ratio:.0f} %; "
                f"all twelve and the ratio: {100 * everything * ratio:.0f} %."
            )
        if report.get("joint_chance"):
            j = report["joint_chance"]
            lines[-1] += (
                f" Resampled instead (draws of {DRAW_PEOPLE} of the pool's people by their "
                "weights, whole people, so the cells keep their correlation and tails; the "
                "weights' noise by a Bayesian bootstrap): all twelve at once "
                f"{100 * j['all']:.0f} %, and the ratio too {100 * j['all_and_ratio']:.0f} %."
            )
        if report.get("must_hold_chance"):
            parts = [
                f"{n} people: near the paper {100 * c['near']:.0f} %, the fit predicting it "
                f"{100 * c['predicts']:.0f} %, the ratio {100 * c['ratio']:.0f} %, all three "
                f"{100 * c['all']:.0f} %"
                for n, c in report["must_hold_chance"].items()
            ]
            lines[-1] += (
                " Every must-hold on these cells, resampled the same way (the fit's prediction "
                "within 15 % or two of the draw's standard errors of its mean, as the validation "
                "checks it; a draw without the tail has a low mean and a small sd, so that "
                "misses more often than one time in twenty even for a fit that is right): "
                + "; ".join(parts)
                + "."
            )
        if report.get("floors"):
            first = report["floors"][0]
            none = bool(first["misses"]) or not first["reached"]  # then the first is kept
            rule = (
                f"no floor's fit predicts every cell in its band; the first, {first['floor']:g}, "
                "is kept"
                if none
                else "the largest floor whose fit predicts every cell in its band, "
                f"{report['floor_chosen']:g}"
            )
            tried = "; ".join(
                f"{f['floor']}: "
                + (
                    ", ".join(f["misses"]) + " out of band"
                    if f["misses"]
                    else ("every cell in band" if f["reached"] else f"reaches only {f['ess']:.1f}")
                )
                for f in report["floors"]
            )
            lines += [
                "",
                f"How many people it leans on (`--min-ess auto`): {rule} (tried {tried}).",
            ]
        lines += [
            "",
            f"## What these people can reach (effective participants >= {report['min_ess']:g})",
            "",
            "The largest value any centres in the fit's box give each 750 ms error cell (and the",
            "c = 0.2 750/0 ms ratio), the other cells let go: an optimistic bound (the largest of",
            "noisy estimates) on what a refit of these centres could give. A paper value above it",
            "is beyond the operator's mechanisms, not the fit's.",
            "",
            "| quantity | reach | paper |",
            "|---|---|---|",
        ]
        for k, v in report["reach"].items():
            lines.append(f"| {k} | {v['reach']:.3g} | {v['paper']:.3g} |")
        if report.get("cross_check"):
            lines += _cross_check_lines(report["cross_check"], report["predicted"])
        if report.get("draw_check"):
            lines += _draw_check_lines(report["draw_check"])
    else:
        lines += [
            "",
            "## Surrogate: predicted population mean ± sd beside the paper",
            "",
            "| condition | starting population | fitted population | paper | surrogate LOO R^2 |",
            "|---|---|---|---|---|",
        ]
        for k, v in report["predicted"].items():
            s, f, p = v["starting"], v["fitted"], v["paper"]
            lines.append(
                f"| {k} | {s[0]:.3g} ± {s[1]:.3g} | {f[0]:.3g} ± {f[1]:.3g} | "
                f"{p[0]:.3g} ± {p[1]:.3g} | {report['cv_r2'][k]:.2f} |"
            )
    lines += [
        "",
        "The predictions are checked on a fresh draw from the fitted population",
        "(`scripts/validate_population.py`): its validation.md holds each cell to them.",
        "",
    ]
    path = os.path.join(out_dir, "calibration.md")
    with atomic_path(path, ".md") as tmp, open(tmp, "w") as f:
        f.write("\n".join(lines))
    return path


def _cross_check_lines(cc: dict, predicted: dict) -> list[str]:
    """calibration.md's section on :func:`cross_check`."""
    n0, n1 = cc["people"]
    lines = [
        "",
        f"## Cross-fitted check (halves of {n0} and {n1} people, seed {cc['seed']})",
        "",
        f"Each half fitted alone at >= {cc['min_ess']:g} effective people (reached "
        + " and ".join(f"{e:.1f}" for e in cc["ess_in"])
        + "), and predicted from the other half's people (effective "
        + " and ".join(f"{e:.1f}" for e in cc["ess_out"])
        + "), whose outcomes did not choose it. In sample is what a fit says of itself, out "
        "of sample what a fresh draw would measure; their difference is the winner's curse, at "
        "half the people (the full fit's is smaller). In band: out of sample, against the "
        "paper's acceptance band.",
        "",
        "| cell | paper | full fit | halves, in sample | halves, out of sample | "
        "out of sample, mean (se) | curse | in band |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k, v in cc["cells"].items():
        ins = ", ".join(f"{x:.3g}" for x in v["in"])
        outs = ", ".join(f"{x:.3g}" for x in v["out"])
        lines.append(
            f"| {k} | {v['paper']:.3g} | {predicted[k]['fitted'][0]:.3g} | {ins} | {outs} | "
            f"{v['out_mean']:.3g} ({v['out_se']:.2g}) | {v['curse']:+.3g} | "
            f"{'yes' if v['out_in_band'] else '**no**'} |"
        )
    hits = sum(v["out_in_band"] for v in cc["cells"].values())
    lines += ["", f"Out of sample, {hits} of {len(cc['cells'])} cells lie in their band."]
    if min(cc["ess_out"]) < 5:
        lines += [
            "",
            "Out of sample the halves lean on fewer than five effective people: each half's fit "
            "lies where the other half's people are few, so these estimates are rough (their "
            "standard errors say how rough), and the curse they show is the warning.",
        ]
    return lines


def _draw_check_lines(dc: dict) -> list[str]:
    """calibration.md's section on :func:`draw_check`."""
    errors = [k for k in dc["lean"] if k.endswith(" error")]
    n = len(dc["draws"])
    lines = [
        "",
        f"## Each draw predicted from the others ({n} draws left out one at a time)",
        "",
        "No fit is chosen here: each draw's own population is predicted from every other "
        "draw's people and set beside what its people did, a test of the reweighting itself. "
        "Errors, predicted / drawn; effective people in the prediction.",
        "",
        "| draw | people | effective | " + " | ".join(k[: -len(" error")] for k in errors) + " |",
        "|---|---|---|" + "---|" * len(errors),
    ]
    for d in dc["draws"]:
        cells = " | ".join(
            f"{d['cells'][k]['predicted']:.3g} / {d['cells'][k]['drawn']:.3g}"
            + ("" if abs(d["cells"][k]["z"]) <= 2 else " **!**")
            for k in errors
        )
        lines.append(f"| {d['label']} | {d['people']} | {d['ess']:.0f} | {cells} |")
    lines += [
        "",
        "**!**: predicted and drawn more than two standard errors apart. Over the draws, each "
        "cell's mean difference (predicted less drawn, with its standard error) and how many "
        "draws lie within two standard errors:",
        "",
        "| cell | mean difference (se) | within 2 se |",
        "|---|---|---|",
    ]
    for k, v in dc["lean"].items():
        lines.append(f"| {k} | {v['mean']:+.3g} ({v['se']:.2g}) | {v['within_2se']} of {n} |")
    return lines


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


def fit_band(mean, se):
    """How far the fit's prediction may lie from a validation draw's mean ``mean`` with standard
    error ``se`` (the issue's must-hold): 15 % of the mean, or two standard errors where that is
    wider. Elementwise on arrays."""
    return np.maximum(0.15 * np.abs(mean), 2.0 * se)


def validate(records: list[dict], population: Population) -> dict:
    """The issue's must-holds on a validation draw: each cell's mean error and time within 25 %
    of the paper's (or its standard error, sd / sqrt(17), where wider); the fit's prediction
    (``population.meta["predicted"]``) within 15 % of the draw's mean (or two of its standard
    errors); ring drops and a stretch in the 750 ms cells; a 750/0 ms error ratio >= 2 at
    c = 0.2. Diverged trials are left out."""
    from telescale.study import PAPER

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
    from telescale.study import PAPER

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
