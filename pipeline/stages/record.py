"""`record`: rerun recordings of the results (DESIGN 4.4 `recordings/*.rrd`).

Reads OUT/decisions.csv, OUT/optimize.nc, OUT/error_stats.nc and OUT/campaign.csv, writes
one recording per campaign day (`recordings/YYYY-MM-DD.rrd`, or only ``day``) and the
campaign recording (`recordings/campaign.rrd`). The actual trajectory of a day is the one
flown with the f_opt of the last forecast update usable before the decision was due
(:func:`pipeline.stages.decide.last_usable`).
"""

from __future__ import annotations

import datetime as dt
import time
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from pipeline.errors import DataError, InputError
from pipeline.io.manifest import update_manifest
from pipeline.io.products import read_decisions_csv
from pipeline.outputs import (
    CAMPAIGN_NAME,
    CAMPAIGN_RECORDING,
    DECISION_COLUMNS,
    DECISIONS_NAME,
    ERROR_STATS_NAME,
    OPTIMIZE_NAME,
    RECORDINGS_DIR,
)
from pipeline.recording.campaign import CampaignData, write_campaign_recording
from pipeline.recording.day import DayData, write_day_recording
from pipeline.stages.decide import last_usable

OPTIMIZE_VARIABLES = {
    "p_hat": ("day", "lead_h", "free_lift"),
    "p_good": ("day", "lead_h", "altitude"),
    "lat_pred": ("day", "lead_h", "altitude"),
    "lon_pred": ("day", "lead_h", "altitude"),
    "t_h": ("day", "lead_h", "altitude"),
    "lat_actual": ("day", "lead_h", "altitude"),
    "lon_actual": ("day", "lead_h", "altitude"),
}
"""optimize.nc variables the day recording needs (trajectories at f_opt of each lead)."""


def day_recording_path(out_dir: Path, day: dt.date) -> Path:
    return out_dir / RECORDINGS_DIR / f"{day.isoformat()}.rrd"


def _need(path: Path, stage: str) -> Path:
    if not path.exists():
        raise DataError(f"{path}: missing; run `balloon-pipeline {stage}` first")
    return path


def read_decisions(path: Path) -> pd.DataFrame:
    """decisions.csv with `day` as launch datetimes and `date` as calendar dates."""
    df = read_decisions_csv(path, DECISION_COLUMNS)
    df["date"] = df["day"].dt.date
    return df.sort_values(["day", "lead_h"], ascending=[True, False]).reset_index(drop=True)


def _open_optimize(path: Path) -> xr.Dataset:
    ds = xr.open_dataset(_need(path, "optimize"))
    for name, dims in OPTIMIZE_VARIABLES.items():
        if name not in ds or tuple(ds[name].dims) != dims:
            found = tuple(ds[name].dims) if name in ds else "absent"
            raise DataError(f"{path}: variable {name}: expected dims {dims}, found {found}")
    return ds


def _synthetic(cfg, *datasets) -> bool:
    return bool(cfg.data.synthetic) or any(
        str(ds.attrs.get("synthetic", "0")).lower() in ("1", "true") for ds in datasets
    )


def day_data(
    cfg, day: dt.date, decisions: pd.DataFrame, opt: xr.Dataset, stats: xr.Dataset
) -> DayData:
    """Gather what the recording of ``day`` shows from the stage outputs."""
    rows = decisions[decisions["date"] == day]
    match = opt["day"].dt.floor("D") == np.datetime64(day, "ns")
    leads = rows["lead_h"].to_numpy()
    if not match.any() or not np.isin(leads, opt["lead_h"].values).all():
        raise DataError(
            f"{opt.encoding.get('source', OPTIMIZE_NAME)}: day {day} or leads "
            f"{leads.tolist()} of decisions.csv missing; rerun optimize"
        )
    o = opt.sel(day=match).isel(day=0).sel(lead_h=leads)
    names = [f"fc-{int(lead):02d}" for lead in rows["lead_h"]]
    missing = [n for n in names if n not in stats["source"].values]
    if missing:
        raise DataError(
            f"error_stats.nc: source: {missing} missing (have {list(stats['source'].values)})"
        )
    s = stats.sel(source=names)
    last = int(np.flatnonzero(rows["lead_h"].to_numpy() == last_usable(rows)["lead_h"].iloc[0])[0])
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
        day=np.datetime64(rows["day"].iloc[0], "ns"),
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
        lat_actual_deg=o["lat_actual"].to_numpy()[last],
        lon_actual_deg=o["lon_actual"].to_numpy()[last],
        free_lift=o["free_lift"].values.astype(np.float64),
        p_hat=o["p_hat"].to_numpy(),
        p_good=o["p_good"].to_numpy(),
        decision=rows["decision"].to_numpy(dtype=str),
        reason=rows["reason"].to_numpy(dtype=str),
        usable=rows["usable"].to_numpy(dtype=np.float64),
        actual_success=rows["actual_success"].to_numpy(dtype=str),
        stats_altitude_m=s["altitude"].values.astype(np.float64),
        std_east_m_s=s["std_east"].to_numpy(),
        std_north_m_s=s["std_north"].to_numpy(),
        mean_east_m_s=s["mean_east"].to_numpy(),
        mean_north_m_s=s["mean_north"].to_numpy(),
        bias_corrected=cfg.stats.centre == "bias_corrected",
        synthetic=_synthetic(cfg, opt, stats),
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

    table = pd.read_csv(_need(campaign_csv, "decide"))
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
    with (
        _open_optimize(out / OPTIMIZE_NAME) as opt,
        xr.open_dataset(_need(out / ERROR_STATS_NAME, "fit-stats")) as stats,
    ):
        for d in rep.progress(dates, label="record"):
            path = write_day_recording(
                day_data(cfg, d, decisions, opt, stats), day_recording_path(out, d)
            )
            rep.detail(f"wrote {path}")
            written.append(path)
        synthetic = _synthetic(cfg, opt, stats)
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
