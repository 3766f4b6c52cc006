"""The reweighting fit: every simulated person read as a sample of the mixture of the draws' populations, a candidate population's cells as importance-weighted means; its searches, the cross-check and the draw check."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from telescale.calibrate.density import (
    PLAIN_FAMILY,
    FitFamily,
    _FamilyDensity,
    _z_of,
    fit_family,
    log_density,
)
from telescale.calibrate.loss import (
    DRAW_PEOPLE,
    LOSSES,
    RATIO_FLOOR,
    _paper_cell,
    fit_band,
    paper_band,
)
from telescale.calibrate.pool import _DEFAULTS, CONDITIONS, METRICS, _complete_people
from telescale.calibrate.surrogate import _tables
from telescale.calibrate.units import _ZERO
from telescale.errors import ConfigError, require
from telescale.memo import Memo
from telescale.paper import PAPER
from telescale.population import (
    Population,
)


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
