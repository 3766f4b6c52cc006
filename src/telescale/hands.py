"""The master hands' speed through a trial: what Eq. 5 would read from them.

Every tick's master position goes through the Eq. 6 filter (:class:`~telescale.scaling.VelocityFilter`,
at the trial's rate, in m/s) whatever the trial's scaling, so a constant-scale trial says what scale
each reading of Eq. 5 would have given its hands. Ticks split into *holding* (filtered speed below
:data:`MOVING`, tremor and drift) and *moving*.
"""

from __future__ import annotations

import numpy as np

from telescale.scaling import VelocityFilter

__all__ = ["MOVING", "PERCENTILES", "HandSpeed"]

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
                {f"p{q}": round(float(v), 6) for q, v in zip(PERCENTILES, np.percentile(part, PERCENTILES), strict=True)}
                if len(part)
                else {}
            )
        return out
