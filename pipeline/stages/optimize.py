"""`optimize`: optimal free lift per campaign day and forecast lead (Morani et al. 2009, Sec. III).

Reads OUT/error_stats.nc (sources fc-LL) and OUT/thresholds.csv, optimises every campaign
day (or ``--day``) and lead with :mod:`pipeline.optimization` (P_hat over the free-lift grid,
f_opt, f_bar_min/max, gas masses and margins, the "actual" outcome at f_opt) and decides
with :func:`pipeline.decision.launch_decision`.

Outputs (atomic): OUT/decisions.csv and OUT/optimize.nc for the campaign days (DESIGN 4.4;
``--day`` replaces that day's rows and keeps the others, and a decision already issued is
a record: only its outcome columns change), and, on a full run, OUT/optimize_history.csv:
the same optimisation on every history day, which `decide` scores together with the
campaign (``p_opt`` in sample: the statistics were fitted on those days; ``p_opt_cv`` out
of sample), and OUT/decisions_cv.csv: every history day optimised and decided again with
the statistics and thresholds of the other winters (leave one winter out, DESIGN 4.7;
:mod:`pipeline.verification.cross_validation`). A day whose data are incomplete is
skipped and listed in manifest.json.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd
import xarray as xr

from pipeline.balloon.gas import DM_LOWER_NOTE
from pipeline.days import altitude_grid, campaign_days, history_days, launch_hour
from pipeline.errors import DataError, InputError
from pipeline.io import products
from pipeline.io.atomic import write_csv_atomic, write_netcdf_atomic
from pipeline.io.manifest import update_manifest
from pipeline.optimization.blocks import BlockResult, DaySets, merge_blocks, optimize_day_sets
from pipeline.optimization.plan import lead_stats_by_hour, make_plan
from pipeline.optimization.tables import decision_rows, optimize_dataset
from pipeline.outputs import (
    BOARD,
    CONFIRM,
    DECISIONS_CV_NAME,
    DECISIONS_NAME,
    ERROR_STATS_NAME,
    HISTORY_COLUMNS,
    HISTORY_NAME,
    NO_DATA,
    OPTIMIZE_NAME,
    OUTCOME_COLUMNS,
    PENDING,
    STOP,
    THRESHOLDS_NAME,
    UNKNOWN,
    lead_source,
    synthetic_label,
)
from pipeline.stats.error_stats import VelocityErrorStats
from pipeline.stats.zones import zone_outcome
from pipeline.timeaxis import launch_label
from pipeline.verification.cross_validation import fold_statistics, fold_thresholds, winter_of


def issued_f_opt(old: pd.DataFrame | None, days: np.ndarray, leads_h: np.ndarray) -> dict:
    """{YYYY-MM-DD: f_opt (L,)} of the decisions in ``old`` already issued for ``days``
    (confirm, board or stop: a no-data row is computed again when the data arrive)."""
    if old is None:
        return {}
    out = {}
    for d in days:
        rows = old[(old["day"] == pd.Timestamp(d)) & old["decision"].isin([CONFIRM, BOARD, STOP])]
        if len(rows):
            f = rows.set_index("lead_h")["f_opt"].reindex(leads_h.tolist()).to_numpy(float)
            out[str(d)[:10]] = f
    return out


def _merge_csv(old: pd.DataFrame | None, new: pd.DataFrame) -> pd.DataFrame:
    """The rows of ``old`` for other days, then ``new``, sorted by day and lead (longest
    first). A (day, lead) decision already issued in ``old`` is kept as it was; only its
    outcome columns (OUTCOME_COLUMNS) take the new values (a decision is a record)."""
    if old is not None:
        key = ["day", "lead_h"]
        issued = old[old["decision"].isin([CONFIRM, BOARD, STOP])].set_index(key)
        fresh = new.set_index(key)
        keep = fresh.index.isin(issued.index)
        frozen = issued.loc[fresh.index[keep]].copy()
        for c in OUTCOME_COLUMNS:
            frozen[c] = fresh.loc[keep, c].to_numpy()
        fresh = pd.concat([frozen, fresh[~keep]])
        new = pd.concat(
            [old[~old["day"].isin(new["day"])], fresh.reset_index()], ignore_index=True
        )[list(new.columns)]
    return new.sort_values(["day", "lead_h"], ascending=[True, False]).reset_index(drop=True)


def _merge_nc(path: Path, new: xr.Dataset) -> xr.Dataset:
    """optimize.nc's other days and ``new``; InputError if the grids differ."""
    if not path.exists():
        return new
    with products.open_optimize(path) as old:
        old = old.load()
    for c in ("lead_h", "free_lift", "altitude"):
        if old[c].shape != new[c].shape or not np.allclose(old[c].values, new[c].values):
            raise InputError(
                f"{path}: {c}: grid differs from the config's; rerun optimize without --day"
            )
    keep = old.sel(day=~old["day"].isin(new["day"].values))
    return xr.concat([keep, new], dim="day", data_vars="all").sortby("day").assign_attrs(new.attrs)


def _select_days(cfg, day) -> tuple[np.ndarray, np.ndarray]:
    """(campaign launch datetimes to optimise, history ones) for ``--day`` or a full run."""
    camp = campaign_days(cfg)
    if day is None:
        return camp, np.setdiff1d(history_days(cfg), camp)
    pick = camp[camp.astype("datetime64[D]") == np.datetime64(day, "D")]
    if pick.size == 0:
        sc = cfg.schedule
        raise InputError(
            f"--day {day}: not a campaign day of {cfg.path} "
            f"([schedule] campaign_start {sc.campaign_start} to {sc.campaign_end})"
        )
    return pick, pick[:0]


def hour_days(days: np.ndarray, hour: int | None) -> np.ndarray:
    """The launches of ``days`` at ``hour`` UTC (all of them for None: no window)."""
    return days if hour is None else days[launch_hour(days) == hour]


def with_launch_hour(rows: pd.DataFrame, result, hour: int | None, n_leads: int) -> pd.DataFrame:
    """decisions rows of a launch window: launch_hour_utc after day, and run_lead_h (launch
    minus the run's init: the lead of the update at this hour) last; unchanged for None."""
    if hour is None:
        return rows
    launch_s = np.repeat(result.days.astype("datetime64[s]").astype(np.int64), n_leads)
    rows = rows.assign(run_lead_h=(launch_s - result.arrays["run_init_s"].reshape(-1)) / 3600.0)
    rows.insert(1, "launch_hour_utc", hour)
    return rows


@dataclasses.dataclass(frozen=True)
class Folds:
    """Leave one winter out (DESIGN 4.7) for the history days of one launch hour."""

    day_stats: dict[str, VelocityErrorStats]
    """{YYYY-MM-DD: the statistics of the other winters}"""
    thresholds: dict[int, np.ndarray]
    """{winter: I1 per lead (L,) of the other winters}"""
    one_winter: str
    """Why no day is out of sample ("": the history holds several winters)."""


class History(NamedTuple):
    """What the folds are made of, read once for every hour: the velocity errors of
    error_stats.nc (days, e_east, e_north of the lead sources) and trajectories.nc."""

    errors: tuple[np.ndarray, np.ndarray, np.ndarray]
    db: products.TrajectoryDB

    @classmethod
    def read(cls, cfg, sources) -> History:
        errors = products.read_velocity_errors(cfg.out_dir / ERROR_STATS_NAME, list(sources))
        return cls(errors, products.open_trajectories(cfg))


def leave_one_winter_out(cfg, plan, days: np.ndarray, hour: int | None, history: History) -> Folds:
    """The folds for the history ``days`` at launch ``hour`` of a window (None: no window):
    statistics from the velocity errors (``e_east``, ``e_north``) and thresholds (the Table
    2 I1 of the trajectories) of the other winters."""
    months = cfg.schedule.season_months
    sources = list(plan.stats.sources)
    (err_days, e_east, e_north), db = history
    fit = np.isin(err_days, hour_days(history_days(cfg), hour))
    winters = winter_of(days, months)
    stats = fold_statistics(
        e_east[fit], e_north[fit], winter_of(err_days[fit], months), plan.stats, winters
    )
    hist = products.history_mask(cfg, db) & np.isin(db.day, hour_days(db.day, hour))
    t = cfg.target
    outcome = zone_outcome(
        db.lat_deg[hist],
        db.lon_deg[hist],
        db.t_h_s[hist],
        db.altitude_m,
        t.altitude_min_m,
        t.altitude_max_m,
        t.zones,
    )  # (D, source)
    thresholds = fold_thresholds(
        outcome[:, [db.index(s) for s in sources]].T,
        outcome[:, db.index(products.ACTUAL)],
        winter_of(db.day[hist], months),
        winters,
        delta=cfg.stats.delta,
        min_count=cfg.stats.min_count,
    )
    fitted = np.unique(winter_of(err_days[fit], months))
    one = f"the history holds one winter ({int(fitted[0])}) only" if fitted.size == 1 else ""
    day_stats = {str(d)[:10]: stats[int(w)] for d, w in zip(days, winters, strict=True)}
    return Folds(day_stats, thresholds, one)


class _HourJob(NamedTuple):
    """One launch hour of the window (None: the one-hour schedule) and what it is optimised
    and decided with."""

    hour: int | None
    stats: VelocityErrorStats
    thresholds: np.ndarray
    folds: Folds | None
    sets: DaySets
    """Its campaign and history days, with its plan."""


class _HourResult(NamedTuple):
    """What optimize made of one launch hour: the optimised days and its rows of
    decisions.csv, optimize_history.csv and decisions_cv.csv (None: no history)."""

    campaign: BlockResult
    history: BlockResult
    rows: pd.DataFrame
    h_rows: pd.DataFrame | None
    cv_rows: pd.DataFrame | None


def _hour_jobs(cfg, leads, alt, camp_all, hist_all, old) -> list[_HourJob]:
    """One job per launch hour of the window (one, None, without a window): its statistics,
    thresholds, folds and days."""
    hours = cfg.schedule.window_hours if cfg.schedule.windowed else (None,)
    history = History.read(cfg, [lead_source(x) for x in leads]) if hist_all.size else None
    stats_of = lead_stats_by_hour(cfg, leads, alt, hours)
    jobs = []
    for hour in hours:
        stats = stats_of[hour]
        thresholds = products.read_thresholds(
            cfg.out_dir / THRESHOLDS_NAME, leads, launch_hour=hour
        )
        plan = make_plan(cfg, alt, leads, stats)
        camp, hist = hour_days(camp_all, hour), hour_days(hist_all, hour)
        folds = (
            leave_one_winter_out(cfg, plan, hist, hour, history)
            if history is not None and hist.size
            else None
        )
        sets = DaySets(
            plan,
            [camp, hist],
            issued_f_opt(old, camp, leads),
            folds.day_stats if folds else None,
            decided_only=(1,),  # the history: its rows only, not optimize.nc
        )
        jobs.append(_HourJob(hour, stats, thresholds, folds, sets))
    return jobs


def cross_validated_rows(cfg, history: BlockResult, folds: Folds, hour: int | None):
    """decisions_cv.csv rows (DESIGN 4.7): each winter's days, optimised with the other
    winters' statistics (``history.cross_validated``), decided with their thresholds;
    no-data rows when the history has one winter."""
    leads = np.array(cfg.schedule.leads_longest_first, dtype=np.int64)
    if history.cross_validated is None:
        raise RuntimeError("optimize: the history was optimised without its fold statistics")
    cv = BlockResult(history.days, history.cross_validated, {})
    winters = winter_of(history.days, cfg.schedule.season_months)
    parts = []
    for w in np.unique(winters):
        part = cv.subset(winters == w)
        rows = decision_rows(cfg, part, folds.thresholds[int(w)], leads)
        rows = with_launch_hour(rows, part, hour, leads.size)
        if folds.one_winter:
            rows = rows.assign(decision=NO_DATA, reason=f"leave one winter out: {folds.one_winter}")
        parts.append(rows)
    return pd.concat(parts, ignore_index=True).sort_values(
        ["day", "lead_h"], ascending=[True, False], ignore_index=True
    )


def run(cfg, rep, day=None, **_options) -> list[Path]:
    """Optimise every campaign day (or ``day``), launch hour of the window and lead; write
    decisions.csv, optimize.nc (and optimize_history.csv on a full run)."""
    t0 = time.monotonic()
    leads = np.array(cfg.schedule.leads_longest_first, dtype=np.int64)
    alt = altitude_grid(cfg.stats, cfg.site.altitude_m)
    camp_all, hist_all = _select_days(cfg, day)
    out = cfg.out_dir
    old = products.read_decisions_record(out / DECISIONS_NAME) if day is not None else None
    jobs = _hour_jobs(cfg, leads, alt, camp_all, hist_all, old)
    parts = []
    for job, (campaign, history) in zip(
        jobs, optimize_day_sets(cfg, rep, [j.sets for j in jobs]), strict=True
    ):
        rows = decision_rows(cfg, campaign, job.thresholds, leads)
        rows = with_launch_hour(rows, campaign, job.hour, leads.size)
        h_rows = cv_rows = None
        if job.folds and history.days.size:
            cv_rows = cross_validated_rows(cfg, history, job.folds, job.hour)
            h_rows = decision_rows(cfg, history, job.thresholds, leads).merge(
                cv_rows[["day", "lead_h", "p_opt"]].rename(columns={"p_opt": "p_opt_cv"}),
                on=["day", "lead_h"],
                how="left",
            )[list(HISTORY_COLUMNS)]
            if job.hour is not None:
                h_rows.insert(1, "launch_hour_utc", job.hour)
        parts.append(_HourResult(campaign, history, rows, h_rows, cv_rows))
    stats, plan = jobs[0].stats, jobs[0].sets.plan
    synthetic = products.is_synthetic(cfg, stats.attrs)
    centre_reason = str(stats.attrs.get("centre_reason", ""))
    campaign = merge_blocks([p.campaign for p in parts])
    history = merge_blocks([p.history for p in parts])
    windowed = cfg.schedule.windowed
    skipped = {
        launch_label(d, windowed): why for d, why in {**campaign.skipped, **history.skipped}.items()
    }
    if not campaign.days.size:
        some = [f"{launch_label(d, windowed)}: {why}" for d, why in campaign.skipped.items()]
        raise DataError(
            f"{cfg.resolve(cfg.data.forecast)}: no campaign day could be optimised "
            f"({'; '.join(some[:3])})"
        )
    rows = pd.concat([p.rows for p in parts], ignore_index=True)
    rows = rows.sort_values(["day", "lead_h"], ascending=[True, False], kind="stable")
    rows = rows.reset_index(drop=True)
    ds = optimize_dataset(cfg, plan, campaign, synthetic).sortby("day")
    ds.attrs.update({"centre": cfg.stats.centre, "centre_reason": centre_reason})
    if day is not None:
        rows = _merge_csv(old, rows)
        ds = _merge_nc(out / OPTIMIZE_NAME, ds)
    written = [
        write_csv_atomic(rows, out / DECISIONS_NAME),
        write_netcdf_atomic(ds, out / OPTIMIZE_NAME),
    ]
    if history.days.size:
        h_rows = pd.concat([p.h_rows for p in parts if p.h_rows is not None], ignore_index=True)
        h_rows = h_rows.sort_values(["day", "lead_h"], ascending=[True, False], kind="stable")
        written.append(write_csv_atomic(h_rows.reset_index(drop=True), out / HISTORY_NAME))
        cv_rows = pd.concat([p.cv_rows for p in parts if p.cv_rows is not None], ignore_index=True)
        cv_rows = cv_rows.sort_values(["day", "lead_h"], ascending=[True, False], kind="stable")
        written.append(write_csv_atomic(cv_rows.reset_index(drop=True), out / DECISIONS_CV_NAME))
    for path in written:
        rep.wrote(path)
    for d, why in skipped.items():
        rep.warn(f"optimize: skipped {d}: {why}")
    update_manifest(
        cfg,
        "optimize",
        timing_s=time.monotonic() - t0,
        skipped=skipped,
        extra={
            "campaign_days": int(campaign.days.size),
            "free_lifts": int(plan.free_lift.size),
            "synthetic": synthetic,
            "dm_lower_note": DM_LOWER_NOTE,
        },
    )
    mine = rows[rows["day"].isin(campaign.days)]
    counts = {
        "no-data": int((mine["decision"] == NO_DATA).sum()),
        "unusable": int((~mine["usable"].astype(bool)).sum()),
        **{o: int((mine["actual_success"] == o).sum()) for o in (UNKNOWN, PENDING)},
    }
    rep.result(
        f"optimize: {campaign.days.size} campaign day(s) x {leads.size} leads x "
        f"{plan.free_lift.size} free lifts"
        + synthetic_label(synthetic)
        + "; "
        + ", ".join(f"{k} {v}" for k, v in counts.items())
    )
    return written
