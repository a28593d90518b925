"""Scores of the launch probabilities P_opt, with their uncertainty (DESIGN 4.7).

For probabilities p (P_opt) of the binary outcome o (the actual trajectory flown at f_opt
reached the zone in [h1, h2]):

- Brier score BS = mean (p - o)^2 and its skill against climatology, BSS = 1 - BS / UNC;
- the CORP decomposition (Dimitriadis, Gneiting & Jordan 2021, PNAS 118 e2016191118):
  the isotonic (PAV) recalibration CEP(p) of o on p, ties pooled, gives
  MCB = BS(p) - BS(CEP), DSC = BS(o_bar) - BS(CEP), UNC = BS(o_bar) = o_bar (1 - o_bar),
  so BS = MCB - DSC + UNC exactly;
- consistency bands of the CORP curve: the spread of CEP when the outcomes are redrawn as
  Bernoulli(p), i.e. under the hypothesis that p is calibrated, and the p-value of MCB
  under that hypothesis;
- ROC AUC (Mann-Whitney, ties counted half);
- 95 % block-bootstrap intervals: days resampled in blocks of one calendar week (every lead
  of a day, and neighbouring days, move together: they are not independent);
- relative economic value (Richardson 2000, QJRMS 126) of launching when P_opt is high
  enough, against alpha = C / L, the cost of a scrubbed day over the loss of a failed
  launch (the protective action is the scrub, the event the failure).

Pure numpy/scipy; pairs with a NaN probability or outcome are left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import isotonic_regression

BOOTSTRAP_RESAMPLES = 1000
INTERVAL_LEVEL = 0.95
BAND_RESAMPLES = 200
BAND_LEVEL = 0.90
WEEK = np.timedelta64(7, "D")


def finite_pairs(p, o, *more) -> tuple[np.ndarray, ...]:
    """(p, o, *more) flattened where p and o are both finite."""
    p = np.asarray(p, dtype=float).ravel()
    o = np.asarray(o, dtype=float).ravel()
    if p.shape != o.shape:
        raise ValueError(f"probabilities {p.shape} and outcomes {o.shape} differ in size")
    keep = np.isfinite(p) & np.isfinite(o)
    return (p[keep], o[keep], *(np.asarray(m).ravel()[keep] for m in more))


def brier(p, o) -> float:
    """Brier score mean (p - o)^2 of finite pairs (NaN when none). [-]"""
    p, o = finite_pairs(p, o)
    return float(np.mean((p - o) ** 2)) if p.size else float("nan")


def recalibrate(p, o, weights=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The CORP recalibration: (unique p ascending, CEP at each, weight at each).

    CEP is the isotonic (non-decreasing) least-squares fit of o on p by the pool-adjacent-
    violators algorithm (scipy.optimize.isotonic_regression), with equal p pooled first so
    that one forecast value gets one recalibrated value. ``weights`` (n,) per pair [-]."""
    p = np.asarray(p, dtype=float)
    o = np.asarray(o, dtype=float)
    w = np.ones_like(p) if weights is None else np.asarray(weights, dtype=float)
    x, inverse = np.unique(p, return_inverse=True)
    wx = np.bincount(inverse, weights=w, minlength=x.size)
    ox = np.bincount(inverse, weights=w * o, minlength=x.size)
    keep = wx > 0
    x, wx, ox = x[keep], wx[keep], ox[keep]
    cep = isotonic_regression(ox / wx, weights=wx, increasing=True).x
    return x, cep, wx


@dataclass(frozen=True)
class Corp:
    """The CORP decomposition of a Brier score: BS = MCB - DSC + UNC. [-]"""

    brier: float
    mcb: float
    dsc: float
    unc: float
    x: np.ndarray
    """Unique forecast values (ascending). [-]"""
    cep: np.ndarray
    """Recalibrated probability at each (the CORP reliability curve). [-]"""
    weight: np.ndarray
    """Pairs at each forecast value."""


def corp(p, o) -> Corp:
    """CORP decomposition of the Brier score of finite pairs (NaN fields when none)."""
    p, o = finite_pairs(p, o)
    if p.size == 0:
        nan, empty = float("nan"), np.array([])
        return Corp(nan, nan, nan, nan, empty, empty, empty)
    x, cep, w = recalibrate(p, o)
    inverse = np.searchsorted(x, p)
    bs = float(np.mean((p - o) ** 2))
    bs_cep = float(np.mean((cep[inverse] - o) ** 2))
    base = float(o.mean())
    unc = base * (1.0 - base)
    return Corp(bs, bs - bs_cep, unc - bs_cep, unc, x, cep, w)


def roc_auc(p, o) -> float:
    """Area under the ROC curve of p for o (Mann-Whitney U / (n1 n0), ties half); NaN when
    one class is absent."""
    p, o = finite_pairs(p, o)
    if p.size == 0:
        return float("nan")
    return float(weighted_auc(p, o, np.zeros(p.size, np.int64), np.ones((1, 1)))[0])


def weighted_auc(p, o, group, counts) -> np.ndarray:
    """ROC AUC of p (n,) for o (n,) when pair i counts ``counts[b, group[i]]`` times in
    resample b (counts (B, G)): the weighted probability that an event's p exceeds a
    non-event's, ties half. (B,) [-]"""
    x, inverse = np.unique(p, return_inverse=True)
    event = o == 1.0
    n_groups = counts.shape[1]
    pos_g, neg_g = np.zeros((n_groups, x.size)), np.zeros((n_groups, x.size))
    np.add.at(pos_g, (group[event], inverse[event]), 1.0)
    np.add.at(neg_g, (group[~event], inverse[~event]), 1.0)
    pos, neg = counts @ pos_g, counts @ neg_g  # (B, U) weights at each forecast value
    below = np.cumsum(neg, axis=1) - neg
    with np.errstate(invalid="ignore", divide="ignore"):
        return (pos * (below + 0.5 * neg)).sum(axis=1) / (pos.sum(axis=1) * neg.sum(axis=1))


def week_blocks(days) -> np.ndarray:
    """Block label of each launch datetime: its calendar week (Monday to Sunday)."""
    d = np.asarray(days, dtype="datetime64[D]")
    return ((d - np.datetime64("1970-01-05")) // WEEK).astype(np.int64)


def block_draws(blocks, n_resamples: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A block bootstrap: (block index of each pair (n,), draws (B, K)): each resample
    draws as many blocks as there are (K), with replacement; ``draws[b, k]`` is how often
    block k was drawn, the weight of its pairs in resample b."""
    labels, inverse = np.unique(np.asarray(blocks), return_inverse=True)
    rng = np.random.default_rng(seed)
    draws = rng.multinomial(labels.size, np.full(labels.size, 1.0 / labels.size), n_resamples)
    return inverse, draws.astype(float)


@dataclass(frozen=True)
class ScoreIntervals:
    """Scores of a sample and their block-bootstrap intervals (lo, hi) at ``level``."""

    n: int
    base_rate: float
    brier: tuple[float, float, float]
    bss: tuple[float, float, float]
    auc: tuple[float, float, float]
    corp: Corp


def _interval(values: np.ndarray, level: float) -> tuple[float, float]:
    ok = values[np.isfinite(values)]
    if ok.size == 0:
        return float("nan"), float("nan")
    a = (1.0 - level) / 2.0
    lo, hi = np.quantile(ok, [a, 1.0 - a])
    return float(lo), float(hi)


def scores_with_intervals(
    p,
    o,
    days,
    *,
    n_resamples: int = BOOTSTRAP_RESAMPLES,
    level: float = INTERVAL_LEVEL,
    seed: int = 0,
) -> ScoreIntervals:
    """Brier, BSS, ROC AUC and the CORP decomposition of the finite pairs, with percentile
    intervals from a bootstrap over calendar weeks of ``days`` (launch datetimes, one per
    pair). Fewer than two pairs or one week: NaN intervals."""
    p, o, days = finite_pairs(p, o, np.asarray(days, dtype="datetime64[ns]"))
    c = corp(p, o)
    n = int(p.size)
    nan2 = (float("nan"), float("nan"))
    bss = 1.0 - c.brier / c.unc if c.unc > 0 else float("nan")
    auc = roc_auc(p, o)
    blocks = week_blocks(days)
    if n < 2 or np.unique(blocks).size < 2:
        return ScoreIntervals(
            n, float(o.mean()) if n else float("nan"), (c.brier, *nan2), (bss, *nan2),
            (auc, *nan2), c,
        )  # fmt: skip
    group, draws = block_draws(blocks, n_resamples, seed)
    k = draws.shape[1]
    total = draws @ np.bincount(group, minlength=k)
    bs_b = draws @ np.bincount(group, weights=(p - o) ** 2, minlength=k) / total
    base_b = draws @ np.bincount(group, weights=o, minlength=k) / total
    unc_b = base_b * (1.0 - base_b)
    with np.errstate(invalid="ignore", divide="ignore"):
        bss_b = np.where(unc_b > 0, 1.0 - bs_b / unc_b, np.nan)
    auc_b = weighted_auc(p, o, group, draws)
    return ScoreIntervals(
        n,
        float(o.mean()),
        (c.brier, *_interval(bs_b, level)),
        (bss, *_interval(bss_b, level)),
        (auc, *_interval(auc_b, level)),
        c,
    )


@dataclass(frozen=True)
class ConsistencyBand:
    """The CORP curve with its consistency band under calibration, and MCB's p-value."""

    x: np.ndarray
    cep: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    weight: np.ndarray
    mcb: float
    mcb_pvalue: float
    """Share of resamples under calibration whose MCB reaches the observed one."""


def consistency_band(
    p, o, *, n_resamples: int = BAND_RESAMPLES, level: float = BAND_LEVEL, seed: int = 0
) -> ConsistencyBand:
    """CORP curve of the finite pairs and its pointwise ``level`` band: outcomes redrawn as
    Bernoulli(p) (p calibrated), recalibrated, quantiles of CEP at each forecast value."""
    p, o = finite_pairs(p, o)
    c = corp(p, o)
    if p.size == 0:
        return ConsistencyBand(c.x, c.cep, c.x, c.x, c.weight, c.mcb, float("nan"))
    rng = np.random.default_rng(seed)
    cep_b = np.empty((n_resamples, c.x.size))
    mcb_b = np.empty(n_resamples)
    inverse = np.searchsorted(c.x, p)
    for b in range(n_resamples):
        o_b = (rng.random(p.size) < p).astype(float)
        _, cep, _ = recalibrate(p, o_b)
        cep_b[b] = cep
        mcb_b[b] = np.mean((p - o_b) ** 2) - np.mean((cep[inverse] - o_b) ** 2)
    a = (1.0 - level) / 2.0
    lo, hi = np.quantile(cep_b, [a, 1.0 - a], axis=0)
    pvalue = float((np.sum(mcb_b >= c.mcb - 1e-12) + 1) / (n_resamples + 1))
    return ConsistencyBand(c.x, c.cep, lo, hi, c.weight, c.mcb, pvalue)


def decision_counts(decision, outcome, confirm: str, stop: str, board: str) -> dict[str, int]:
    """The decision table at the thresholds: confirms and how many succeeded, stops and how
    many failed, boards (outcomes 1/0/NaN; unknown outcomes count in n_confirm/n_stop only)."""
    d = np.asarray(decision, dtype=object)
    o = np.asarray(outcome, dtype=float)
    return {
        "n_confirm": int((d == confirm).sum()),
        "n_confirm_success": int(((d == confirm) & (o == 1.0)).sum()),
        "n_stop": int((d == stop).sum()),
        "n_stop_failure": int(((d == stop) & (o == 0.0)).sum()),
        "n_board": int((d == board).sum()),
    }


def hit_false_alarm(scrub, failure) -> tuple[float, float, float]:
    """(hit rate H, false-alarm rate F, base rate s of the failure) of scrub decisions
    (n,) bool against failures (n,) bool."""
    scrub = np.asarray(scrub, dtype=bool)
    failure = np.asarray(failure, dtype=bool)
    n_fail, n_ok = failure.sum(), (~failure).sum()
    h = (scrub & failure).sum() / n_fail if n_fail else float("nan")
    f = (scrub & ~failure).sum() / n_ok if n_ok else float("nan")
    return float(h), float(f), float(failure.mean()) if failure.size else float("nan")


def relative_value(hit_rate, false_alarm_rate, base_rate, cost_loss) -> np.ndarray:
    """Relative economic value V(alpha) of a scrub rule with hit rate H and false-alarm rate
    F for an event (failure) of base rate s (Richardson 2000, Eq. 8): (min(alpha, s) -
    F alpha (1 - s) + H s (1 - alpha) - s) / (min(alpha, s) - s alpha); 1 is perfect, 0 no
    better than climatology (always launch or always scrub). alpha (K,) = C / L. [-]"""
    a = np.asarray(cost_loss, dtype=float)
    s = float(base_rate)
    clim = np.minimum(a, s)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (clim - false_alarm_rate * a * (1 - s) + hit_rate * s * (1 - a) - s) / (clim - s * a)


def value_of_probability(p, o, cost_loss) -> np.ndarray:
    """Relative value (K,) of acting on P_opt: launch when P_opt >= 1 - alpha, the rule a
    calibrated P_opt makes optimal for cost/loss alpha (scrub when the failure probability
    1 - P_opt exceeds alpha); finite pairs only. [-]"""
    p, o = finite_pairs(p, o)
    failure = o == 0.0
    return np.array([relative_value(*hit_false_alarm(p < 1.0 - a, failure), a) for a in cost_loss])


def roc_points(p, o) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ROC curve of p for o: (hit rate, false-alarm rate, threshold), "yes" when p >=
    threshold, thresholds the unique p descending, from (0, 0) (threshold inf) to (1, 1)."""
    p, o = finite_pairs(p, o)
    thr = np.concatenate([[np.inf], np.unique(p)[::-1]])
    event = o == 1.0
    n1, n0 = max(int(event.sum()), 1), max(int((~event).sum()), 1)
    yes = p[None, :] >= thr[:, None]
    return (yes & event).sum(axis=1) / n1, (yes & ~event).sum(axis=1) / n0, thr
