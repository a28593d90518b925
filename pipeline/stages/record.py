"""`record`: rerun recordings of the results (DESIGN 4.4 `recordings/*.rrd`).

Reads OUT/decisions.csv, OUT/optimize.nc, OUT/error_stats.nc and OUT/campaign.csv, writes
one recording per campaign day (`recordings/YYYY-MM-DD.rrd`, or only ``day``) and the
campaign recording (`recordings/campaign.rrd`). The actual trajectory of a day is the one
flown with the f_opt of the last forecast update usable before the decision was due
(:func:`pipeline.decision.last_usable`), the update the board acts on; when no update
was usable in time, that of the shortest lead.
"""

from __future__ import annotations

import datetime as dt
import time
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from pipeline.decision import last_usable, usable_flags
from pipeline.errors import DataError, InputError
from pipeline.io import products
from pipeline.io.manifest import update_manifest
from pipeline.io.products import read_decisions
from pipeline.outputs import (
    CAMPAIGN_NAME,
    CAMPAIGN_RECORDING,
    DECISIONS_NAME,
    ERROR_STATS_NAME,
    OPTIMIZE_NAME,
    RECORDINGS_DIR,
    day_recording_path,
    lead_source,
)
from pipeline.recording.campaign import CampaignData, write_campaign_recording
from pipeline.recording.day import write_day_recording
from pipeline.recording.day.data import DayData, WindowTable
from pipeline.stats.error_stats import VelocityErrorStats


def lead_sources(rows: pd.DataFrame) -> list[str]:
    """The error_stats.nc source "fc-LL" of each distinct lead of decisions rows, in order."""
    return [lead_source(lead) for lead in dict.fromkeys(rows["lead_h"])]


def utc_times(rows: pd.DataFrame, column: str) -> np.ndarray:
    """An ISO UTC column of decisions.csv ("2007-01-19T18:00:00Z") as datetime64[ns], NaT
    where empty or absent."""
    if column not in rows:
        return np.full(len(rows), np.datetime64("NaT"), dtype="datetime64[ns]")
    times = pd.to_datetime(rows[column], utc=True, errors="coerce").dt.tz_localize(None)
    return times.to_numpy(dtype="datetime64[ns]")


def window_table(rows: pd.DataFrame) -> WindowTable:
    """The launch window of one date's decisions rows (column launch_hour_utc): decisions and
    P_opt per (hour, update), the acted-on update per hour and the best hour."""
    hours = np.array(sorted(rows["launch_hour_utc"].unique()), dtype=np.int64)
    leads = np.array(sorted(rows["lead_h"].unique(), reverse=True), dtype=np.int64)
    hi = np.searchsorted(hours, rows["launch_hour_utc"].to_numpy(dtype=np.int64))
    li = np.searchsorted(-leads, -rows["lead_h"].to_numpy(dtype=np.int64))
    decision = np.full((hours.size, leads.size), "", dtype=object)
    p_opt = np.full((hours.size, leads.size), np.nan)
    decision[hi, li] = rows["decision"].to_numpy(dtype=str)
    p_opt[hi, li] = rows["p_opt"].to_numpy(dtype=float)
    acted = last_usable(rows)
    acting = np.full(hours.size, -1)
    acting[np.searchsorted(hours, acted["launch_hour_utc"].to_numpy(dtype=np.int64))] = (
        np.searchsorted(-leads, -acted["lead_h"].to_numpy(dtype=np.int64))
    )
    acted_p = np.where(acting >= 0, p_opt[np.arange(hours.size), acting], p_opt[:, -1])
    best = int(np.nanargmax(acted_p)) if np.isfinite(acted_p).any() else 0
    return WindowTable(hours, leads, decision.astype(str), p_opt, acting, best)


def day_data(
    cfg,
    day: dt.date,
    decisions: pd.DataFrame,
    opt: xr.Dataset,
    stats: VelocityErrorStats,
    window: WindowTable | None = None,
) -> DayData:
    """Gather what the recording of ``day`` shows from the stage outputs (with a launch
    ``window``, the launch of its best hour)."""
    rows = decisions[decisions["date"] == day]
    if window is not None:
        rows = rows[rows["launch_hour_utc"] == window.hours[window.best]]
    launch: np.datetime64 = np.datetime64(rows["day"].iloc[0], "ns")
    match = (
        opt["day"] == launch
        if window is not None
        else opt["day"].dt.floor("D") == np.datetime64(day, "ns")
    )
    leads = rows["lead_h"].to_numpy()
    if not match.any() or not np.isin(leads, opt["lead_h"].values).all():
        raise DataError(
            f"{opt.encoding.get('source', OPTIMIZE_NAME)}: day {day} or leads "
            f"{leads.tolist()} of decisions.csv missing; rerun optimize"
        )
    o = opt.sel(day=match).isel(day=0).sel(lead_h=leads)
    try:
        st = stats.select(lead_sources(rows)).with_centre(cfg.stats.centre)
    except KeyError as err:
        raise DataError(f"{stats.attrs.get('path', ERROR_STATS_NAME)}: source: {err}") from None
    acting = last_usable(rows)["lead_h"].to_numpy()
    acting_i = int(np.flatnonzero(leads == acting[0])[0]) if acting.size else -1
    usable = usable_flags(rows)
    col = {
        c: rows[c].to_numpy(dtype=np.float64)
        for c in (
            "f_opt",
            "p_opt",
            "f_bar_min",
            "f_bar_max",
            "m_gas_opt_kg",
            "dm_upper_kg",
            "dm_lower_kg",
            "threshold",
        )
    }
    return DayData(
        day=launch,
        site_name=cfg.site.name,
        site_lat_deg=cfg.site.lat,
        site_lon_deg=cfg.site.lon,
        zones=tuple((z.lat_min, z.lat_max, z.lon_min, z.lon_max) for z in cfg.target.zones),
        h1_m=cfg.target.altitude_min_m,
        h2_m=cfg.target.altitude_max_m,
        p0=cfg.decision.p0,
        leads_h=rows["lead_h"].to_numpy(dtype=np.int64),
        altitude_m=o["altitude"].values.astype(np.float64),
        lat_pred_deg=o["lat_pred"].to_numpy(),
        lon_pred_deg=o["lon_pred"].to_numpy(),
        t_h_s=o["t_h"].to_numpy(),
        lat_actual_deg=o["lat_actual"].to_numpy()[acting_i],
        lon_actual_deg=o["lon_actual"].to_numpy()[acting_i],
        free_lift=o["free_lift"].values.astype(np.float64),
        p_hat=o["p_hat"].to_numpy(),
        p_good=o["p_good"].to_numpy(),
        decision=rows["decision"].to_numpy(dtype=str),
        reason=rows["reason"].to_numpy(dtype=str),
        usable=np.full(leads.size, np.nan) if usable is None else usable.astype(np.float64),
        acting=acting_i,
        run_init=utc_times(rows, "run_init"),
        issued_at=utc_times(rows, "issued_at"),
        decision_due=launch - np.timedelta64(int(round(cfg.schedule.decision_lead_h * 3600)), "s"),
        actual_success=rows["actual_success"].to_numpy(dtype=str),
        stats_altitude_m=stats.altitude_m,
        std_east_m_s=st.std_east,
        std_north_m_s=st.std_north,
        mean_east_m_s=st.mean_east,
        mean_north_m_s=st.mean_north,
        bias_corrected=st.bias_corrected,
        synthetic=products.is_synthetic(cfg, opt, stats.attrs),
        window=window,
        **col,
    )


def campaign_data(
    cfg, decisions: pd.DataFrame, campaign_csv: Path, synthetic: bool
) -> CampaignData:
    """The (day, lead) grid of decisions, and campaign.csv as text."""
    days = np.unique(decisions["day"].to_numpy(dtype="datetime64[ns]"))
    leads = np.array(sorted(decisions["lead_h"].unique(), reverse=True), dtype=np.int64)
    di = np.searchsorted(days, decisions["day"].to_numpy(dtype="datetime64[ns]"))
    li = np.searchsorted(-leads, -decisions["lead_h"].to_numpy(dtype=np.int64))
    grid = np.full((days.size, leads.size), np.nan)

    def place(values, fill=grid):
        out = fill.copy()
        out[di, li] = values
        return out

    def place_text(values):
        return place(np.asarray(values, dtype=object), np.full(grid.shape, "", dtype=object))

    acted = last_usable(decisions)
    acting = np.full(days.size, -1)
    acting[np.searchsorted(days, acted["day"].to_numpy(dtype="datetime64[ns]"))] = np.searchsorted(
        -leads, -acted["lead_h"].to_numpy(dtype=np.int64)
    )
    table = products.read_campaign(campaign_csv)
    return CampaignData(
        days=days,
        leads_h=leads,
        p_opt=place(decisions["p_opt"].to_numpy(dtype=np.float64)),
        threshold=place(decisions["threshold"].to_numpy(dtype=np.float64)),
        decision=place_text(decisions["decision"].to_numpy()).astype(str),
        reason=place_text(decisions["reason"].to_numpy()).astype(str),
        actual_success=place_text(decisions["actual_success"].to_numpy()).astype(str),
        post_flight=table,
        synthetic=synthetic,
        acting=acting,
    )


def run(cfg, rep, day: dt.date | None = None) -> list[Path]:
    """Write the day recordings (every day in decisions.csv, or ``day``) and the campaign's."""
    t0 = time.monotonic()
    out = cfg.out_dir
    decisions = read_decisions(out / DECISIONS_NAME)
    dates = sorted(set(decisions["date"]))
    if day is not None:
        if day not in dates:
            raise InputError(
                f"{out / DECISIONS_NAME}: day {day} has no decisions (campaign "
                f"days there: {dates[0]} to {dates[-1]})"
                if dates
                else f"{out / DECISIONS_NAME}: no decisions at all"
            )
        dates = [day]
    written = []
    hours = cfg.schedule.window_hours if cfg.schedule.windowed else (None,)
    hour_stats = products.read_error_stats_by_hour(
        out / ERROR_STATS_NAME, lead_sources(decisions), hours, centre=cfg.stats.centre
    )
    stats = hour_stats[hours[0]]
    with products.open_optimize(out / OPTIMIZE_NAME) as opt:
        for d in rep.progress(dates, label="record"):
            if cfg.schedule.windowed:
                window = window_table(decisions[decisions["date"] == d])
                best = int(window.hours[window.best])
                data = day_data(cfg, d, decisions, opt, hour_stats[best], window)
            else:
                data = day_data(cfg, d, decisions, opt, stats)
            path = write_day_recording(data, day_recording_path(out, d))
            rep.detail(f"wrote {path}")
            written.append(path)
        synthetic = products.is_synthetic(cfg, opt, stats.attrs)
    campaign = write_campaign_recording(
        campaign_data(cfg, decisions, out / CAMPAIGN_NAME, synthetic),
        out / RECORDINGS_DIR / CAMPAIGN_RECORDING,
    )
    written.append(campaign)
    rep.info(f"record: {len(written) - 1} day recording(s) in {out / RECORDINGS_DIR}")
    rep.wrote(campaign)
    update_manifest(
        cfg,
        "record",
        timing_s=time.monotonic() - t0,
        extra={"recordings": [p.name for p in written]},
    )
    return written
