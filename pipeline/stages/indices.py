"""`indices`: reliability indices I1, I2 per source and decision thresholds per lead.

Morani et al. (2009) Sec. II.A (Table 1) and Sec. IV (Table 2, Eqs. 25-30). Reads
OUT/trajectories.nc, tags each trajectory of each history day as a success if it is inside a
release-zone rectangle at some altitude in [h1, h2] (crossings between grid altitudes
included), a failure if it reached h2 (or its ceiling) inside the data without that, and
unknown otherwise (it left the data first); compares every source with "actual" on the days
where both outcomes are known (the others are counted as ``n_unknown``), and writes
OUT/indices.csv and OUT/thresholds.csv (DESIGN 4.4).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.days import launch_hour
from pipeline.errors import DataError
from pipeline.io.atomic import write_csv_atomic
from pipeline.io.manifest import describe_inputs, update_manifest
from pipeline.io.products import ACTUAL, TrajectoryDB, history_mask, open_trajectories, skipped_days
from pipeline.outputs import INDICES_NAME, THRESHOLDS_NAME, synthetic_label
from pipeline.stats.indices import (
    ReliabilityIndices,
    decision_thresholds,
    forecast_lead_h,
    outcome_indices,
)
from pipeline.stats.zones import zone_outcome

PAPER_FORECAST_LEAD_H = 18
"""Table 1's "forecast data" are the forecasts available 18 h before launch."""


def tag_outcomes(cfg, db: TrajectoryDB, days: np.ndarray) -> np.ndarray:
    """Outcomes (source, day) of the selected days: 1.0 success, 0.0 failure, NaN unknown
    (:func:`pipeline.stats.zones.zone_outcome`: the trajectory left the data before h2
    without having been in the zone, or does not exist)."""
    t = cfg.target
    lat, lon, t_h = db.lat_deg[days], db.lon_deg[days], db.t_h_s[days]
    args = (db.altitude_m, t.altitude_min_m, t.altitude_max_m, t.zones)
    return zone_outcome(lat, lon, t_h, *args).T


def compute_indices(cfg, db: TrajectoryDB, days: np.ndarray):
    """(predicted source names, ReliabilityIndices, unknown (source,)) over the selected days;
    a day whose predicted or actual outcome is unknown leaves the 2x2 counts (``unknown``)."""
    outcome = tag_outcomes(cfg, db, days)
    act = db.index(ACTUAL)
    pred = [db.index(s) for s in db.predicted]
    valid = np.isfinite(outcome[pred]) & np.isfinite(outcome[act])[None, :]
    res = outcome_indices(
        outcome[pred], outcome[act], delta=cfg.stats.delta, min_count=cfg.stats.min_count
    )
    return db.predicted, res, (~valid).sum(axis=1)


def _num(x: float):
    return None if not math.isfinite(x) else round(float(x), 6)


def _status(reason: str) -> str:
    return reason or "ok"


def indices_table(sources, res: ReliabilityIndices, unknown, synthetic: bool) -> pd.DataFrame:
    """indices.csv: source, n, tp, fp, fn, tn, I1, I2, accuracy (+ conditional accuracies,
    and n_unknown: days left out of the counts because an outcome is unknown)."""
    rows = []
    for j, s in enumerate(sources):
        rows.append(
            {
                "source": s,
                "n": int(res.n[j]),
                "tp": int(res.tp[j]),
                "fp": int(res.fp[j]),
                "fn": int(res.fn[j]),
                "tn": int(res.tn[j]),
                "I1": _num(res.i1[j]),
                "I2": _num(res.i2[j]),
                "accuracy": _num(res.accuracy[j]),
                "n_I1": int(res.tp[j] + res.fp[j]),
                "accuracy_I1": _num(res.accuracy_i1[j]),
                "I1_status": _status(res.i1_reason[j]),
                "n_I2": int(res.tp[j] + res.fn[j]),
                "accuracy_I2": _num(res.accuracy_i2[j]),
                "I2_status": _status(res.i2_reason[j]),
                "n_unknown": int(unknown[j]),
                "synthetic": int(synthetic),
            }
        )
    return pd.DataFrame(rows)


def thresholds_table(sources, res: ReliabilityIndices, synthetic: bool) -> pd.DataFrame:
    """thresholds.csv: lead_h, threshold (= I1 of fc-LL) with its sample size and accuracy."""
    rows = [
        {
            "lead_h": lead,
            "threshold": _num(thr),
            "n_I1": int(res.tp[j] + res.fp[j]),
            "accuracy": _num(res.accuracy_i1[j]),
            "status": _status(res.i1_reason[j]),
            "synthetic": int(synthetic),
        }
        for lead, thr, j in decision_thresholds(sources, res)
    ]
    return pd.DataFrame(
        rows, columns=["lead_h", "threshold", "n_I1", "accuracy", "status", "synthetic"]
    )


def _fmt_index(value: float, n: int, eps: float, reason: str) -> str:
    if reason:
        return f"undefined (n={n})"
    return f"{value:6.1%} +-{eps:5.1%} (n={n})"


def forecast_source_for_table1(sources) -> str | None:
    """The forecast lead of Table 1: fc-18 as in the paper, else the lead nearest to 18 h."""
    leads = [
        (abs(lead_h - PAPER_FORECAST_LEAD_H), s)
        for s in sources
        if (lead_h := forecast_lead_h(s)) is not None
    ]
    return min(leads)[1] if leads else None


def summary_text(
    cfg, sources, res: ReliabilityIndices, unknown, n_days: int, synthetic: bool
) -> str:
    """The paper's Table 1 (sounding vs forecast) and Table 2 (thresholds per lead)."""
    c = cfg.stats
    lines = [
        f"indices: {cfg.site.name}, {n_days} history days" + synthetic_label(synthetic),
        f"accuracy: Hoeffding eps = sqrt(ln(2/delta)/(2 n)), delta = {c.delta}, n = cases "
        f"the index is conditioned on; undefined below min_count = {c.min_count}",
        "",
        "Table 1  Prediction reliability of sounding and forecast data",
        f"{'':<24}{'I1 (reliability)':<30}{'I2 (missed launch)':<30}{'tp fp fn tn':>16}"
        f"{'unknown':>9}",
    ]
    fc = forecast_source_for_table1(sources)
    picks = [("Sounding data", "sounding")] + ([(f"Forecast data ({fc})", fc)] if fc else [])
    for label, s in picks:
        if s not in sources:
            continue
        j = sources.index(s)
        i1 = _fmt_index(res.i1[j], int(res.tp[j] + res.fp[j]), res.accuracy_i1[j], res.i1_reason[j])
        i2 = _fmt_index(res.i2[j], int(res.tp[j] + res.fn[j]), res.accuracy_i2[j], res.i2_reason[j])
        counts = f"{res.tp[j]} {res.fp[j]} {res.fn[j]} {res.tn[j]}"
        lines.append(f"{label:<24}{i1:<30}{i2:<30}{counts:>16}{int(unknown[j]):>9}")
    lines += [
        "",
        "Table 2  Decision thresholds (I1 of the forecast-based prediction)",
        f"{'Forecast':<10}{'threshold':<30}",
    ]
    for lead, thr, j in decision_thresholds(sources, res):
        cell = _fmt_index(thr, int(res.tp[j] + res.fp[j]), res.accuracy_i1[j], res.i1_reason[j])
        lines.append(f"{-lead:>4d} h    {cell}")
    return "\n".join(lines)


def per_hour_tables(cfg, db: TrajectoryDB, hist: np.ndarray) -> tuple[pd.DataFrame, ...]:
    """indices.csv and thresholds.csv of a launch window: the tables of each launch hour's
    history days, a first column launch_hour_utc."""
    hour = launch_hour(db.day)
    tables: tuple[list, list] = ([], [])
    for h in cfg.schedule.window_hours:
        sources, res, unknown = compute_indices(cfg, db, hist & (hour == h))
        for out, table in zip(
            tables,
            (
                indices_table(sources, res, unknown, db.synthetic),
                thresholds_table(sources, res, db.synthetic),
            ),
            strict=True,
        ):
            out.append(table.assign(launch_hour_utc=h)[["launch_hour_utc", *table.columns]])
    return tuple(pd.concat(t, ignore_index=True) for t in tables)


def run(cfg, rep, **options) -> list[Path]:
    """Tag successes on history days; write OUT/indices.csv and OUT/thresholds.csv."""
    t0 = time.monotonic()
    db = open_trajectories(cfg)
    hist = history_mask(cfg, db)
    if not db.predicted:
        raise DataError(f'{db.path}: source: no prediction sources besides "{ACTUAL}"')
    sources, res, unknown = compute_indices(cfg, db, hist)
    if cfg.schedule.windowed:
        indices, thresholds = per_hour_tables(cfg, db, hist)
    else:
        indices = indices_table(sources, res, unknown, db.synthetic)
        thresholds = thresholds_table(sources, res, db.synthetic)
    written = [
        write_csv_atomic(indices, cfg.out_dir / INDICES_NAME),
        write_csv_atomic(thresholds, cfg.out_dir / THRESHOLDS_NAME),
    ]
    for path in written:
        rep.wrote(path)
    update_manifest(
        cfg,
        "indices",
        timing_s=time.monotonic() - t0,
        inputs=describe_inputs([db.path]),
        skipped=skipped_days(cfg, db),
        extra={"history_days": int(hist.sum()), "synthetic": db.synthetic},
    )
    rep.result(summary_text(cfg, sources, res, unknown, int(hist.sum()), db.synthetic))
    return written
