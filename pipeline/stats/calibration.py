"""Calibration of the dispersion ellipses: how often the actual position falls inside (Eq. 12).

For each source and altitude, the fraction of days whose actual position lies inside the
ellipse of nominal level p (50 %, 90 %, 99.73 %) predicted for that day, next to p. The
position test is done in velocity-error space ((e - mean)/sigma summed in squares <= k(p)^2),
which is the same as testing the actual lat/lon against the Eq. (12) ellipse.

Out of sample: the days are split into k contiguous blocks in time order (k-fold by blocks,
default 5); the statistics used for the days of a block are fitted on the other blocks only.
Contiguous blocks keep the synoptic autocorrelation of neighbouring days out of the fit
(a random k-fold would put yesterday in the fit of today). With the statistics of a
separate period (history fit, campaign test) :func:`coverage_counts` gives the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.stats.dispersion import PAPER_LEVEL, inside_error_ellipse, k_for_level
from pipeline.stats.gaussian import GaussianFit, fit_gaussian

CALIBRATION_LEVELS = (0.5, 0.9, PAPER_LEVEL)
CALIBRATION_FOLDS = 5


@dataclass(frozen=True)
class Coverage:
    """inside (..., level): days inside the ellipse; tested (...): days tested."""

    inside: np.ndarray
    tested: np.ndarray

    @property
    def fraction(self) -> np.ndarray:
        """inside / tested, NaN where nothing was tested."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(
                self.tested[..., None] > 0, self.inside / self.tested[..., None], np.nan
            )


def block_folds(n_days: int, n_folds: int = CALIBRATION_FOLDS) -> np.ndarray:
    """Fold label (0..k-1) of each of ``n_days`` time-sorted days: k contiguous blocks."""
    k = max(1, min(n_folds, n_days))
    return np.arange(n_days) * k // max(n_days, 1)


def coverage_counts(
    e_east,
    e_north,
    fit_east: GaussianFit,
    fit_north: GaussianFit,
    levels=CALIBRATION_LEVELS,
    bias_corrected: bool = False,
) -> Coverage:
    """Days inside the ellipse of each level, with given fits (day axis first).

    e_east, e_north : velocity errors (day, ...). [m s-1]
    fit_east, fit_north : fits of shape (...); ``bias_corrected`` centres on the fitted mean.
    """
    e_east = np.asarray(e_east, dtype=np.float64)
    e_north = np.asarray(e_north, dtype=np.float64)
    usable = (
        np.isfinite(e_east)
        & np.isfinite(e_north)
        & np.isfinite(fit_east.std)
        & np.isfinite(fit_north.std)
    )
    m_e = fit_east.mean if bias_corrected else 0.0
    m_n = fit_north.mean if bias_corrected else 0.0
    inside = np.stack(
        [
            (
                usable
                & inside_error_ellipse(
                    e_east, e_north, fit_east.std, fit_north.std, k_for_level(p), m_e, m_n
                )
            ).sum(axis=0)
            for p in levels
        ],
        axis=-1,
    )
    return Coverage(inside=inside, tested=usable.sum(axis=0))


def coverage_cross_validated(
    e_east,
    e_north,
    levels=CALIBRATION_LEVELS,
    n_folds: int = CALIBRATION_FOLDS,
    bias_corrected: bool = False,
) -> Coverage:
    """Out-of-sample coverage by k-fold over contiguous blocks of days (day axis first).

    e_east, e_north : velocity errors (day, ...) with days in time order. [m s-1]
    """
    e_east = np.asarray(e_east, dtype=np.float64)
    e_north = np.asarray(e_north, dtype=np.float64)
    folds = block_folds(e_east.shape[0], n_folds)
    inside = np.zeros(e_east.shape[1:] + (len(levels),), dtype=np.int64)
    tested = np.zeros(e_east.shape[1:], dtype=np.int64)
    for f in np.unique(folds):
        train, test = folds != f, folds == f
        part = coverage_counts(
            e_east[test],
            e_north[test],
            fit_gaussian(e_east[train]),
            fit_gaussian(e_north[train]),
            levels,
            bias_corrected,
        )
        inside += part.inside
        tested += part.tested
    return Coverage(inside=inside, tested=tested)


def coverage_error(fraction, tested, levels, altitude_mask) -> np.ndarray:
    """Mean |pooled coverage - nominal level| per leading entry (e.g. per ellipse centre).

    fraction (..., source, altitude, level): coverage; tested (source, altitude): cases;
    levels (level,): nominal probabilities; altitude_mask (altitude,): the altitudes pooled.
    Coverage is pooled over sources and the masked altitudes (weighted by the cases), then
    the absolute deviation from each nominal level is averaged. Returns (...) [-].
    """
    frac = np.asarray(fraction, dtype=np.float64)[..., altitude_mask, :]
    n = np.asarray(tested, dtype=np.float64)[:, altitude_mask]
    hits = np.nansum(frac * n[..., None], axis=(-3, -2))
    total = n.sum()
    pooled = hits / total if total else np.full(hits.shape, np.nan)
    return np.mean(np.abs(pooled - np.asarray(levels, dtype=np.float64)), axis=-1)
