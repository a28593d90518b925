"""The paper's own numbers with intervals (DESIGN 4.7): I1, I2 and the decision thresholds.

Morani et al. (2009) Sec. II.A quote the accuracy of an index from its sample size with
Hoeffding's bound, eps = sqrt(ln(2/delta) / (2 n)); beside it, the exact binomial
(Clopper-Pearson) interval of k successes in n, and, for the thresholds (Table 2: I1 of
fc-LL per lead), a block bootstrap over calendar weeks of the history days (neighbouring
days share their weather). Pure numpy/scipy.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import beta

from pipeline.stats.indices import hoeffding_accuracy
from pipeline.verification.decision_scores import block_draws


def hoeffding_interval(k, n, delta: float) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) = k/n -+ eps clipped to [0, 1], eps = sqrt(ln(2/delta) / (2 n)) (Hoeffding,
    holds with probability >= 1 - delta); NaN where n = 0. [-]"""
    k = np.asarray(k, dtype=float)
    n = np.asarray(n, dtype=float)
    eps = hoeffding_accuracy(n, delta)
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(n > 0, k / n, np.nan)
    return np.clip(rate - eps, 0.0, 1.0), np.clip(rate + eps, 0.0, 1.0)


def clopper_pearson(k, n, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Exact binomial interval (lo, hi) of k successes in n at ``level``: the beta
    quantiles B(a/2; k, n - k + 1) and B(1 - a/2; k + 1, n - k) (0 at k = 0, 1 at k = n);
    NaN where n = 0. [-]"""
    k = np.asarray(k, dtype=float)
    n = np.asarray(n, dtype=float)
    a = 1.0 - level
    with np.errstate(invalid="ignore", divide="ignore"):
        lo = np.where(k > 0, beta.ppf(a / 2, k, n - k + 1), 0.0)
        hi = np.where(k < n, beta.ppf(1 - a / 2, k + 1, n - k), 1.0)
    bad = ~(n > 0)
    return np.where(bad, np.nan, lo), np.where(bad, np.nan, hi)


def bootstrap_i1(
    predicted_outcome, actual_outcome, blocks, *, n_resamples: int, level: float, seed: int,
    min_count: int,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Block-bootstrap percentile interval (lo, hi) (S,) of I1 = tp / (tp + fp) per source.

    predicted_outcome (S, D), actual_outcome (D,): 1/0/NaN outcomes; blocks (D,): each
    day's block (a calendar week). A resample where I1 rests on fewer than ``min_count``
    predicted successes is left out (as indices leaves the index undefined). [-]"""
    pred = np.asarray(predicted_outcome, dtype=float)
    act = np.asarray(actual_outcome, dtype=float)
    group, draws = block_draws(blocks, n_resamples, seed)
    k = draws.shape[1]
    valid = np.isfinite(pred) & np.isfinite(act)
    tp_d = (valid & (pred == 1.0) & (act == 1.0)).astype(float)
    fp_d = (valid & (pred == 1.0) & (act == 0.0)).astype(float)
    tp_g = np.stack([np.bincount(group, weights=r, minlength=k) for r in tp_d])  # (S, K)
    fp_g = np.stack([np.bincount(group, weights=r, minlength=k) for r in fp_d])
    tp, fp = draws @ tp_g.T, draws @ fp_g.T  # (B, S)
    with np.errstate(invalid="ignore", divide="ignore"):
        i1 = np.where(tp + fp >= min_count, tp / (tp + fp), np.nan)
    a = (1.0 - level) / 2.0
    lo, hi = np.full(pred.shape[0], np.nan), np.full(pred.shape[0], np.nan)
    for s in range(pred.shape[0]):
        ok = i1[:, s][np.isfinite(i1[:, s])]
        if ok.size:
            lo[s], hi[s] = np.quantile(ok, [a, 1.0 - a])
    return lo, hi
