"""Calibrating the participant population on the paper's constant-scale conditions.

1. **Pool.** ``participants`` people are drawn from the broad :data:`~telescale.population.PROPOSAL`
   population. Each runs the six constant-scale conditions of Tables 2 and 3 (c = 0.3, 0.2, 0.1 at
   0 and 750 ms) as full physics trials, with the feel error a study participant would have after
   the protocol's practice. Records go to ``pool.jsonl`` one line at a time (resumable, like a
   study). Validation draws (fresh people from a fitted population, same design) may join it.
2. **Fit.** The centres (median or mean) of the :data:`~telescale.population.FITTED` distributions
   are chosen to bring the population's mean error and time in each of the six conditions to the
   paper's, in units of the paper's standard error (sd / sqrt(17)); the standard deviations enter
   with a quarter of the weight; a weak prior keeps unidentified directions at the starting values
   and the fit may not leave 1.5 proposal sigmas. Two ways to say what a population would do:

   - **Reweighting** (:func:`fit_reweighted`, the default). Every simulated person, from whichever
     draw, is read as a sample of the mixture of the draws' populations (multiple importance
     sampling, balance heuristic); a candidate population's cell means and sds are the
     self-normalised importance-weighted ones. No model stands between parameters and outcomes,
     so the prediction is unbiased up to the self-normalisation; its noise is the effective
     sample size (Kish), which the fit keeps at ``min_ess`` or more, and every prediction carries
     its standard error.
   - **Surrogate** (:func:`fit_population`). Per condition, ridge regressions of log(1 + weighted
     error) and log(time) on the standardised parameters (linear and square terms; leave-one-out
     R^2 reported), averaged over 3,000 common-random-number draws of the population with the
     residuals resampled. Kept for comparison: on this operator its error models explain little
     (R^2 < 0.4) and it did not predict its validation draws.

Positional and velocity scaling never enter: they are the study's predictions.

Rooms: :mod:`~telescale.calibrate.pool` (pools and draws), :mod:`~telescale.calibrate.units` (the
fit's standardised units), :mod:`~telescale.calibrate.loss` (distance from the paper),
:mod:`~telescale.calibrate.surrogate`, :mod:`~telescale.calibrate.density` and
:mod:`~telescale.calibrate.reweight` (the two fits), :mod:`~telescale.calibrate.report` (the
fit's report) and :mod:`~telescale.calibrate.validate` (validation draws).
"""

from telescale.calibrate.density import PLAIN_FAMILY, FitFamily, fit_family, log_density
from telescale.calibrate.loss import (
    DRAW_PEOPLE,
    LOSSES,
    PAPER_RATIO_C02,
    RATIO_FLOOR,
    draw_chance,
    fit_band,
    paper_band,
    ratio_chance,
)
from telescale.calibrate.pool import (
    CONDITIONS,
    METRICS,
    CalibrationConfig,
    combine,
    field_effects,
    pool_folder,
    pool_specs,
    run_pool,
)
from telescale.calibrate.report import write_report
from telescale.calibrate.reweight import (
    AUTO_FLOORS,
    REACH_TARGETS,
    Reweighted,
    band_misses,
    cross_check,
    draw_check,
    fit_reweighted,
    fit_reweighted_widest,
)
from telescale.calibrate.surrogate import fit_population, predict_population
from telescale.calibrate.units import SURROGATE_FITTED
from telescale.calibrate.validate import (
    DELAY_KINDS,
    VALIDATION_SEED,
    draw_kind,
    paper_replica_chance,
    read_draw,
    run_validation,
    validate,
    validation_folder,
    write_validation_report,
)

__all__ = [
    "AUTO_FLOORS",
    "CONDITIONS",
    "CalibrationConfig",
    "DELAY_KINDS",
    "DRAW_PEOPLE",
    "FitFamily",
    "LOSSES",
    "METRICS",
    "PAPER_RATIO_C02",
    "PLAIN_FAMILY",
    "RATIO_FLOOR",
    "REACH_TARGETS",
    "Reweighted",
    "SURROGATE_FITTED",
    "VALIDATION_SEED",
    "band_misses",
    "combine",
    "cross_check",
    "draw_chance",
    "draw_check",
    "draw_kind",
    "field_effects",
    "fit_band",
    "fit_family",
    "fit_population",
    "fit_reweighted",
    "fit_reweighted_widest",
    "log_density",
    "paper_band",
    "paper_replica_chance",
    "pool_folder",
    "pool_specs",
    "predict_population",
    "ratio_chance",
    "read_draw",
    "run_pool",
    "run_validation",
    "validate",
    "validation_folder",
    "write_report",
    "write_validation_report",
]
