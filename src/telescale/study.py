"""The user study, in silico: the paper's protocol on a synthetic population, with its statistics.

Protocol (Richter, Orosco, Yip, Procedure), for each participant and each delay:

1. practice: the task twice with c = 0.2 under no delay (the operator's feel of the mapping adapts);
2. record the c = 0.2 baseline;
3. for each of the five scenarios (c = 0.3, 0.2, 0.1, positional, velocity), in an order drawn per
   participant and delay: 20 s of practice in that scenario, then record it;
4. record the c = 0.2 baseline again.

Practice is modelled, not simulated in full: a participant starts each scaling mode with a feel
error (a relative misjudgement of its gain, drawn once per participant and mode) that decays with
practice time, ``e = e0 * exp(-T / tau_learn)``; the two practice runs at c = 0.2 count as
``practice_s`` seconds of constant-scale practice, and each scenario's 20 s practice shrinks that
scenario's error. Recorded trials are full physics trials.

Execution: a local process pool (all cores by default) or a Dask distributed cluster, with the same
trial function. Finished trials are appended to ``trials.jsonl`` one whole line at a time (a line is
written with one ``write`` on an ``O_APPEND`` file and fsynced); a rerun skips the trials already
there and drops a torn last line, so a killed study loses at most the trials in flight.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from telescale import board as B
from telescale.errors import ConfigError, require, require_positive
from telescale.operator import Participant
from telescale.population import sample_participant
from telescale.teleop import ScalingConfig

__all__ = [
    "PAPER",
    "SCENARIOS",
    "StudyConfig",
    "TrialSpec",
    "load_trials",
    "paired_table",
    "protocol",
    "run_specs",
    "run_study",
    "scaling_for",
]

SCENARIOS = ("c=0.3", "c=0.2", "c=0.1", "positional", "velocity")
BASELINE = "c=0.2"

# The paper's Tables 2 (750 ms) and 3 (0 ms): mean, std of weighted error and time (s).
PAPER = {
    750.0: {
        "c=0.3": {"error": (16.4, 13.3), "time": (106.0, 32.0)},
        "c=0.2": {"error": (13.2, 8.22), "time": (92.5, 31.8)},
        "c=0.1": {"error": (9.29, 9.62), "time": (131.0, 42.8)},
        "positional": {"error": (12.3, 14.6), "time": (116.0, 38.0)},
        "velocity": {"error": (9.31, 8.46), "time": (113.0, 35.1)},
    },
    0.0: {
        "c=0.3": {"error": (6.00, 5.60), "time": (40.3, 13.7)},
        "c=0.2": {"error": (4.47, 3.40), "time": (44.3, 17.6)},
        "c=0.1": {"error": (5.35, 5.73), "time": (72.7, 27.9)},
        "positional": {"error": (6.12, 5.01), "time": (60.0, 20.5)},
        "velocity": {"error": (4.76, 4.49), "time": (53.2, 24.5)},
    },
}
PAPER_P = {  # p-values vs c = 0.3 and vs c = 0.2 (error, time)
    750.0: {
        "c=0.3": {"error": (None, 0.305), "time": (None, 0.224)},
        "c=0.2": {"error": (0.305, None), "time": (0.224, None)},
        "c=0.1": {"error": (0.0149, 0.0480), "time": (0.000316, 0.0001)},
        "positional": {"error": (0.0245, 0.572), "time": (0.173, 0.0474)},
        "velocity": {"error": (0.00926, 0.00114), "time": (0.284, 0.00617)},
    },
    0.0: {
        "c=0.3": {"error": (None, 0.266), "time": (None, 0.320)},
        "c=0.2": {"error": (0.266, None), "time": (0.320, None)},
        "c=0.1": {"error": (0.686, 0.486), "time": (0.0001, 0.0001)},
        "positional": {"error": (0.833, 0.243), "time": (0.000246, 0.000100)},
        "velocity": {"error": (0.259, 0.784), "time": (0.0123, 0.0965)},
    },
}


# Readings of Eq. 5 besides the literal SI one (see OPERATOR_MODEL.md, "an open question"):
# "cap=X" bounds the scale at X; "per-sample" takes the Eq. 6 velocity per control sample, which
# divides the bonus by the 1 kHz rate (v2 = 100 -> 0.1 s).
VELOCITY_READINGS = ("cap=0.3", "cap=0.2", "per-sample")


def scaling_for(scenario: str) -> ScalingConfig:
    """The ScalingConfig of a scenario name: c=0.3, c=0.2, c=0.1, positional, velocity, or a
    velocity reading such as "velocity cap=0.3" or "velocity per-sample"."""
    if scenario.startswith("c="):
        return ScalingConfig(mode="constant", scale=float(scenario[2:]))
    if scenario == "positional":
        return ScalingConfig(mode="positional", scale=0.2, peg_tops=tuple(map(tuple, B.peg_tops())))
    if scenario == "velocity":
        return ScalingConfig(mode="velocity")
    if scenario.startswith("velocity "):
        reading = scenario.split(" ", 1)[1]
        if reading == "per-sample":
            return ScalingConfig(mode="velocity", v2=100.0 / 1000.0)
        if reading.startswith("cap="):
            try:
                return ScalingConfig(mode="velocity", vel_max_scale=float(reading[4:]))
            except ValueError:
                pass
    raise ConfigError(
        f"scenario={scenario!r} is invalid: expected one of {', '.join(SCENARIOS)} "
        "or 'velocity cap=X' / 'velocity per-sample'"
    )


@dataclass(frozen=True, kw_only=True)
class StudyConfig:
    """A study: who takes part, under which delays, how practice works, how long trials may run.

    Attributes:
        participants: number of synthetic participants.
        delays_ms: round-trip delays [ms], each a full block of the protocol.
        seed: the study seed (participants, orders, trial seeds all derive from it).
        time_limit: simulated seconds per recorded trial.
        feel_sigma: standard deviation of the initial feel error per mode (relative gain error).
        tau_learn: practice time constant [s] of the feel error.
        practice_s: constant-scale practice before the first record [s] (two runs of the task).
        scenario_practice_s: practice in each new scenario before it is recorded [s].
        velocity_readings: extra velocity-scaling trials per participant and delay, one per
            reading of Eq. 5 (e.g. "cap=0.3", "per-sample"), recorded after the protocol's last
            baseline. The protocol's own velocity scenario is always the literal SI reading.
    """

    participants: int = 17
    delays_ms: tuple[float, ...] = (0.0, 750.0)
    seed: int = 0
    time_limit: float = 300.0
    feel_sigma: float = 0.25
    tau_learn: float = 60.0
    practice_s: float = 100.0
    scenario_practice_s: float = 20.0
    velocity_readings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        require(
            isinstance(self.participants, int) and self.participants >= 2,
            "participants",
            self.participants,
            "an integer >= 2 (paired statistics)",
        )
        require(len(self.delays_ms) >= 1, "delays_ms", self.delays_ms, "at least one delay")
        for d in self.delays_ms:
            require(
                math.isfinite(d) and d >= 0, "delays_ms", self.delays_ms, "finite delays >= 0 ms"
            )
        require(isinstance(self.seed, int) and self.seed >= 0, "seed", self.seed, "an integer >= 0")
        require_positive("time_limit", self.time_limit)
        require(0 <= self.feel_sigma < 0.8, "feel_sigma", self.feel_sigma, "in [0, 0.8)")
        require_positive("tau_learn", self.tau_learn)
        require(self.practice_s >= 0, "practice_s", self.practice_s, ">= 0")
        require(
            self.scenario_practice_s >= 0, "scenario_practice_s", self.scenario_practice_s, ">= 0"
        )
        for r in self.velocity_readings:
            scaling_for(f"velocity {r}")  # validates
        require(
            len(set(self.velocity_readings)) == len(self.velocity_readings),
            "velocity_readings",
            self.velocity_readings,
            "distinct readings",
        )


@dataclass(frozen=True)
class TrialSpec:
    """One recorded trial of the protocol."""

    participant: int
    delay_ms: float
    step: int  # position in the block: 0 = baseline, 1..5 = scenarios, 6 = baseline again
    scenario: str
    label: str  # "baseline_pre", the scenario name, or "baseline_post"
    seed: int
    params: dict = field(hash=False, compare=False)

    @property
    def key(self) -> str:
        """Unique id of this trial within a study."""
        return f"p{self.participant:02d}-d{self.delay_ms:g}-s{self.step}"


def _mode_of(scenario: str) -> str:
    return "constant" if scenario.startswith("c=") else scenario


def protocol(config: StudyConfig) -> list[TrialSpec]:
    """Every recorded trial of the study, in the order a participant would do them."""
    root = np.random.SeedSequence(config.seed)
    person_seeds = root.spawn(config.participants)
    specs = []
    for p, ps in enumerate(person_seeds):
        rng = np.random.default_rng(ps)
        person: Participant = sample_participant(rng)
        feel0 = {
            m: float(np.clip(rng.normal(0.0, config.feel_sigma), -0.6, 1.5))
            for m in ("constant", "positional", "velocity")
        }
        for d in config.delays_ms:
            block = np.random.default_rng([config.seed, p, int(round(d))])
            order = [SCENARIOS[i] for i in block.permutation(len(SCENARIOS))]
            practised = {"constant": config.practice_s, "positional": 0.0, "velocity": 0.0}
            steps = [
                ("baseline_pre", BASELINE),
                *[(s, s) for s in order],
                ("baseline_post", BASELINE),
            ]
            for i, (label, scenario) in enumerate(steps):
                mode = _mode_of(scenario)
                if 1 <= i <= len(SCENARIOS):
                    practised[mode] += config.scenario_practice_s
                feel = feel0[mode] * math.exp(-practised[mode] / config.tau_learn)
                params = replace(person, feel_error=feel).to_dict()
                seed = int(block.integers(0, 2**31 - 1))
                specs.append(TrialSpec(p, float(d), i, scenario, label, seed, params))
            # Extra readings of velocity scaling, after the protocol, from their own generator so
            # that adding one never changes the protocol's trials.
            for j, reading in enumerate(config.velocity_readings):
                extra = np.random.default_rng([config.seed, p, int(round(d)), 1000 + j])
                feel = feel0["velocity"] * math.exp(-practised["velocity"] / config.tau_learn)
                params = replace(person, feel_error=feel).to_dict()
                scenario = f"velocity {reading}"
                seed = int(extra.integers(0, 2**31 - 1))
                specs.append(
                    TrialSpec(p, float(d), len(steps) + j, scenario, "reading", seed, params)
                )
    return specs


def run_spec(spec: TrialSpec, time_limit: float) -> dict:
    """Run one recorded trial (in any process) and return its JSONL record."""
    from telescale.trial import TrialConfig, run_trial

    cfg = TrialConfig(
        scaling=scaling_for(spec.scenario),
        delay_s=spec.delay_ms / 1000.0,
        seed=spec.seed,
        participant=Participant(**spec.params),
        time_limit=time_limit,
    )
    r = run_trial(cfg)
    return {
        "key": spec.key,
        "participant": spec.participant,
        "delay_ms": spec.delay_ms,
        "step": spec.step,
        "scenario": spec.scenario,
        "label": spec.label,
        "seed": spec.seed,
        "status": r.status,
        "completed": r.completed,
        "time_s": r.time_s,
        "weighted_error": r.weighted_error,
        "counts": r.counts,
        "episodes": r.episodes,
        "limits": r.limits,
        "reason": r.reason,
        "wall_seconds": r.wall_seconds,
        "participant_params": spec.params,
    }


# -- resumable results ------------------------------------------------------------------------------


def load_trials(path: str, repair: bool = True) -> list[dict]:
    """Records of trials.jsonl; a torn last line (no newline, bad JSON) is left out, and with
    ``repair`` (a run resuming) also dropped from the file."""
    if not os.path.exists(path):
        return []
    with open(path, "rb") as f:
        data = f.read()
    good_end = data.rfind(b"\n") + 1
    if good_end < len(data):  # torn tail from a killed run (or one still writing)
        if repair:
            with open(path, "r+b") as f:
                f.truncate(good_end)
        data = data[:good_end]
    records, seen = [], set()
    for line in data.splitlines():
        if not line.strip():
            continue
        rec = json.loads(line)
        if rec["key"] not in seen:
            seen.add(rec["key"])
            records.append(rec)
    return records


def _append(path: str, record: dict) -> None:
    line = (json.dumps(record, sort_keys=True) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line)
        os.fsync(fd)
    finally:
        os.close(fd)


def run_specs(
    specs: list[TrialSpec],
    path: str,
    time_limit: float,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int, dict], None] | None = None,
) -> list[dict]:
    """Run the specs not yet in the JSONL file at path, appending each finished trial as one
    line (resumable); return every record in the file."""
    done = {r["key"] for r in load_trials(path)}
    todo = [s for s in specs if s.key not in done]
    total, finished = len(done) + len(todo), len(done)
    for record in _execute(todo, time_limit, workers, scheduler):
        _append(path, record)
        finished += 1
        if progress is not None:
            progress(finished, total, record)
    return load_trials(path)


def run_study(
    config: StudyConfig,
    out_dir: str,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int, dict], None] | None = None,
) -> list[dict]:
    """Run (or resume) every trial of the study into out_dir/trials.jsonl; return all records."""
    os.makedirs(out_dir, exist_ok=True)
    _check_same_study(out_dir, config)
    # Run order only (every trial's seed is fixed by the protocol): the protocol before the extra
    # readings, so its wall time is measured on its own, and the long 750 ms blocks first, so the
    # short 0 ms trials fill the workers at the end instead of one long trial running alone.
    specs = sorted(protocol(config), key=lambda s: (s.label == "reading", -s.delay_ms))
    return run_specs(
        specs,
        os.path.join(out_dir, "trials.jsonl"),
        config.time_limit,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
    )


def _check_same_study(out_dir: str, config: StudyConfig) -> None:
    """Refuse to mix two different studies in one folder."""
    from telescale.io import claim_json
    from telescale.population import default_population

    want = asdict(config)
    want["delays_ms"] = list(want["delays_ms"])
    want["velocity_readings"] = list(want["velocity_readings"])
    want["population"] = default_population().to_dict()
    have = claim_json(os.path.join(out_dir, "study.json"), want)
    if have is not None and have != want:
        diff = sorted(k for k in want if have.get(k) != want[k])
        raise ConfigError(
            f"out dir {out_dir!r} holds another study (differs in {diff}): use a new --out"
        )


def _execute(
    specs: list[TrialSpec], time_limit: float, workers: int | None, scheduler: str | None
) -> Iterable[dict]:
    if not specs:
        return
    if scheduler:
        try:
            from dask.distributed import Client, as_completed
        except ImportError:
            raise ConfigError(
                "--scheduler needs dask[distributed]: pip install -e '.[cluster]'"
            ) from None
        with Client(scheduler) as client:
            futures = [client.submit(run_spec, s, time_limit, pure=False) for s in specs]
            for fut in as_completed(futures):
                yield fut.result()
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed

    n = workers or os.cpu_count() or 1
    if n == 1:
        for s in specs:
            yield run_spec(s, time_limit)
        return
    with ProcessPoolExecutor(max_workers=n) as ex:
        futures = [ex.submit(run_spec, s, time_limit) for s in specs]
        for fut in as_completed(futures):
            yield fut.result()


# -- statistics -----------------------------------------------------------------------------------


def _readings(records: list[dict]) -> list[str]:
    """The extra velocity readings present in the records, in a stable order."""
    return sorted({r["scenario"] for r in records if r["label"] == "reading"})


def _cells(records: list[dict], delay: float) -> dict[str, dict[int, dict]]:
    """Per scenario, per participant: the recorded trial (the c = 0.2 cell is the scenario run;
    extra velocity readings are cells of their own)."""
    out: dict[str, dict[int, dict]] = {s: {} for s in (*SCENARIOS, *_readings(records))}
    for r in records:
        if r["delay_ms"] != delay or r["status"] == "diverged":
            continue
        if 1 <= r["step"] <= len(SCENARIOS) or r["label"] == "reading":
            out[r["scenario"]][r["participant"]] = r
    return out


def paired_table(records: list[dict], delay: float) -> dict[str, dict]:
    """Per scenario (and extra velocity reading): n, mean and std of weighted error and time, and
    paired two-sided t-test p-values against c = 0.3 and c = 0.2 (participants with both)."""
    from scipy import stats

    cells = _cells(records, delay)
    table = {}
    for s in cells:
        row: dict = {"n": len(cells[s])}
        for metric, key in (("error", "weighted_error"), ("time", "time_s")):
            vals = np.array([r[key] for r in cells[s].values()], dtype=float)
            row[metric] = (
                (float(np.mean(vals)), float(np.std(vals, ddof=1)))
                if len(vals) > 1
                else (math.nan, math.nan)
            )
            for ref in ("c=0.3", "c=0.2"):
                if ref == s:
                    row[f"p_{metric}_vs_{ref}"] = None
                    continue
                both = sorted(set(cells[s]) & set(cells[ref]))
                a = np.array([cells[s][p][key] for p in both], dtype=float)
                b = np.array([cells[ref][p][key] for p in both], dtype=float)
                if len(both) < 2 or np.allclose(a - b, (a - b)[0]):
                    row[f"p_{metric}_vs_{ref}"] = math.nan
                else:
                    row[f"p_{metric}_vs_{ref}"] = float(stats.ttest_rel(a, b).pvalue)
        table[s] = row
    return table


def learning_check(records: list[dict], delay: float) -> dict[str, float]:
    """Paired t-test of the first and last c = 0.2 baselines (learning or fatigue)."""
    from scipy import stats

    pre = {
        r["participant"]: r
        for r in records
        if r["delay_ms"] == delay and r["label"] == "baseline_pre"
    }
    post = {
        r["participant"]: r
        for r in records
        if r["delay_ms"] == delay and r["label"] == "baseline_post"
    }
    both = sorted(set(pre) & set(post))
    out = {"n": len(both)}
    for metric, key in (("error", "weighted_error"), ("time", "time_s")):
        a = np.array([pre[p][key] for p in both], dtype=float)
        b = np.array([post[p][key] for p in both], dtype=float)
        ok = len(both) >= 2 and not np.allclose(a - b, (a - b)[0] if len(a) else 0)
        out[f"p_{metric}"] = float(stats.ttest_rel(a, b).pvalue) if ok else math.nan
    return out


def best_counts(
    records: list[dict], delay: float, metric: str = "weighted_error"
) -> dict[str, list[int]]:
    """Per scenario, how many participants did best and second best on a metric (ties share)."""
    cells = _cells(records, delay)
    counts = {s: [0, 0] for s in SCENARIOS}
    people = set.intersection(*(set(c) for c in cells.values())) if cells else set()
    for p in sorted(people):
        vals = sorted((cells[s][p][metric], s) for s in SCENARIOS)
        ranks = sorted({v for v, _ in vals})
        for v, s in vals:
            r = ranks.index(v)
            if r < 2:
                counts[s][r] += 1
    return counts


def results_csv(records: list[dict]) -> str:
    """A tidy CSV: one row per recorded trial."""
    buf = io.StringIO()
    cols = [
        "key",
        "participant",
        "delay_ms",
        "step",
        "label",
        "scenario",
        "seed",
        "status",
        "completed",
        "time_s",
        "weighted_error",
    ]
    from telescale.safety import KINDS as LIMITS

    kinds = sorted({k for r in records for k in r["counts"]})
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols + kinds + [f"limit_{k}" for k in LIMITS])
    for r in sorted(records, key=lambda r: (r["delay_ms"], r["participant"], r["step"])):
        limits = r.get("limits", {})
        w.writerow(
            [r[c] for c in cols]
            + [r["counts"].get(k, 0) for k in kinds]
            + [sum(arm.get(k, 0) for arm in limits.values()) for k in LIMITS]
        )
    return buf.getvalue()


def _fmt_p(v: float | None) -> str:
    """A p-value for a table: --- for the reference itself, n/a when untestable."""
    if v is None:
        return "---"
    if isinstance(v, float) and math.isnan(v):
        return "n/a"
    return "<0.0001" if v < 1e-4 else f"{v:.3g}"


def markdown_table(records: list[dict], delay: float) -> str:
    """The paper's Table 2 (750 ms) / 3 (0 ms) layout for this run, with the paper's means beside."""
    t = paired_table(records, delay)
    paper = PAPER.get(delay)

    lines = [
        f"Statistics of the in-silico study, round-trip delay {delay:g} ms (two-sided paired t-tests)",
        "",
        "| | weighted error mean ± std | p vs c = 0.3 | p vs c = 0.2 | time (s) mean ± std | p vs c = 0.3 | p vs c = 0.2 |"
        + (" paper error | paper time |" if paper else ""),
        "|---|---|---|---|---|---|---|" + ("---|---|" if paper else ""),
    ]
    for s in SCENARIOS:
        r = t[s]
        e, tm = r["error"], r["time"]
        row = (
            f"| **{s}** (n={r['n']}) | {e[0]:.2f} ± {e[1]:.2f} | {_fmt_p(r['p_error_vs_c=0.3'])} | "
            f"{_fmt_p(r['p_error_vs_c=0.2'])} | {tm[0]:.1f} ± {tm[1]:.1f} | {_fmt_p(r['p_time_vs_c=0.3'])} | "
            f"{_fmt_p(r['p_time_vs_c=0.2'])} |"
        )
        if paper:
            pe, pt = paper[s]["error"], paper[s]["time"]
            row += f" {pe[0]:g} ± {pe[1]:g} | {pt[0]:g} ± {pt[1]:g} |"
        lines.append(row)
    return "\n".join(lines) + "\n"


# -- figures and report ---------------------------------------------------------------------------


def write_figures(records: list[dict], fig_dir: str, delays: Iterable[float]) -> list[str]:
    """Fig. 4 (scale map), Fig. 5 (best / second-best counts), Fig. 6 (box plots); return paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from telescale.plots import plot_scale_map, save_figure_atomic

    os.makedirs(fig_dir, exist_ok=True)
    paths = [plot_scale_map(os.path.join(fig_dir, "fig4_scale_map.png"))]
    delays = list(delays)
    with_delay = max(delays)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), dpi=130)
    for ax, (metric, title) in zip(
        axes, (("weighted_error", "weighted error"), ("time_s", "time")), strict=True
    ):
        c = best_counts(records, with_delay, metric)
        x = np.arange(len(SCENARIOS))
        ax.bar(x - 0.2, [c[s][0] for s in SCENARIOS], 0.4, label="best")
        ax.bar(x + 0.2, [c[s][1] for s in SCENARIOS], 0.4, label="second best")
        ax.set_xticks(x, SCENARIOS)
        ax.set_ylabel("participants")
        ax.set_title(f"{title}, {with_delay:g} ms")
        ax.legend()
    fig.tight_layout()
    paths.append(save_figure_atomic(fig, os.path.join(fig_dir, "fig5_best_counts.png")))
    plt.close(fig)
    fig, axes = plt.subplots(2, len(delays), figsize=(5.2 * len(delays), 7), dpi=130, squeeze=False)
    for j, d in enumerate(sorted(delays)):
        cells = _cells(records, d)
        for i, (key, label) in enumerate(
            (("weighted_error", "weighted error"), ("time_s", "time (s)"))
        ):
            ax = axes[i][j]
            ax.boxplot(
                [[r[key] for r in cells[s].values()] for s in SCENARIOS], tick_labels=SCENARIOS
            )
            ax.set_ylabel(label)
            ax.set_title(f"{label}, {d:g} ms")
    fig.tight_layout()
    paths.append(save_figure_atomic(fig, os.path.join(fig_dir, "fig6_boxplots.png")))
    plt.close(fig)
    return paths


def findings(records: list[dict]) -> list[tuple[str, bool | None, str]]:
    """The paper's findings, each (statement, reproduced?, evidence); None when not testable."""
    out = []

    def have(d):
        return any(r["delay_ms"] == d for r in records)

    if have(750.0):
        t = paired_table(records, 750.0)
        e = {s: t[s]["error"][0] for s in SCENARIOS}
        tm = {s: t[s]["time"][0] for s in SCENARIOS}
        p = t["c=0.1"]["p_error_vs_c=0.3"]
        out.append(
            (
                "750 ms: c = 0.1 has less error than c = 0.3 (paired p < 0.05)",
                bool(e["c=0.1"] < e["c=0.3"] and p < 0.05),
                f"{e['c=0.1']:.2f} vs {e['c=0.3']:.2f}, p = {p:.3g}",
            )
        )
        out.append(
            (
                "750 ms: velocity scaling has less error than c = 0.2",
                bool(e["velocity"] < e["c=0.2"]),
                f"{e['velocity']:.2f} vs {e['c=0.2']:.2f}",
            )
        )
        out.append(
            (
                "750 ms: c = 0.1 is the slowest constant scale",
                bool(tm["c=0.1"] > max(tm["c=0.2"], tm["c=0.3"])),
                f"{tm['c=0.1']:.1f} vs {tm['c=0.2']:.1f}, {tm['c=0.3']:.1f} s",
            )
        )
        pv = t["velocity"]["p_error_vs_c=0.3"]
        out.append(
            (
                "750 ms (prediction): velocity scaling has less error than c = 0.3 (p < 0.05)",
                bool(e["velocity"] < e["c=0.3"] and pv < 0.05),
                f"{e['velocity']:.2f} vs {e['c=0.3']:.2f}, p = {pv:.3g}",
            )
        )
        pp = t["positional"]["p_error_vs_c=0.2"]
        out.append(
            (
                "750 ms (prediction): positional scaling is not significantly better than c = 0.2",
                bool(not pp < 0.05),
                f"p = {pp:.3g}",
            )
        )
        for reading in _readings(records):
            if reading in t and t[reading]["n"] > 1:
                ev, pr = t[reading]["error"][0], t[reading]["p_error_vs_c=0.2"]
                out.append(
                    (
                        f"750 ms (other reading): {reading} has less error than c = 0.2",
                        bool(ev < e["c=0.2"]),
                        f"{ev:.2f} vs {e['c=0.2']:.2f}, p = {pr:.3g}",
                    )
                )
    if have(0.0):
        t = paired_table(records, 0.0)
        p = t["c=0.2"]["p_error_vs_c=0.3"]
        out.append(
            (
                "0 ms: no significant difference in error between c = 0.3 and c = 0.2",
                bool(not p < 0.05),
                f"p = {p:.3g}",
            )
        )
        tm = {s: t[s]["time"][0] for s in SCENARIOS}
        pt = t["c=0.1"]["p_time_vs_c=0.3"]
        out.append(
            (
                "0 ms: c = 0.1 takes longer than c = 0.3 (p < 0.05)",
                bool(tm["c=0.1"] > tm["c=0.3"] and pt < 0.05),
                f"{tm['c=0.1']:.1f} vs {tm['c=0.3']:.1f} s, p = {pt:.3g}",
            )
        )
    return out


def _population_lines() -> list[str]:
    from telescale.population import default_population

    pop = default_population()
    meta = pop.meta
    lines = ["## Population", ""]
    if pop.name == "fitted":
        lines.append(
            f"Participants are drawn from the fitted population (`telescale/data/population.json`, "
            f"{meta.get('method', '')}; pool of {meta.get('pool_participants', '?')} participants, "
            f"{meta.get('pool_trials', '?')} trials, fitted on {', '.join(meta.get('fitted_on', []))})."
        )
    else:
        lines.append(f"Participants are drawn from the {pop.name} population (not calibrated).")
    lines += ["", "| parameter | distribution |", "|---|---|"]
    for k, d in pop.dists.items():
        desc = ", ".join(f"{n} {v:.4g}" for n, v in d.to_dict().items() if n != "kind")
        lines.append(f"| {k} | {d.kind}: {desc} |")
    return lines + [""]


def _time_lines(records: list[dict], wall_s: float | None) -> list[str]:
    """Where the time goes: worker seconds per condition and the simulation speed."""
    busy = sum(r.get("wall_seconds", 0.0) for r in records)
    sim = sum(r["time_s"] for r in records)
    if busy <= 0:
        return []
    lines = [
        "## Where the time goes",
        "",
        f"Workers spent {busy / 60:.1f} min simulating {sim / 60:.1f} min of trials "
        f"({sim / busy:.1f}x real time per worker).",
    ]
    if wall_s:
        lines.append(
            f"Over {wall_s / 60:.1f} min of wall time that is {busy / wall_s:.2f} workers busy on "
            "average; the rest is the pool's start-up and the last trials' tail."
        )
    lines += [
        "",
        "| delay | scenario | trials | worker min | share | sim s per wall s |",
        "|---|---|---|---|---|---|",
    ]
    groups: dict[tuple[float, str], list[dict]] = {}
    for r in records:
        groups.setdefault((r["delay_ms"], r["scenario"]), []).append(r)
    for (d, sc), rs in sorted(groups.items(), key=lambda kv: (-kv[0][0], kv[0][1])):
        w = sum(r.get("wall_seconds", 0.0) for r in rs)
        t = sum(r["time_s"] for r in rs)
        lines.append(
            f"| {d:g} | {sc} | {len(rs)} | {w / 60:.1f} | {w / busy:.0%} | {t / max(w, 1e-9):.1f} |"
        )
    return lines + [""]


def _safety_lines(records: list[dict]) -> list[str]:
    from telescale.safety import KINDS as LIMITS

    groups: dict[tuple[float, str], list[int]] = {}
    for r in records:
        tot = [sum(a.get(k, 0) for a in r.get("limits", {}).values()) for k in LIMITS]
        g = groups.setdefault((r["delay_ms"], r["scenario"]), [0] * (len(LIMITS) + 1))
        g[0] += 1
        for i, v in enumerate(tot):
            g[i + 1] += v > 0
    lines = [
        "## Safety limits",
        "",
        "Trials in which the slave had to clamp a command (see `telescale.safety`):",
        "",
        "| delay | scenario | trials | " + " | ".join(LIMITS) + " |",
        "|---|---|---|" + "---|" * len(LIMITS),
    ]
    for (d, sc), g in sorted(groups.items(), key=lambda kv: (-kv[0][0], kv[0][1])):
        lines.append(f"| {d:g} | {sc} | {g[0]} | " + " | ".join(str(v) for v in g[1:]) + " |")
    return lines + [""]


def report(
    records: list[dict],
    config: StudyConfig,
    wall_s: float | None = None,
    protocol_wall_s: float | None = None,
) -> str:
    """report.md: means and p-values beside the paper's, ratios, findings reproduced or not."""
    lines = [
        "# In-silico user study",
        "",
        f"{config.participants} synthetic participants, delays {', '.join(f'{d:g}' for d in config.delays_ms)} ms, "
        f"seed {config.seed}. Constant-scale conditions calibrate the population; positional and velocity "
        "scaling are predictions, never fitted.",
        "",
    ]
    # By key, so the report does not depend on the order the trials finished in.
    ordered = sorted(records, key=lambda r: r["key"])
    diverged = [r for r in ordered if r["status"] == "diverged"]
    incomplete = [r for r in ordered if r["status"] not in ("completed", "diverged")]
    n_proto = sum(1 for r in records if r["label"] != "reading")
    lines.append(
        f"{len(records)} recorded trials ({n_proto} of the protocol, {len(records) - n_proto} extra "
        f"velocity readings); {len(incomplete)} did not complete within the time limit "
        f"(scored as they stood); {len(diverged)} diverged and are excluded from every statistic."
    )
    if wall_s is not None:
        lines.append(
            f"Wall time {wall_s / 60:.1f} min ({len(records) / max(wall_s / 60, 1e-9):.1f} trials/min)."
        )
    if protocol_wall_s is not None and n_proto < len(records):
        lines.append(
            f"The protocol's {n_proto} trials ran first and were done after "
            f"{protocol_wall_s / 60:.1f} min of wall time."
        )
    lines.append("")
    if diverged:
        lines += ["Excluded (diverged):", ""]
        lines += [f"- {r['key']} ({r['scenario']}): {r.get('reason', '')}" for r in diverged]
        lines.append("")
    if incomplete:
        lines += ["Not completed (kept, scored as they stood):", ""]
        lines += [
            f"- {r['key']} ({r['scenario']}, {r['delay_ms']:g} ms): {r['status']} at "
            f"{r['time_s']:.0f} s, error {r['weighted_error']}"
            for r in incomplete
        ]
        lines.append("")
    lines += _population_lines()
    for d in sorted(config.delays_ms, reverse=True):
        t = paired_table(records, d)
        paper = PAPER.get(d)
        lines += [
            f"## {d:g} ms",
            "",
            "| scenario | error (sim) | error (paper) | ratio | time s (sim) | time s (paper) | ratio | p err vs 0.3 (sim / paper) | p err vs 0.2 (sim / paper) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for s in t:
            e, tm = t[s]["error"], t[s]["time"]
            if paper and s in paper:
                pe, pt = paper[s]["error"][0], paper[s]["time"][0]
                pp = PAPER_P[d][s]["error"]
                lines.append(
                    f"| {s} | {e[0]:.2f} ± {e[1]:.2f} | {pe:g} | {e[0] / pe:.2f} | {tm[0]:.1f} ± {tm[1]:.1f} | {pt:g} | "
                    f"{tm[0] / pt:.2f} | {_fmt_p(t[s]['p_error_vs_c=0.3'])} / {_fmt_p(pp[0])} | {_fmt_p(t[s]['p_error_vs_c=0.2'])} / {_fmt_p(pp[1])} |"
                )
            else:
                lines.append(
                    f"| {s} | {e[0]:.2f} ± {e[1]:.2f} | | | {tm[0]:.1f} ± {tm[1]:.1f} | | | "
                    f"{_fmt_p(t[s]['p_error_vs_c=0.3'])} / | {_fmt_p(t[s]['p_error_vs_c=0.2'])} / |"
                )
        lc = learning_check(records, d)
        lines += [
            "",
            f"Baseline c = 0.2 first vs last (learning, fatigue): p = {lc['p_error']:.3g} (error), "
            f"{lc['p_time']:.3g} (time), n = {lc['n']}.",
            "",
        ]
    if _readings(records):
        lines += [
            "The rows `velocity cap=X` and `velocity per-sample` are other readings of Eq. 5, run by",
            "the same participants after the protocol: `velocity` itself is Eq. 5 as written, in SI",
            "units (v2 = 100 s/m, no cap).",
            "",
        ]
    lines += ["## The paper's findings", "", "| finding | reproduced | evidence |", "|---|---|---|"]
    for text, ok, ev in findings(records):
        lines.append(f"| {text} | {'yes' if ok else 'no'} | {ev} |")
    lines.append("")
    lines += _safety_lines(records)
    lines += _time_lines(records, wall_s)
    return "\n".join(lines) + "\n"


def write_outputs(
    records: list[dict],
    config: StudyConfig,
    out_dir: str,
    wall_s: float | None = None,
    protocol_wall_s: float | None = None,
) -> list[str]:
    """results.csv, table_*ms.md, figures/ and report.md in out_dir (each written atomically)."""
    from telescale.io import atomic_path

    written = []

    def put(name: str, text: str) -> None:
        path = os.path.join(out_dir, name)
        with atomic_path(path) as tmp, open(tmp, "w") as f:
            f.write(text)
        written.append(path)

    put("results.csv", results_csv(records))
    for d in config.delays_ms:
        put(f"table_{d:g}ms.md", markdown_table(records, d))
    written += write_figures(records, os.path.join(out_dir, "figures"), config.delays_ms)
    put("report.md", report(records, config, wall_s, protocol_wall_s))
    return written
