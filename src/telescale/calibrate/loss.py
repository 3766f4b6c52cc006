"""How far a population's predicted cells are from the paper's: the losses the fits minimise, the paper's bands and the chance that a draw meets them."""

from __future__ import annotations

import functools
import math

import numpy as np

from telescale.errors import require
from telescale.paper import PAPER, PAPER_PEOPLE


def _paper_loss(pred: dict) -> float:
    """Squared distance of predicted (mean, sd, ...) per cell from the paper's, in units of its
    standard errors (the sd's with a quarter of the weight)."""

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
    return max(0.25 * p_mean, p_sd / math.sqrt(PAPER_PEOPLE))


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


def fit_band(mean, se):
    """How far the fit's prediction may lie from a validation draw's mean ``mean`` with standard
    error ``se`` (the issue's must-hold): 15 % of the mean, or two standard errors where that is
    wider. Elementwise on arrays."""
    return np.maximum(0.15 * np.abs(mean), 2.0 * se)
