"""The operator's belief of the master-to-slave mapping: the scaling law with one misjudgement of its gain."""

from __future__ import annotations

import numpy as np

from telescale.scaling import PositionalScaling, Scaling


class MappingBelief:
    """The operator's feel of the master-to-slave mapping: hand displacement for a wanted slave one.

    It is the true mapping (Eqs. 1, 3-6 integrated over a minimum-jerk hand profile) with its gain
    misjudged by ``feel_error``: a participant who believes the gain is higher moves less.
    """

    _S = (np.arange(64) + 0.5) / 64  # midpoints for integrating over the normalised profile

    def __init__(self, config: Scaling, feel_error: float = 0.0) -> None:
        self.config = config
        self.feel_error = feel_error
        self._ps: PositionalScaling | None = config.slave
        s = self._S
        self._speed_shape = 30.0 * s**2 * (1 - s) ** 2  # d/ds of the min-jerk profile

    def slave_distance(
        self, hand: float, duration: float, at: np.ndarray, unit: np.ndarray
    ) -> float:
        """Slave distance [m] the true mapping gives a straight min-jerk hand move: the policies
        themselves are asked (the master's scale along the hand's speed profile, the slave's
        at the start, middle and end of the slave move)."""
        master = self.config.master
        if master.speed_dependent:
            v = hand / duration * self._speed_shape
            scale = master.scale_at_many(v)
            d_master = float(np.mean(scale * self._speed_shape) * hand)
        else:
            d_master = master.scale_at(0.0) * hand
        if self._ps is None:
            return d_master
        gains = [self._ps.scale_at(at + unit * d_master * k) for k in (0.0, 0.5, 1.0)]
        if master.speed_dependent:
            return float(d_master * np.mean(gains))
        return float(master.scale_at(0.0) * np.mean(gains) * hand)

    def hand_distance(
        self, slave: float, duration: float, at: np.ndarray, unit: np.ndarray
    ) -> float:
        """Hand distance the operator believes yields ``slave`` metres (bisection on the mapping)."""
        if slave <= 0:
            return 0.0
        lo, hi = 0.0, slave / max(self.config.nominal_scale(), 1e-3) * 2.0 + 1e-4
        while self.slave_distance(hi, duration, at, unit) < slave:
            hi *= 2.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if self.slave_distance(mid, duration, at, unit) < slave:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi) / (1.0 + self.feel_error)
