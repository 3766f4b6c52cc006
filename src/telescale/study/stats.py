"""The paper's statistics on a study's records: paired tables, the learning check, best counts."""

from __future__ import annotations

import math

import numpy as np

from telescale.study.protocol import SCENARIOS

__all__ = ["best_counts", "learning_check", "paired_table", "scenarios_of", "sweep"]


def _readings(records: list[dict]) -> list[str]:
    """The extra velocity readings present in the records, in a stable order."""
    return sorted({r["scenario"] for r in records if r["label"] == "reading"})


BASELINES = ("baseline_pre", "baseline_post")


def scenarios_of(records: list[dict]) -> list[str]:
    """The protocol scenarios present in the records: the paper's five first, in its order,
    then any others in sorted order (extra velocity readings excluded); the paper's five when
    the records hold none (an empty study's tables keep their rows)."""
    present = {r["scenario"] for r in records if r["label"] not in (*BASELINES, "reading")}
    if not present:
        return list(SCENARIOS)
    return [s for s in SCENARIOS if s in present] + sorted(present - set(SCENARIOS))


def _cells(records: list[dict], delay: float) -> dict[str, dict[int, dict]]:
    """Per scenario, per participant: the recorded trial (the c = 0.2 cell is the scenario run;
    extra velocity readings are cells of their own)."""
    names = scenarios_of(records)
    out: dict[str, dict[int, dict]] = {s: {} for s in (*names, *_readings(records))}
    for r in records:
        if r["delay_ms"] != delay or r["status"] == "diverged":
            continue
        if r["label"] not in BASELINES:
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
                if ref not in cells:  # not in this study's scenarios
                    row[f"p_{metric}_vs_{ref}"] = math.nan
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
    """Paired t-test of the first and last c = 0.2 baselines (learning or fatigue); diverged
    trials (scored -1) are left out, and with them their participant's pair."""
    from scipy import stats

    ok_records = [r for r in records if r["delay_ms"] == delay and r["status"] != "diverged"]
    pre = {r["participant"]: r for r in ok_records if r["label"] == "baseline_pre"}
    post = {r["participant"]: r for r in ok_records if r["label"] == "baseline_post"}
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
    names = scenarios_of(records)
    counts = {s: [0, 0] for s in names}
    people = set.intersection(*(set(c) for c in cells.values())) if cells else set()
    for p in sorted(people):
        vals = sorted((cells[s][p][metric], s) for s in names)
        ranks = sorted({v for v, _ in vals})
        for v, s in vals:
            r = ranks.index(v)
            if r < 2:
                counts[s][r] += 1
    return counts


def sweep(records: list[dict], metric: str = "weighted_error") -> dict[str, dict[str, np.ndarray]]:
    """Per scenario, across the delays: ``delay`` [ms], ``mean``, ``lo`` and ``hi`` (the 95 %
    confidence interval of the mean, Student's t over participants) and ``n``. Diverged trials
    are left out."""
    from scipy import stats

    delays = sorted({r["delay_ms"] for r in records})
    out = {}
    for s in scenarios_of(records):
        rows = []
        for d in delays:
            v = np.array([r[metric] for r in _cells(records, d).get(s, {}).values()], dtype=float)
            if len(v) == 0:
                continue
            half = (
                float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))
                if len(v) > 1
                else math.nan
            )
            m = float(v.mean())
            rows.append((d, m, m - half, m + half, len(v)))
        if not rows:
            continue
        out[s] = {k: np.array(col) for k, col in zip(("delay", "mean", "lo", "hi", "n"),
                                                        zip(*rows, strict=True), strict=True)}  # fmt: skip
    return out
