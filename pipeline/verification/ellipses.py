"""The dispersion ellipses verified (DESIGN 4.7): coverage against nominal, energy score.

- Coverage: the share of actual positions inside the Eq. (12) ellipse of nominal level p
  (50, 90, 99.73 %), per altitude band and source, pooled over the (day, altitude) pairs of
  the band, with an exact binomial (Clopper-Pearson) interval on the days tested (the
  altitudes of one day share its weather, so the days, not the pairs, are the sample size).
- Energy score (Gneiting & Raftery 2007, JASA 102 Eq. 22), ES = E|X - y| - E|X - X'| / 2,
  of the predicted position at an altitude (h1, h2): the statistical forecast N(prediction
  + centre shift, diag(sigma_e t_h)^2) of Eq. (12), drawn as a fixed ensemble, against the
  raw forecast (a point: ES is the distance to the actual position). [km]
Errors are in velocity-error space (Eq. 1: position error = e t_h), as in
:mod:`pipeline.stats.calibration`.
"""

from __future__ import annotations

import numpy as np

from pipeline.stats.dispersion import inside_error_ellipse, k_for_level
from pipeline.verification.intervals import clopper_pearson

ENSEMBLE_MEMBERS = 64
"""Members drawn from the statistical forecast for its energy score (the "fair" estimator,
unbiased for a finite ensemble; its cost grows with the square of the members)."""


def coverage_by_band(
    e_east, e_north, gaussians, band_masks, levels, *, level: float = 0.95
) -> dict[str, np.ndarray]:
    """Ellipse coverage per (band, source, level) with Clopper-Pearson intervals.

    e_east, e_north (D, S, A): velocity errors [m s-1]; gaussians: (mean_east, std_east,
    mean_north, std_north) each (D, S, A) or broadcastable, the centre applied (the means
    are the centre shift; zeros centre on the prediction) [m s-1]; band_masks (B, A) bool;
    levels (K,) nominal probabilities. Returns coverage, ci_lo, ci_hi (B, S, K), n_pairs and
    n_days (B, S).
    """
    m_e, s_e, m_n, s_n = (np.asarray(g, dtype=float) for g in gaussians)
    usable = np.isfinite(e_east) & np.isfinite(e_north) & np.isfinite(s_e) & np.isfinite(s_n)
    inside = np.stack(
        [
            usable & inside_error_ellipse(e_east, e_north, s_e, s_n, k_for_level(p), m_e, m_n)
            for p in levels
        ],
        axis=-1,
    )  # (D, S, A, K)
    masks = np.asarray(band_masks, dtype=bool)
    n_pairs = np.einsum("dsa,ba->bs", usable.astype(float), masks)
    hits = np.einsum("dsak,ba->bsk", inside.astype(float), masks)
    tested_day = np.einsum("dsa,ba->dsb", usable.astype(float), masks) > 0
    n_days = tested_day.sum(axis=0).T  # (B, S)
    with np.errstate(invalid="ignore", divide="ignore"):
        coverage = np.where(n_pairs[..., None] > 0, hits / n_pairs[..., None], np.nan)
    k_days = np.round(np.nan_to_num(coverage) * n_days[..., None])
    lo, hi = clopper_pearson(k_days, np.broadcast_to(n_days[..., None], k_days.shape), level)
    return {"coverage": coverage, "ci_lo": lo, "ci_hi": hi, "n_pairs": n_pairs, "n_days": n_days}


def standard_ensemble(members: int = ENSEMBLE_MEMBERS, seed: int = 0) -> np.ndarray:
    """(M, 2) standard-normal draws, centred and scaled to unit sample std per axis, so
    that the ensemble's spread is the Gaussian's."""
    z = np.random.default_rng(seed).standard_normal((members, 2))
    return (z - z.mean(axis=0)) / z.std(axis=0)


def energy_scores(error_east_m, error_north_m, shift_m, spread_m) -> tuple[float, float, int]:
    """(ES of the statistical forecast, ES of the raw forecast, n) averaged over the finite
    cases. [km]

    error_east_m, error_north_m (N,): actual minus predicted position [m]; shift_m (N, 2):
    the statistical forecast's centre shift (mean error t_h, or zeros) [m]; spread_m (N, 2):
    its std sigma_e t_h east and north [m].
    """
    obs = np.stack([error_east_m, error_north_m], axis=-1) / 1e3
    shift = np.asarray(shift_m, dtype=float) / 1e3
    spread = np.asarray(spread_m, dtype=float) / 1e3
    ok = np.isfinite(obs).all(axis=-1) & np.isfinite(shift).all(axis=-1)
    ok &= np.isfinite(spread).all(axis=-1)
    if not ok.any():
        return float("nan"), float("nan"), 0
    es_stat = fair_energy_score(obs[ok], shift[ok], spread[ok], standard_ensemble())
    es_raw = np.hypot(obs[ok, 0], obs[ok, 1])
    return float(np.mean(es_stat)), float(np.mean(es_raw)), int(ok.sum())


def fair_energy_score(obs, shift, spread, z) -> np.ndarray:
    """The fair (unbiased) energy score at obs (N, 2) of the ensembles x = shift + spread z
    (shift, spread (N, 2), the standard ensemble z (M, 2)): mean_m |x_m - y| -
    sum_{m<j} |x_m - x_j| / (M (M - 1)) (Gneiting & Raftery 2007 Eq. 22 with E|X - X'|
    estimated over the M (M - 1) ordered pairs). The pair distances are those of z scaled
    per axis by spread: no (N, M, M) array."""
    m = z.shape[0]
    ens = shift[:, None, :] + spread[:, None, :] * z[None]  # (N, M, 2)
    to_obs = np.hypot(*np.moveaxis(ens - obs[:, None, :], -1, 0)).mean(axis=1)
    i, j = np.triu_indices(m, 1)
    dz = z[i] - z[j]  # (P, 2)
    pairs = np.hypot(spread[:, None, 0] * dz[None, :, 0], spread[:, None, 1] * dz[None, :, 1])
    return to_obs - pairs.sum(axis=1) / (m * (m - 1))
