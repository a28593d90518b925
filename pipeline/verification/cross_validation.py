"""Leave one winter out (DESIGN 4.7): the history verified out of sample.

A history *winter* is one season of ``[schedule] season_months`` (Dec-Feb: the December's
year names it; a season that does not wrap the year end is named by its calendar year).
For the days of winter w, the velocity-error statistics (Morani et al. 2009 Sec. II.B, the
Gaussian fits of Eq. 1 errors) and the decision thresholds (Table 2: I1 of fc-LL) come from
the other winters only, so no day's own weather enters the numbers it is judged by.
Pure numpy on arrays (days first); the stages hand in the errors and outcomes.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.stats.error_stats import VelocityErrorStats
from pipeline.stats.gaussian import fit_gaussian
from pipeline.stats.indices import outcome_indices


def season_start_month(season_months) -> int:
    """The first month of the season (1..12): the month after the longest gap between the
    season's months taken cyclically (12 for Dec-Feb, 1 for a whole year)."""
    months = sorted({int(m) for m in season_months})
    if len(months) in (0, 12):
        return 1
    gaps = [(months[(i + 1) % len(months)] - m) % 12 for i, m in enumerate(months)]
    return months[(int(np.argmax(gaps)) + 1) % len(months)]


def winter_of(days, season_months) -> np.ndarray:
    """The winter (season) of each launch datetime (D,): the year its season starts in,
    e.g. 2004 for 2004-12-01 and 2005-02-28 with Dec-Feb seasons. (D,) int"""
    months = np.asarray(days, dtype="datetime64[M]").astype(np.int64)
    year, month = months // 12 + 1970, months % 12 + 1
    return np.where(month >= season_start_month(season_months), year, year - 1)


def fold_statistics(
    e_east, e_north, winters, stats: VelocityErrorStats, folds=None
) -> dict[int, VelocityErrorStats]:
    """Per winter w of ``folds`` (default: every winter of ``winters``) the statistics
    fitted on the days of every other winter.

    e_east, e_north (D, S, A): velocity errors of the history days (Eq. 1) for the sources
    and altitudes of ``stats`` [m s-1]; winters (D,): each day's winter; ``stats``: the
    in-sample statistics whose sources, grid and centre the folds keep. A winter whose
    complement is empty gets NaN statistics (one winter only: nothing out of sample).
    """
    winters = np.asarray(winters)
    out = {}
    for w in np.unique(winters if folds is None else folds):
        train = winters != w
        fit_e, fit_n = fit_gaussian(e_east[train]), fit_gaussian(e_north[train])
        out[int(w)] = dataclasses.replace(
            stats,
            mean_east=fit_e.mean,
            std_east=fit_e.std,
            mean_north=fit_n.mean,
            std_north=fit_n.std,
            n=np.minimum(fit_e.n, fit_n.n),
            attrs={**stats.attrs, "fold": f"winters other than {int(w)}"},
        )
    return out


def fold_thresholds(
    predicted_outcome, actual_outcome, winters, folds=None, *, delta: float, min_count: int
) -> dict[int, np.ndarray]:
    """Per winter w of ``folds`` (default: every winter of ``winters``) the thresholds
    (Table 2: I1 per lead) from the other winters' days.

    predicted_outcome (L, D): outcome of each lead's fc-LL trajectory at the reference free
    lift, 1/0/NaN (:func:`pipeline.stats.zones.zone_outcome`); actual_outcome (D,); winters
    (D,). Returns {w: I1 (L,)}, NaN where fewer than ``min_count`` predicted successes.
    """
    winters = np.asarray(winters)
    out = {}
    for w in np.unique(winters if folds is None else folds):
        train = winters != w
        res = outcome_indices(
            np.asarray(predicted_outcome)[:, train],
            np.asarray(actual_outcome)[train],
            delta=delta,
            min_count=min_count,
        )
        out[int(w)] = res.i1
    return out
