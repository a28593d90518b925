"""Gaussian fits of velocity errors and their normality tests (Morani et al. 2009, Sec. II.B).

The paper assumes e_east(h), e_north(h) Gaussian per altitude and checks it by comparing
empirical and Gaussian CDFs. Here, per column (e.g. per source and altitude), over the
samples (days) of one axis, NaN-aware and vectorised (no loop over columns):

- mean, standard deviation (ddof=1), number of finite samples;
- Lilliefors test (Kolmogorov-Smirnov distance to the Gaussian with the *estimated* mean and
  std), p-value from the Dallal & Wilkinson (1986) approximation extended above 0.1 by
  Stephens' polynomials, exactly as R's nortest::lillie.test; needs n >= 5;
- Anderson-Darling test with estimated parameters, modified statistic
  A* = A^2 (1 + 0.75/n + 2.25/n^2) and its p-value from D'Agostino & Stephens (1986,
  Table 4.9), as nortest::ad.test; needs n >= 8.

scipy 1.17 gives the same statistics (``scipy.stats.anderson``, ``kstest``) but only
interpolated table p-values per sample, or Monte Carlo p-values (``goodness_of_fit``) at
~1 s per column; the closed forms here agree with the latter (see tests/stages/test_fit_stats.py).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.special import log_ndtr, ndtr

LILLIEFORS_MIN_N = 5
ANDERSON_MIN_N = 8


@dataclass(frozen=True)
class GaussianFit:
    """Per-column fit: mean and std (ddof=1) in the samples' units, n finite samples."""

    mean: np.ndarray
    std: np.ndarray
    n: np.ndarray


@dataclass(frozen=True)
class NormalityTests:
    """Per-column normality tests: statistics and p-values (NaN where n is too small)."""

    lilliefors_d: np.ndarray
    lilliefors_p: np.ndarray
    anderson_a2_star: np.ndarray
    anderson_p: np.ndarray


def _samples_last(x, axis: int) -> np.ndarray:
    return np.moveaxis(np.asarray(x, dtype=np.float64), axis, -1)


def fit_gaussian(x, axis: int = 0) -> GaussianFit:
    """Mean, std (ddof=1) and count of the finite values of ``x`` along ``axis``.

    mean is NaN where n = 0 and std NaN where n < 2.
    """
    x = _samples_last(x, axis)
    finite = np.isfinite(x)
    n = finite.sum(axis=-1)
    total = np.where(finite, x, 0.0).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, total / n, np.nan)
        dev2 = np.where(finite, (x - mean[..., None]) ** 2, 0.0).sum(axis=-1)
        std = np.where(n > 1, np.sqrt(dev2 / (n - 1)), np.nan)
    return GaussianFit(mean=mean, std=std, n=n)


def lilliefors_pvalue(d, n):
    """p-value of the Lilliefors statistic ``d`` for sample size ``n`` (Dallal-Wilkinson 1986)."""
    d = np.asarray(d, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    big = n > 100
    kd = np.where(big, d * (n / 100.0) ** 0.49, d)
    nd = np.where(big, 100.0, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_dw = np.exp(
            -7.01256 * kd**2 * (nd + 2.78019)
            + 2.99587 * kd * np.sqrt(nd + 2.78019)
            - 0.122119
            + 0.974598 / np.sqrt(nd)
            + 1.67997 / nd
        )
        kk = (np.sqrt(n) - 0.01 + 0.85 / np.sqrt(n)) * d
    p_st = np.select(
        [kk <= 0.302, kk <= 0.5, kk <= 0.9, kk <= 1.31],
        [
            np.ones_like(kk),
            2.76773 - 19.828315 * kk + 80.709644 * kk**2 - 138.55152 * kk**3 + 81.218052 * kk**4,
            -4.901232 + 40.662806 * kk - 97.490286 * kk**2 + 94.029866 * kk**3 - 32.355711 * kk**4,
            6.198765 - 19.558097 * kk + 23.186922 * kk**2 - 12.234627 * kk**3 + 2.423045 * kk**4,
        ],
        default=0.0,
    )
    p = np.where(p_dw > 0.1, p_st, p_dw)
    return np.where(np.isfinite(d) & (n >= LILLIEFORS_MIN_N), np.clip(p, 0.0, 1.0), np.nan)


def anderson_pvalue(a2_star):
    """p-value of the modified Anderson-Darling statistic A* for a Gaussian with estimated
    mean and variance (D'Agostino & Stephens 1986, Table 4.9)."""
    a = np.asarray(a2_star, dtype=np.float64)
    p = np.select(
        [a < 0.2, a < 0.34, a < 0.6, a < 10.0],
        [
            1.0 - np.exp(-13.436 + 101.14 * a - 223.73 * a**2),
            1.0 - np.exp(-8.318 + 42.796 * a - 59.938 * a**2),
            np.exp(0.9177 - 4.279 * a - 1.38 * a**2),
            np.exp(1.2937 - 5.709 * a + 0.0186 * a**2),
        ],
        default=3.7e-24,
    )
    return np.where(np.isfinite(a), np.clip(p, 0.0, 1.0), np.nan)


def normality_tests(x, axis: int = 0, fit: GaussianFit | None = None) -> NormalityTests:
    """Lilliefors and Anderson-Darling tests of the finite values of ``x`` along ``axis``.

    ``fit`` (from :func:`fit_gaussian` on the same data) avoids recomputing mean and std.
    Columns with too few samples or zero spread get NaN statistics and p-values.
    """
    x = _samples_last(x, axis)
    fit = fit if fit is not None else fit_gaussian(x, axis=-1)
    n = fit.n
    m = x.shape[-1]
    xs = np.sort(x, axis=-1)  # NaNs sort last: the n finite samples come first
    ok = np.isfinite(fit.std) & (fit.std > 0)
    scale = np.where(ok, fit.std, 1.0)
    with np.errstate(invalid="ignore"):
        z = (xs - fit.mean[..., None]) / scale[..., None]
    j = np.arange(1, m + 1, dtype=np.float64)
    valid = j <= n[..., None]
    nf = np.maximum(n, 1)[..., None].astype(np.float64)

    cdf = ndtr(z)
    d_plus = np.where(valid, j / nf - cdf, -np.inf).max(axis=-1, initial=-np.inf)
    d_minus = np.where(valid, cdf - (j - 1) / nf, -np.inf).max(axis=-1, initial=-np.inf)
    d = np.where(ok & (n >= LILLIEFORS_MIN_N), np.maximum(d_plus, d_minus), np.nan)

    # A^2 = -n - (1/n) sum_j (2j - 1) [ln F(z_j) + ln(1 - F(z_{n+1-j}))]
    rev = np.clip(n[..., None] - j.astype(np.int64), 0, m - 1)
    log_sf_rev = np.take_along_axis(log_ndtr(-np.where(valid, z, 0.0)), rev, axis=-1)
    terms = np.where(valid, (2 * j - 1) * (log_ndtr(np.where(valid, z, 0.0)) + log_sf_rev), 0.0)
    nn = nf[..., 0]
    a2 = -nn - terms.sum(axis=-1) / nn
    a2_star = np.where(ok & (n >= ANDERSON_MIN_N), a2 * (1 + 0.75 / nn + 2.25 / nn**2), np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return NormalityTests(
            lilliefors_d=d,
            lilliefors_p=lilliefors_pvalue(d, n),
            anderson_a2_star=a2_star,
            anderson_p=anderson_pvalue(a2_star),
        )
