"""The fit's standardised units, shared by both fits: the broad proposal's distributions (and, for the fields it does not draw, boxes as broad about the fit's start), each field on a log, logit or linear scale."""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np

from telescale.population import (
    CREEP,
    FIT_START,
    FITTED,
    LATER_STARTS,
    PERCEPTION,
    PROPOSAL,
    TWIST,
)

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


_ZERO = ":zero"
_ZERO_UNIT = 2.0  # z = +-1.5 spans shares at 0 of 0.05-0.95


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
