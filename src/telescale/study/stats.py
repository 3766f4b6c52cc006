"""The paper's statistics on a study's records: paired tables, the learning check, best counts."""

from __future__ import annotations

import math

import numpy as np

from telescale.study.protocol import SCENARIOS

__all__ = ["best_counts", "learning_check", "paired_table"]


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
