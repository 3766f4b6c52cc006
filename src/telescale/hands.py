"""The master hands' speed through a trial: what Eq. 5 would read from them.

Every tick's master position goes through the Eq. 6 filter (:class:`~telescale.scaling.VelocityFilter`,
at the trial's rate, in m/s) whatever the trial's scaling, so a constant-scale trial says what scale
each reading of Eq. 5 would have given its hands. Ticks split into *holding* (filtered speed below
:data:`MOVING`, tremor and drift) and *moving*.
"""

from __future__ import annotations

import numpy as np

from telescale.presets import preset
from telescale.scaling import VelocityFilter

__all__ = [
    "MOTIONS",
    "MOVING",
    "PERCENTILES",
    "READINGS",
    "HandSpeed",
    "scale_by_reading",
    "scale_by_reading_lines",
]

MOVING = 0.02  # m/s: about three times the filtered speed of the 0.1 mm rms, 8-12 Hz tremor
PERCENTILES = (5, 25, 50, 75, 90, 95, 99)


class HandSpeed:
    """Accumulates one hand's Eq. 6 filtered speed, tick by tick."""

    def __init__(self, rate_hz: float, m0: np.ndarray) -> None:
        self._filter = VelocityFilter(rate_hz, np.asarray(m0, dtype=float))
        self._speeds: list[np.ndarray] = []

    def add(self, positions: np.ndarray) -> None:
        """The master positions (n, 3) [m] of consecutive ticks."""
        if len(positions):
            v = self._filter.update_many(np.asarray(positions, dtype=float))
            self._speeds.append(np.sqrt(np.einsum("ij,ij->i", v, v)))

    def stats(self) -> dict:
        """Ticks, the share holding, and speed percentiles [m/s] of all, holding and moving ticks."""
        s = np.concatenate(self._speeds) if self._speeds else np.zeros(0)
        out: dict = {"ticks": int(len(s)), "moving_threshold": MOVING}
        hold = s < MOVING
        out["holding_share"] = round(float(hold.mean()), 6) if len(s) else 0.0
        for name, part in (("all", s), ("holding", s[hold]), ("moving", s[~hold])):
            out[name] = (
                {
                    f"p{q}": round(float(v), 6)
                    for q, v in zip(PERCENTILES, np.percentile(part, PERCENTILES), strict=True)
                }
                if len(part)
                else {}
            )
        return out


# The readings of Eq. 5 the reports compare, by the preset that runs each (the paper's v1 = 0.1 and
# v2 = 100): their policies say what they make of a hand speed.
READINGS = {
    "per-ms (default)": "velocity",
    "si": "velocity si",
    "si, cap=0.3": "velocity cap=0.3",
}
# Which speed stands for each kind of motion: the median while holding (tremor, drift), the lower
# quartile of moving speeds (slow, corrective submovements) and their 95th percentile (the peaks of
# ballistic moves).
MOTIONS = (
    ("at rest", "holding", "p50"),
    ("corrective", "moving", "p25"),
    ("ballistic", "moving", "p95"),
)


def scale_by_reading(records: list[dict]) -> dict:
    """From trial records carrying ``hands`` (constant-scale trials: the hands are not shaped by
    the reading), the median over trials and arms of each motion's speed and the scale each
    reading of Eq. 5 gives it. Returns {"n": trials, "speeds": {motion: m/s}, "scales":
    {reading: {motion: scale}}}; n = 0 without hand records."""
    rows = [r["hands"] for r in records if r.get("hands") and r.get("status") != "diverged"]
    speeds = {}
    for motion, part, q in MOTIONS:
        vals = [arm[part][q] for h in rows for arm in h.values() if arm.get(part)]
        speeds[motion] = float(np.median(vals)) if vals else float("nan")
    return {
        "n": len(rows),
        "speeds": speeds,
        "scales": {
            name: {m: preset(p).master.scale_at(v) for m, v in speeds.items()}
            for name, p in READINGS.items()
        },
    }


def scale_by_reading_lines(
    records: list[dict], what: str = "the constant-scale trials"
) -> list[str]:
    """The markdown section of :func:`scale_by_reading` (empty without hand records)."""
    s = scale_by_reading(records)
    if not s["n"]:
        return []
    motions = [m for m, _, _ in MOTIONS]
    lines = [
        "## The scale each reading of Eq. 5 gives these hands",
        "",
        f"From the master hand speeds (Eq. 6 filter, m/s) of {what} ({s['n']} trials, median over "
        "trials and arms): at rest = median while holding (below "
        f"{MOVING * 1000:g} mm/s), corrective = lower quartile of moving speeds, ballistic = their "
        "95th percentile. v1 = 0.1, v2 = 100.",
        "",
        "| | " + " | ".join(motions) + " |",
        "|---|" + "---|" * len(motions),
        "| hand speed [mm/s] | "
        + " | ".join(f"{s['speeds'][m] * 1000:.3g}" for m in motions)
        + " |",
    ]
    for name, row in s["scales"].items():
        lines.append(f"| scale, {name} | " + " | ".join(f"{row[m]:.3g}" for m in motions) + " |")
    return [*lines, ""]
