"""`verify-decisions`: how far a board can trust P_opt and a "confirm" (DESIGN 4.7).

Reads the decisions of the campaign (OUT/decisions.csv), of the history in sample
(OUT/optimize_history.csv ``p_opt``) and out of sample (OUT/decisions_cv.csv: leave one
winter out, written by `optimize`), the trajectories, statistics and thresholds, and writes
under OUT/verify (atomically):

- decision_report.csv: per sample (history_cv, history_in_sample, campaign) and lead (and
  ``all``): Brier score, skill against the sample's climatology, the CORP decomposition,
  ROC AUC, 95 % week-block bootstrap intervals, the decision table at the thresholds;
- reliability.csv: the CORP curve (isotonic recalibration) with its 90 % consistency band
  under calibration and MCB's p-value; roc.csv: the ROC curve;
- value.csv: relative economic value against the cost/loss ratio alpha of a scrubbed day to
  a failed launch, of acting on P_opt and of the procedure's confirm, with each lead's
  threshold (for history_cv the mean of its winters' thresholds) as its operating point
  alpha = 1 - threshold;
- indices_intervals.csv: I1 and I2 (Table 1) with Hoeffding and Clopper-Pearson intervals,
  the thresholds (Table 2) with week-block bootstrap intervals;
- ellipses.csv: Eq. (12) coverage against nominal per altitude band and lead, with
  Clopper-Pearson intervals; energy.csv: energy score at h1 and h2 of the statistical
  ellipse and of the raw forecast;
- report.html (one self-contained page) and OUT/recordings/verification.rrd.

Unknown and pending outcomes and no-data decisions leave the scores (they are counted in
the decision table); a sample with fewer than two pairs has no intervals, an absent one
(no history file) has n = 0.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.constants import R_EARTH_M
from pipeline.days import altitude_grid, campaign_days, history_days, launch_hour
from pipeline.io import products
from pipeline.io.atomic import write_csv_atomic, write_text_atomic
from pipeline.io.manifest import update_manifest
from pipeline.outputs import (
    BOARD,
    CONFIRM,
    DECISION_REPORT_NAME,
    DECISIONS_CV_NAME,
    DECISIONS_NAME,
    ERROR_STATS_NAME,
    HISTORY_NAME,
    RECORDINGS_DIR,
    REPORT_HTML_NAME,
    STOP,
    THRESHOLDS_NAME,
    VALUE_NAME,
    VERIFICATION_RECORDING,
    VERIFY_DIR,
    VERIFY_RELIABILITY_NAME,
    lead_source,
    synthetic_label,
)
from pipeline.stats.dispersion import PAPER_LEVEL
from pipeline.stats.indices import outcome_indices
from pipeline.stats.velocity import east_radius_m
from pipeline.stats.zones import zone_outcome
from pipeline.verification import decision_scores as ds
from pipeline.verification.cross_validation import fold_statistics, winter_of
from pipeline.verification.ellipses import coverage_by_band, energy_scores
from pipeline.verification.html import report_page
from pipeline.verification.intervals import bootstrap_i1, clopper_pearson, hoeffding_interval

SAMPLES = ("history_cv", "history_in_sample", "campaign")
REPORT_COLUMNS = (
    "sample", "lead_h", "n", "base_rate", "brier", "brier_lo", "brier_hi", "bss", "bss_lo",
    "bss_hi", "mcb", "dsc", "unc", "auc", "auc_lo", "auc_hi", "n_confirm",
    "n_confirm_success", "n_stop", "n_stop_failure", "n_board",
)  # fmt: skip
"""decision_report.csv, exactly as DESIGN 4.7."""
COST_LOSS = np.round(np.arange(0.01, 1.0, 0.01), 2)
"""Cost/loss ratios alpha of value.csv."""
ELLIPSE_LEVELS = (0.5, 0.9, PAPER_LEVEL)


SAMPLE_COLUMNS = ("day", "lead_h", "p", "outcome", "decision", "threshold")


def read_sample(path: Path, p_column: str, rep) -> pd.DataFrame:
    """(day, lead_h, p, outcome 1/0/NaN, decision, threshold) of a decisions-like CSV; no
    rows (and a warning) when the file is absent."""
    if not path.exists():
        rep.warn(f"verify-decisions: {path} absent (run optimize without --day): sample empty")
        return pd.DataFrame(columns=list(SAMPLE_COLUMNS))
    df = products.read_decisions_csv(path, ["day", "lead_h", p_column, "decision", "threshold"])
    return pd.DataFrame(
        {
            "day": df["day"].to_numpy("datetime64[ns]"),
            "lead_h": df["lead_h"].astype(int).to_numpy(),
            "p": df[p_column].astype(float).to_numpy(),
            "outcome": products.outcome_value(df["actual_success"]),
            "decision": df["decision"].to_numpy(object),
            "threshold": df["threshold"].astype(float).to_numpy(),
        }
    )


def groups(df: pd.DataFrame, leads) -> list[tuple[str, pd.DataFrame]]:
    """("all", df) then (lead, rows of that lead) for each lead."""
    return [("all", df)] + [(str(int(lead)), df[df["lead_h"] == lead]) for lead in leads]


def report_row(sample: str, lead: str, df: pd.DataFrame) -> dict:
    """One decision_report.csv row."""
    p, o = df["p"].to_numpy(float), df["outcome"].to_numpy(float)
    s = ds.scores_with_intervals(p, o, df["day"].to_numpy("datetime64[ns]"))
    counts = ds.decision_counts(df["decision"].to_numpy(), o, CONFIRM, STOP, BOARD)
    return {
        "sample": sample,
        "lead_h": lead,
        "n": s.n,
        "base_rate": s.base_rate,
        "brier": s.brier[0],
        "brier_lo": s.brier[1],
        "brier_hi": s.brier[2],
        "bss": s.bss[0],
        "bss_lo": s.bss[1],
        "bss_hi": s.bss[2],
        "mcb": s.corp.mcb,
        "dsc": s.corp.dsc,
        "unc": s.corp.unc,
        "auc": s.auc[0],
        "auc_lo": s.auc[1],
        "auc_hi": s.auc[2],
        **counts,
    }


def curve_rows(sample: str, lead: str, df: pd.DataFrame):
    """(reliability rows, roc rows, value rows) of one sample and lead."""
    p, o = df["p"].to_numpy(float), df["outcome"].to_numpy(float)
    if not (np.isfinite(p) & np.isfinite(o)).any():
        return [], [], []
    band = ds.consistency_band(p, o)
    rel = [
        {"sample": sample, "lead_h": lead, "p": x, "cep": c, "band_lo": lo, "band_hi": hi,
         "n": int(w), "mcb": band.mcb, "mcb_pvalue": band.mcb_pvalue}
        for x, c, lo, hi, w in zip(band.x, band.cep, band.lo, band.hi, band.weight, strict=True)
    ]  # fmt: skip
    pod, pofd, thr = ds.roc_points(p, o)
    roc = [
        {"sample": sample, "lead_h": lead, "threshold": t, "pod": h, "pofd": f}
        for t, h, f in zip(thr, pod, pofd, strict=True)
    ]
    known = np.isfinite(p) & np.isfinite(o)
    v_p = ds.value_of_probability(p[known], o[known], COST_LOSS)
    scrub = df["decision"].to_numpy()[known] != CONFIRM
    v_c = ds.relative_value(*ds.hit_false_alarm(scrub, o[known] == 0.0), COST_LOSS)
    thresholds = df["threshold"].to_numpy()
    thr_mean = float(np.nanmean(thresholds)) if np.isfinite(thresholds).any() else np.nan
    value = [
        {"sample": sample, "lead_h": lead, "cost_loss": a, "value_p_opt": vp,
         "value_confirm": vc, "threshold": thr_mean if lead != "all" else np.nan,
         "threshold_cost_loss": 1.0 - thr_mean if lead != "all" else np.nan}
        for a, vp, vc in zip(COST_LOSS, v_p, v_c, strict=True)
    ]  # fmt: skip
    return rel, roc, value


def trajectory_outcomes(cfg, db, days_mask, sources) -> tuple[np.ndarray, np.ndarray]:
    """(outcomes (S, D) of ``sources``, actual (D,)) of the selected days, 1/0/NaN."""
    t = cfg.target
    outcome = zone_outcome(
        db.lat_deg[days_mask], db.lon_deg[days_mask], db.t_h_s[days_mask], db.altitude_m,
        t.altitude_min_m, t.altitude_max_m, t.zones,
    )  # fmt: skip
    return outcome[:, [db.index(s) for s in sources]].T, outcome[:, db.index(products.ACTUAL)]


def indices_table(cfg, db, hist, thresholds, leads) -> pd.DataFrame:
    """I1, I2 per source with Hoeffding (1 - delta) and Clopper-Pearson (95 %) intervals;
    per lead the threshold with its week-block bootstrap interval (95 %)."""
    sources = db.predicted
    pred, act = trajectory_outcomes(cfg, db, hist, sources)
    res = outcome_indices(pred, act, delta=cfg.stats.delta, min_count=cfg.stats.min_count)
    n1, n2 = res.tp + res.fp, res.tp + res.fn
    h1_lo, h1_hi = hoeffding_interval(res.tp, n1, cfg.stats.delta)
    c1_lo, c1_hi = clopper_pearson(res.tp, n1)
    h2_lo, h2_hi = hoeffding_interval(res.fn, n2, cfg.stats.delta)
    c2_lo, c2_hi = clopper_pearson(res.fn, n2)
    b_lo, b_hi = bootstrap_i1(
        pred, act, ds.week_blocks(db.day[hist]), n_resamples=ds.BOOTSTRAP_RESAMPLES,
        level=ds.INTERVAL_LEVEL, seed=0, min_count=cfg.stats.min_count,
    )  # fmt: skip
    by_source = {lead_source(lead): thr for lead, thr in zip(leads, thresholds, strict=True)}
    rows = []
    for j, s in enumerate(sources):
        rows.append(
            {"source": s, "n": int(res.n[j]), "tp": int(res.tp[j]), "fp": int(res.fp[j]),
             "fn": int(res.fn[j]), "tn": int(res.tn[j]),
             "I1": res.i1[j], "I1_hoeffding_lo": h1_lo[j], "I1_hoeffding_hi": h1_hi[j],
             "I1_cp_lo": c1_lo[j], "I1_cp_hi": c1_hi[j],
             "I2": res.i2[j], "I2_hoeffding_lo": h2_lo[j], "I2_hoeffding_hi": h2_hi[j],
             "I2_cp_lo": c2_lo[j], "I2_cp_hi": c2_hi[j],
             "threshold": by_source.get(s, np.nan),
             "threshold_boot_lo": b_lo[j] if s in by_source else np.nan,
             "threshold_boot_hi": b_hi[j] if s in by_source else np.nan,
             "hoeffding_delta": cfg.stats.delta}
        )  # fmt: skip
    return pd.DataFrame(rows)


def altitude_bands(altitude_m: np.ndarray, h1_m: float, h2_m: float):
    """(labels, masks (B, A)): 5-km bands below 15 km, 15 km to h1, [h1, h2], above h2."""
    edges = [altitude_m[0] - 1.0, 5000.0, 10000.0, 15000.0, h1_m]
    labels, masks = [], []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        m = (altitude_m > lo) & (altitude_m <= hi) & (altitude_m < h1_m)
        if m.any():
            labels.append(f"{max(lo, 0) / 1e3:.0f}-{hi / 1e3:.0f} km")
            masks.append(m)
    labels.append(f"{h1_m / 1e3:g}-{h2_m / 1e3:g} km (h1-h2)")
    masks.append((altitude_m >= h1_m) & (altitude_m <= h2_m))
    if (altitude_m > h2_m).any():
        labels.append(f"{h2_m / 1e3:g}-{altitude_m[-1] / 1e3:g} km")
        masks.append(altitude_m > h2_m)
    return labels, np.array(masks)


def per_day_gaussians(stats_of_day) -> tuple[np.ndarray, ...]:
    """(mean_east, std_east, mean_north, std_north) (D, S, A) of a list of per-day
    statistics, the centre applied."""
    return tuple(np.stack(g) for g in zip(*(s.gaussians() for s in stats_of_day), strict=True))


def ellipse_tables(cfg, db, leads, alt, hour=None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """ellipses.csv and energy.csv: history days out of sample (the other winters'
    statistics), campaign days with the statistics of the whole history; the launches at
    ``hour`` UTC of a launch window (None: every launch, no window)."""
    sources = [lead_source(lead) for lead in leads]
    path = cfg.out_dir / ERROR_STATS_NAME
    stats = products.read_error_stats(path, sources, alt, centre=cfg.stats.centre, launch_hour=hour)
    days, e_east, e_north = products.read_velocity_errors(path, sources)
    at = np.ones(days.size, bool) if hour is None else launch_hour(days) == hour
    months = cfg.schedule.season_months
    hist = np.isin(days, history_days(cfg)) & at
    winters = winter_of(days, months)
    folds = fold_statistics(e_east[hist], e_north[hist], winters[hist], stats, winters)
    camp = ~hist & np.isin(days, campaign_days(cfg)) & at
    labels, masks = altitude_bands(alt, cfg.target.altitude_min_m, cfg.target.altitude_max_m)
    t = cfg.target
    h_index = [int(np.argmin(np.abs(alt - h))) for h in (t.altitude_min_m, t.altitude_max_m)]
    in_db = {d: i for i, d in enumerate(db.day)}
    act = db.index(products.ACTUAL)
    cov_rows, es_rows = [], []
    for sample, mask, of_day in (
        ("history_cv", hist, lambda d: folds[int(winter_of([d], months)[0])]),
        ("campaign", camp, lambda d: stats),
    ):
        sel = np.flatnonzero(mask)
        if sel.size == 0:
            continue
        gauss = per_day_gaussians([of_day(days[i]) for i in sel])
        cov = coverage_by_band(e_east[sel], e_north[sel], gauss, masks, ELLIPSE_LEVELS)
        for b, label in enumerate(labels):
            for s, lead in enumerate(leads):
                for k, lv in enumerate(ELLIPSE_LEVELS):
                    cov_rows.append(
                        {"sample": sample, "lead_h": int(lead), "band": label, "level": lv,
                         "coverage": cov["coverage"][b, s, k], "ci_lo": cov["ci_lo"][b, s, k],
                         "ci_hi": cov["ci_hi"][b, s, k], "n_days": int(cov["n_days"][b, s]),
                         "n_pairs": int(cov["n_pairs"][b, s])}
                    )  # fmt: skip
        rows = np.array([in_db.get(d, -1) for d in days[sel]])
        ok = rows >= 0
        for s, lead in enumerate(leads):
            j = db.index(sources[s])
            for a in h_index:
                lat_p, lon_p = db.lat_deg[rows[ok], j, a], db.lon_deg[rows[ok], j, a]
                t_h = db.t_h_s[rows[ok], j, a]
                d_east = np.deg2rad(db.lon_deg[rows[ok], act, a] - lon_p) * east_radius_m(lat_p)
                d_north = np.deg2rad(db.lat_deg[rows[ok], act, a] - lat_p) * R_EARTH_M
                m_e, s_e, m_n, s_n = (g[ok, s, a] for g in gauss)
                es_stat, es_raw, n = energy_scores(
                    d_east, d_north, np.stack([m_e * t_h, m_n * t_h], -1),
                    np.stack([s_e * t_h, s_n * t_h], -1),
                )  # fmt: skip
                es_rows.append(
                    {"sample": sample, "lead_h": int(lead), "altitude_m": float(alt[a]), "n": n,
                     "es_ellipse_km": es_stat, "es_raw_km": es_raw,
                     "skill": 1.0 - es_stat / es_raw if es_raw > 0 else np.nan}
                )  # fmt: skip
    return pd.DataFrame(cov_rows), pd.DataFrame(es_rows)


def summary_text(report: pd.DataFrame, synthetic: bool) -> str:
    """decision_report.csv's pooled rows: in sample against out of sample, campaign."""
    lines = [
        "verify-decisions: scores of P_opt with 95 % week-block bootstrap intervals"
        + synthetic_label(synthetic),
        f"{'sample':<19}{'lead':>5}{'n':>6}{'Brier [95 %]':>24}{'BSS [95 %]':>24}"
        f"{'MCB':>7}{'DSC':>7}{'UNC':>7}{'AUC [95 %]':>22}",
    ]
    for _, r in report.iterrows():
        if r["n"] == 0:
            lines.append(f"{r['sample']:<19}{r['lead_h']:>5}{0:>6}  (no verified pairs)")
            continue
        lines.append(
            f"{r['sample']:<19}{r['lead_h']:>5}{int(r['n']):>6}"
            f"{r['brier']:>9.3f} [{r['brier_lo']:.3f}, {r['brier_hi']:.3f}]"
            f"{r['bss']:>9.3f} [{r['bss_lo']:.3f}, {r['bss_hi']:.3f}]"
            f"{r['mcb']:>7.3f}{r['dsc']:>7.3f}{r['unc']:>7.3f}"
            f"{r['auc']:>8.3f} [{r['auc_lo']:.3f}, {r['auc_hi']:.3f}]"
        )
    pooled = report[report["lead_h"] == "all"].set_index("sample")
    if {"history_cv", "history_in_sample"} <= set(pooled.index):
        gap = pooled.loc["history_cv", "brier"] - pooled.loc["history_in_sample", "brier"]
        lines.append(f"optimism of the in-sample history (Brier out - in, all leads): {gap:+.4f}")
    return "\n".join(lines)


def run(cfg, rep, **_options) -> list[Path]:
    """Verify the decisions in and out of sample; write OUT/verify/* and the recording."""
    from pipeline.recording.verification import VerificationData, write_verification_recording

    t0 = time.monotonic()
    out = cfg.out_dir
    leads = np.array(cfg.schedule.leads_longest_first, dtype=np.int64)
    alt = altitude_grid(cfg.stats, cfg.site.altitude_m)
    samples = {
        "history_cv": read_sample(out / DECISIONS_CV_NAME, "p_opt", rep),
        "history_in_sample": read_sample(out / HISTORY_NAME, "p_opt", rep),
        "campaign": read_sample(products.need(out / DECISIONS_NAME), "p_opt", rep),
    }
    report, rel, roc, value = [], [], [], []
    for name in SAMPLES:
        for lead, sub in groups(samples[name], leads):
            report.append(report_row(name, lead, sub))
            r, c, v = curve_rows(name, lead, sub)
            rel += r
            roc += c
            value += v
    report_df = pd.DataFrame(report, columns=list(REPORT_COLUMNS))
    rel_df, roc_df, value_df = pd.DataFrame(rel), pd.DataFrame(roc), pd.DataFrame(value)
    db = products.open_trajectories(cfg)
    hist = products.history_mask(cfg, db)
    parts = []
    for hour in cfg.schedule.window_hours if cfg.schedule.windowed else (None,):
        at = np.ones(db.day.size, bool) if hour is None else launch_hour(db.day) == hour
        thresholds = products.read_thresholds(out / THRESHOLDS_NAME, leads, launch_hour=hour)
        per_hour = (
            indices_table(cfg, db, hist & at, thresholds, leads),
            *ellipse_tables(cfg, db, leads, alt, hour),
        )
        if hour is not None:  # a launch window: the tables of each hour, named
            per_hour = tuple(t.assign(launch_hour_utc=hour) for t in per_hour)
        parts.append(per_hour)
    indices_df, ellipses_df, energy_df = (
        pd.concat([p[i] for p in parts], ignore_index=True) for i in range(3)
    )
    # the page and the recording show one launch hour of a window: the first (the CSVs hold all)
    shown = parts[0]
    synthetic = products.outputs_synthetic(cfg)
    vdir = out / VERIFY_DIR
    tables = {
        DECISION_REPORT_NAME: report_df,
        VERIFY_RELIABILITY_NAME: rel_df,
        "roc.csv": roc_df,
        VALUE_NAME: value_df,
        "indices_intervals.csv": indices_df,
        "ellipses.csv": ellipses_df,
        "energy.csv": energy_df,
    }
    written = [write_csv_atomic(df, vdir / name) for name, df in tables.items()]
    fields = dict(
        report=report_df, reliability=rel_df, roc=roc_df, value=value_df,
        indices=shown[0], ellipses=shown[1], energy=shown[2], synthetic=synthetic,
        site=cfg.site.name,
    )  # fmt: skip
    written.append(write_text_atomic(vdir / REPORT_HTML_NAME, report_page(**fields)))
    written.append(
        write_verification_recording(
            VerificationData(**fields), out / RECORDINGS_DIR / VERIFICATION_RECORDING
        )
    )
    for path in written:
        rep.wrote(path)
    update_manifest(
        cfg,
        "verify-decisions",
        timing_s=time.monotonic() - t0,
        extra={
            "pairs": {n: int(report_df.query("sample == @n and lead_h == 'all'")["n"].sum())
                      for n in SAMPLES},
            "synthetic": synthetic,
        },
    )  # fmt: skip
    rep.result(summary_text(report_df, synthetic))
    return written
