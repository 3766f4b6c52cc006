"""Learned scaling: search a policy's parameters for a participant or a population.

The paper's future work asks for scales set per operator and per delay. :func:`tune` minimises
``weighted error + lam * time`` (time in simulated seconds) averaged over a training set of trials,
with **common random numbers**: every candidate is run by the same participants with the same
trial seeds, so two candidates differ only by their parameters. The search is a scrambled Sobol
design of 2^m points (m = floor(log2(budget / 2))) over the parameter box, followed by
Nelder-Mead from its best point (scipy) for the rest of the budget, each candidate's
trials in parallel. The best candidate and the paper's defaults are then compared on **held-out**
participants and seeds that the search never saw, with a paired t-test per trial.

Parameter boxes (the paper's values are the defaults; see telescale.scaling):

- ``constant``: scale in [0.05, 0.6];
- ``velocity``: v1 in [0.02, 0.4], v2 in [0, 3000] per unit of per-sample speed (Eq. 5's default
  unit, displacement per 1 ms: 0 to 3 s/m), and a cap of the scale in [0.1, 2], never below v1
  (the paper's default has none);
- ``positional``: scale in [0.05, 0.6], k in [25, 400] 1/m, min_scale in [0.1, 1], max_scale in
  [min_scale, 2];
- a plug-in policy spec (:mod:`telescale.policies`, ``package.module:Name``): its fields with
  ``bounds``, its own defaults standing for the paper's.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from telescale.delay import ms_to_s
from telescale.errors import ConfigError, require
from telescale.policies import is_policy_spec, load_policy_class, make_policy, tunables
from telescale.presets import policy_scaling
from telescale.scaling import Scaling

__all__ = [
    "SPACES",
    "TuneConfig",
    "Trialset",
    "default_params",
    "evaluate",
    "pareto",
    "scaling_of",
    "space",
    "tune",
]

# name -> (low, high) per mode
SPACES: dict[str, dict[str, tuple[float, float]]] = {
    "constant": {"scale": (0.05, 0.6)},
    "velocity": {"v1": (0.02, 0.4), "v2": (0.0, 3000.0), "vel_max_scale": (0.1, 2.0)},
    "positional": {
        "scale": (0.05, 0.6),
        "k": (25.0, 400.0),
        "min_scale": (0.1, 1.0),
        "max_scale": (0.1, 2.0),
    },
}
DIVERGED_ERROR = 100.0  # a diverged trial scores this error (and the full time limit)


def space(mode: str) -> dict[str, tuple[float, float]]:
    """The parameter box of a mode, or of a plug-in policy (its fields' ``bounds``)."""
    if mode in SPACES:
        return SPACES[mode]
    box = tunables(load_policy_class(mode.partition("(")[0].strip()))
    require(bool(box), "mode", mode, "a policy with at least one field with bounds")
    return box


def default_params(mode: str) -> dict[str, float | None]:
    """The paper's parameters of a mode (the policies' defaults), or a plug-in policy's own."""
    if mode not in SPACES:
        policy = make_policy(mode)
        return {k: getattr(policy, k) for k in space(mode)}
    d = Scaling.from_params(mode).to_dict()
    return {k: d[k] for k in SPACES[mode]}


def scaling_of(mode: str, params: dict) -> Scaling:
    """The Scaling of a candidate: a mode with its flat parameters, or a plug-in policy."""
    given = {k: v for k, v in params.items() if v is not None}
    if mode not in SPACES:
        return policy_scaling(mode, **given)
    return Scaling.from_params(mode, **given)


def _clean(mode: str, params: dict) -> dict:
    """Parameters as the policy takes them (positional: max_scale >= min_scale)."""
    p = dict(params)
    if mode == "positional":
        p["max_scale"] = max(p["max_scale"], p["min_scale"])
    if mode == "velocity" and p.get("vel_max_scale") is not None:
        p["vel_max_scale"] = max(p["vel_max_scale"], p["v1"])  # a cap is never below v1
    return {k: (None if v is None else float(v)) for k, v in p.items()}


@dataclass(frozen=True, kw_only=True)
class TuneConfig:
    """A tuning run.

    Attributes:
        mode: "constant", "velocity" or "positional".
        delay_ms: round-trip delay [ms].
        lam: cost of a simulated second in error points.
        participants: participants drawn from the population for training (ignored with
            ``participant_seed``).
        participant_seed: tune for this one participant (None: a population).
        seeds: trial seeds per training participant.
        held_out: held-out participants (or, for one participant, held-out seeds).
        budget: candidates evaluated (Sobol design, then Nelder-Mead).
        seed: seed of the design and of the participant and trial draws.
        time_limit: simulated seconds per trial (300, the study's). A trial stopped there counts
            its errors so far and the limit as its time, so a limit that stops many trials
            caps slow candidates' cost; at 750 ms velocity scaling's trials take 160 s on
            average, and 200 s stopped about one in eight.
    """

    mode: str = "velocity"
    delay_ms: float = 750.0
    lam: float = 0.1
    participants: int = 4
    participant_seed: int | None = None
    seeds: int = 1
    held_out: int = 8
    budget: int = 24
    seed: int = 0
    time_limit: float = 300.0

    def __post_init__(self) -> None:
        require(
            self.mode in SPACES or is_policy_spec(self.mode),
            "mode",
            self.mode,
            f"one of {', '.join(SPACES)} or a policy package.module:Name",
        )
        require(0 <= self.delay_ms <= 10_000, "delay", self.delay_ms, "0 to 10000 ms")
        require(
            isinstance(self.lam, int | float) and math.isfinite(self.lam) and 0 <= self.lam <= 1e3,
            "lam",
            self.lam,
            "0 to 1000 error points per simulated second (beyond, the objective is time alone)",
        )
        for name, lo in (("participants", 1), ("seeds", 1), ("held_out", 2), ("budget", 2)):
            v = getattr(self, name)
            require(isinstance(v, int) and v >= lo, name, v, f"an integer >= {lo}")
        require(0 < self.time_limit <= 3600, "time_limit", self.time_limit, "0 to 3600 s")


@dataclass(frozen=True)
class Trialset:
    """Who runs each candidate: (participant seed, trial seed) pairs."""

    pairs: tuple[tuple[int, int], ...]


def trialsets(cfg: TuneConfig) -> tuple[Trialset, Trialset]:
    """The training and held-out trial sets, disjoint, drawn from ``cfg.seed``."""
    rng = np.random.default_rng([cfg.seed, 0x54554E45])
    draw = lambda n: [int(x) for x in rng.choice(2**31 - 1, n, replace=False)]  # noqa: E731
    if cfg.participant_seed is not None:
        seeds = draw(cfg.seeds + cfg.held_out)
        p = cfg.participant_seed
        train = tuple((p, s) for s in seeds[: cfg.seeds])
        test = tuple((p, s) for s in seeds[cfg.seeds :])
        return Trialset(train), Trialset(test)
    people = draw(cfg.participants + cfg.held_out)
    seeds = draw(cfg.participants * cfg.seeds + cfg.held_out)
    train = tuple(
        (people[i], seeds[i * cfg.seeds + j])
        for i in range(cfg.participants)
        for j in range(cfg.seeds)
    )
    test = tuple(
        (people[cfg.participants + i], seeds[cfg.participants * cfg.seeds + i])
        for i in range(cfg.held_out)
    )
    return Trialset(train), Trialset(test)


def run_tune_trial(spec: tuple, time_limit: float) -> dict:
    """One trial of a candidate (any process): spec = (mode, params, delay_ms, participant seed,
    trial seed, index)."""
    from telescale.trial import TrialConfig, run_trial

    mode, params, delay_ms, person, seed, index = spec
    r = run_trial(
        TrialConfig(
            scaling=scaling_of(mode, params),
            delay_s=ms_to_s(delay_ms),
            seed=seed,
            participant_seed=person,
            time_limit=time_limit,
        )
    )
    error = DIVERGED_ERROR if r.status == "diverged" else float(r.weighted_error)
    time_s = time_limit if r.status == "diverged" else float(r.time_s)
    return {"index": index, "error": error, "time_s": time_s, "status": r.status}


@dataclass
class Evaluation:
    """A candidate and how its trials went (in trial-set order)."""

    params: dict
    errors: list[float]
    times: list[float]
    lam: float
    statuses: list[str] = field(default_factory=list)

    @property
    def objectives(self) -> np.ndarray:
        return np.asarray(self.errors) + self.lam * np.asarray(self.times)

    @property
    def objective(self) -> float:
        return float(self.objectives.mean())

    def to_dict(self) -> dict:
        return {
            "params": self.params,
            "objective": self.objective,
            "error": float(np.mean(self.errors)),
            "time_s": float(np.mean(self.times)),
            "errors": self.errors,
            "times": self.times,
            "statuses": self.statuses,
        }


def evaluate(
    cfg: TuneConfig, params: dict, trials: Trialset, workers: int | None = None
) -> Evaluation:
    """Run a candidate on a trial set (in parallel) and score it."""
    from telescale.runner import execute

    params = _clean(cfg.mode, params)
    specs = [(cfg.mode, params, cfg.delay_ms, p, s, i) for i, (p, s) in enumerate(trials.pairs)]
    rows = sorted(execute(run_tune_trial, specs, cfg.time_limit, workers), key=lambda r: r["index"])
    return Evaluation(
        params,
        [r["error"] for r in rows],
        [r["time_s"] for r in rows],
        cfg.lam,
        [r["status"] for r in rows],
    )


def tune(
    cfg: TuneConfig,
    workers: int | None = None,
    progress: Callable[[int, Evaluation], None] | None = None,
) -> dict:
    """Search, then compare the best with the paper's defaults on held-out trials. Returns a
    JSON-ready dict: config, every evaluation, the best, and the held-out comparison."""
    from scipy.optimize import minimize
    from scipy.stats import qmc, ttest_rel

    box = space(cfg.mode)
    names = list(box)
    lo = np.array([box[n][0] for n in names])
    hi = np.array([box[n][1] for n in names])
    train, test = trialsets(cfg)
    evaluations: list[Evaluation] = []
    rejected: list[dict] = []  # candidates a plug-in policy refused (they spend the budget)
    cache: dict[tuple, float] = {}

    def params_of(u: np.ndarray) -> dict:
        x = lo + np.clip(u, 0.0, 1.0) * (hi - lo)
        return _clean(cfg.mode, {n: round(float(v), 6) for n, v in zip(names, x, strict=True)})

    def objective(u: np.ndarray) -> float:
        p = params_of(u)
        key = tuple(p.values())
        if key not in cache:
            if len(evaluations) + len(rejected) >= cfg.budget:
                return math.inf  # the budget is spent: Nelder-Mead stops on maxfev
            if cfg.mode not in SPACES:
                try:
                    scaling_of(cfg.mode, p)  # a plug-in policy may refuse parts of its box
                except ConfigError as e:
                    rejected.append({"params": p, "reason": str(e)})
                    cache[key] = math.inf
                    return math.inf
            ev = evaluate(cfg, p, train, workers)
            evaluations.append(ev)
            cache[key] = ev.objective
            if progress is not None:
                progress(len(evaluations), ev)
        return cache[key]

    defaults = evaluate(cfg, default_params(cfg.mode), train, workers)
    m = max(1, int(math.log2(max(2, cfg.budget // 2))))  # 2^m design points: Sobol's balance
    design = qmc.Sobol(len(names), scramble=True, seed=cfg.seed).random_base2(m)
    for u in design:
        objective(u)
    if not evaluations:
        raise ConfigError(f"policy {cfg.mode!r} refused every candidate of its design")
    start = min(range(len(evaluations)), key=lambda i: evaluations[i].objective)
    u0 = (np.array([evaluations[start].params[n] for n in names]) - lo) / (hi - lo)
    left = cfg.budget - len(evaluations)
    if left > 0:
        minimize(
            objective,
            u0,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * len(names),
            # Candidates seen before cost nothing; the budget guard in objective() stops the rest.
            options={"maxfev": 20 * cfg.budget, "initial_simplex": _simplex(u0), "xatol": 1e-3},
        )
    best = min(evaluations, key=lambda e: e.objective)
    held_best = evaluate(cfg, best.params, test, workers)
    held_default = evaluate(cfg, default_params(cfg.mode), test, workers)
    diff = held_best.objectives - held_default.objectives
    p = (
        float(ttest_rel(held_best.objectives, held_default.objectives).pvalue)
        if np.any(diff != diff[0])
        else math.nan
    )
    return {
        "config": cfg.__dict__,
        "train": [list(x) for x in train.pairs],
        "held_out": [list(x) for x in test.pairs],
        "defaults": defaults.to_dict(),
        "evaluations": [e.to_dict() for e in evaluations],
        **({"rejected": rejected} if rejected else {}),
        "best": best.to_dict(),
        "held_out_best": held_best.to_dict(),
        "held_out_defaults": held_default.to_dict(),
        "held_out_p": None if math.isnan(p) else p,  # strict JSON: no NaN
        "beats_defaults_held_out": bool(held_best.objective < held_default.objective),
    }


def _simplex(u0: np.ndarray) -> np.ndarray:
    """A starting simplex of steps of 0.15 of the box about u0, kept inside it."""
    pts = [u0]
    for i in range(len(u0)):
        v = u0.copy()
        v[i] = v[i] + 0.15 if v[i] + 0.15 <= 1.0 else v[i] - 0.15
        pts.append(v)
    return np.array(pts)


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated (time, error) points, both minimised, by time."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best_error = [], math.inf
    for i in order:
        if points[i][1] < best_error:
            front.append(i)
            best_error = points[i][1]
    return front
