"""Reliability indices of predictions and decision thresholds (Morani et al. 2009, Sec. II.A, IV).

From the 2x2 table of predicted vs actual success over n days (tp: both succeed, fp: predicted
success and actual failure, fn: predicted failure and actual success, tn: both fail):

- I1 = Pr{actual success | predicted success} = tp / (tp + fp)  (prediction reliability);
- I2 = Pr{predicted failure | actual success} = fn / (tp + fn)  ("missed launch");
- accuracy of an index estimated from m conditioning cases (Hoeffding): with probability
  >= 1 - delta the error is below eps = sqrt(ln(2/delta) / (2 m)). The paper quotes it with m
  = all n trajectories (170 -> 10 % at delta = 0.1); the conditional indices really rest on
  tp + fp and tp + fn cases, so both are reported.
- An index whose conditioning count is below ``min_count`` is undefined (NaN with a reason),
  never a silent 0 or NaN.
- Decision thresholds (Table 2, Eqs. 25-30): I1 of the forecast-based prediction per lead.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np


def hoeffding_accuracy(n, delta: float = 0.1):
    """eps = sqrt(ln(2/delta) / (2 n)): Hoeffding bound on a frequency from n cases (NaN at 0)."""
    n = np.asarray(n, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(n > 0, np.sqrt(np.log(2.0 / delta) / (2.0 * n)), np.nan)


def undefined_reason(count: int, min_count: int, what: str) -> str:
    """ "" if an index resting on ``count`` cases is defined, else why not (one phrase)."""
    if count >= min_count:
        return ""
    return f"undefined (n={count}): {count} {what} < min_count {min_count}"


@dataclass(frozen=True)
class ReliabilityIndices:
    """Counts and indices per prediction source (arrays over the leading axis)."""

    n: np.ndarray
    tp: np.ndarray
    fp: np.ndarray
    fn: np.ndarray
    tn: np.ndarray
    i1: np.ndarray
    """NaN where undefined (see ``i1_reason``)."""
    i2: np.ndarray
    accuracy: np.ndarray
    """Hoeffding eps on all n days (the paper's bound)."""
    accuracy_i1: np.ndarray
    """eps on the tp + fp cases I1 rests on."""
    accuracy_i2: np.ndarray
    """eps on the tp + fn cases I2 rests on."""
    i1_reason: tuple[str, ...]
    """"" where I1 is defined, else why it is not."""
    i2_reason: tuple[str, ...]


def contingency(predicted_success, actual_success, valid=None):
    """2x2 counts (n, tp, fp, fn, tn) over the last axis (days).

    predicted_success : bool (..., day); actual_success : bool (day,) or (..., day);
    valid : bool like ``predicted_success`` (days where both trajectories exist), default all.
    """
    pred = np.asarray(predicted_success, dtype=bool)
    act = np.broadcast_to(np.asarray(actual_success, dtype=bool), pred.shape)
    valid = np.ones(pred.shape, bool) if valid is None else np.asarray(valid, dtype=bool)
    tp = (valid & pred & act).sum(axis=-1)
    fp = (valid & pred & ~act).sum(axis=-1)
    fn = (valid & ~pred & act).sum(axis=-1)
    tn = (valid & ~pred & ~act).sum(axis=-1)
    return tp + fp + fn + tn, tp, fp, fn, tn


def reliability_indices(
    predicted_success, actual_success, valid=None, *, delta: float = 0.1, min_count: int = 5
) -> ReliabilityIndices:
    """I1, I2, counts and Hoeffding accuracies per source (Sec. II.A); see module docstring.

    Shapes as :func:`contingency`, with the sources on the leading axis: (source, day).
    """
    n, tp, fp, fn, tn = contingency(predicted_success, actual_success, valid)
    n_i1, n_i2 = tp + fp, tp + fn
    with np.errstate(divide="ignore", invalid="ignore"):
        i1 = np.where(n_i1 >= min_count, tp / n_i1, np.nan)
        i2 = np.where(n_i2 >= min_count, fn / n_i2, np.nan)
    return ReliabilityIndices(
        n=n,
        tp=tp,
        fp=fp,
        fn=fn,
        tn=tn,
        i1=i1,
        i2=i2,
        accuracy=hoeffding_accuracy(n, delta),
        accuracy_i1=np.where(n_i1 >= min_count, hoeffding_accuracy(n_i1, delta), np.nan),
        accuracy_i2=np.where(n_i2 >= min_count, hoeffding_accuracy(n_i2, delta), np.nan),
        i1_reason=tuple(
            undefined_reason(int(c), min_count, "predicted successes") for c in np.ravel(n_i1)
        ),
        i2_reason=tuple(
            undefined_reason(int(c), min_count, "actual successes") for c in np.ravel(n_i2)
        ),
    )


def outcome_indices(
    predicted_outcome, actual_outcome, *, delta: float = 0.1, min_count: int = 5
) -> ReliabilityIndices:
    """:func:`reliability_indices` from outcomes 1/0/NaN: predicted (source, day), actual
    (day,); a day whose predicted or actual outcome is NaN (unknown) leaves the counts."""
    pred = np.asarray(predicted_outcome, dtype=float)
    act = np.asarray(actual_outcome, dtype=float)
    valid = np.isfinite(pred) & np.isfinite(act)
    return reliability_indices(pred == 1.0, act == 1.0, valid, delta=delta, min_count=min_count)


_LEAD = re.compile(r"^fc-(\d+)$")


def forecast_lead_h(source: str) -> int | None:
    """Lead in hours of a forecast source name "fc-LL", else None."""
    m = _LEAD.match(source)
    return int(m.group(1)) if m else None


def decision_thresholds(sources, indices: ReliabilityIndices):
    """Table 2: (lead_h, threshold = I1, index in ``sources``) per forecast source, by lead."""
    rows = [
        (forecast_lead_h(s), float(indices.i1[j]), j)
        for j, s in enumerate(sources)
        if forecast_lead_h(s) is not None
    ]
    return sorted(rows, key=lambda r: -r[0])
