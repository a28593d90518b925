"""`climatology`: the planning climatology of the history (DESIGN 4.8).

For every history date, every hour of ``[schedule] launch_hours_utc`` and every free lift of
the ``[climatology]`` grid, the actual (analysis) trajectory and whether it reaches a zone in
[h1, h2] (:mod:`pipeline.optimization.climatology`). Writes OUT/climatology.csv (per month
and hour: n_days, success_rate with its Wilson 95 % interval, f_best_median),
OUT/climatology.nc (per day, hour and free lift) and OUT/recordings/climatology.rrd.
"""

from __future__ import annotations

import time
from importlib import metadata
from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.balloon.ascent import scale_factor
from pipeline.compute import map_blocks
from pipeline.days import altitude_grid, history_days, reference_ascent
from pipeline.errors import ConfigError, DataError
from pipeline.io.atomic import write_csv_atomic, write_netcdf_atomic
from pipeline.io.inputs import analysis_paths
from pipeline.io.manifest import update_manifest
from pipeline.io.products import is_synthetic
from pipeline.io.readers import check_region, open_cached
from pipeline.optimization.climatology import (
    ClimatologyPlan,
    best_free_lift,
    day_success,
    fly_dates,
    season_start,
    summarise,
)
from pipeline.outputs import (
    CLIMATOLOGY_COLUMNS,
    CLIMATOLOGY_DETAIL_NAME,
    CLIMATOLOGY_NAME,
    CLIMATOLOGY_RECORDING,
    RECORDINGS_DIR,
    synthetic_label,
)
from pipeline.recording.climatology import ClimatologyData, write_climatology_recording
from pipeline.stats.probability import free_lift_grid, zone_bounds
from pipeline.timeaxis import launch_label


def climatology_plan(cfg) -> ClimatologyPlan:
    """The window's hours, the ``[climatology]`` free-lift grid and its ascent times (Eq. 11)
    up to the first grid altitude at or above h2."""
    b, t = cfg.balloon, cfg.target
    alt = altitude_grid(cfg.stats, cfg.site.altitude_m)
    n_band = int(min(np.searchsorted(alt, t.altitude_max_m, side="left") + 1, alt.size))
    profile = reference_ascent(cfg, alt)
    free_lift = free_lift_grid(
        b.free_lift_min, b.free_lift_max, cfg.climatology.free_lift_steps, b.reference_free_lift
    )
    try:
        k = np.asarray(scale_factor(free_lift, b.reference_free_lift, b), dtype=float)
    except ValueError as err:
        raise ConfigError(f"{cfg.path}: balloon: {err}") from None
    return ClimatologyPlan(
        hours=np.array(cfg.schedule.window_hours, dtype=np.int64),
        free_lift=free_lift,
        altitude_m=alt[:n_band],
        t_h_s=np.asarray(profile.t_h_s, dtype=float)[None, :n_band] / k[:, None],
        zones=zone_bounds(t.zones),
        h1_m=t.altitude_min_m,
        h2_m=t.altitude_max_m,
        site_lat_deg=cfg.site.lat,
        site_lon_deg=cfg.site.lon,
        site_altitude_m=cfg.site.altitude_m,
    )


def month_blocks(dates: np.ndarray) -> list[np.ndarray]:
    """``dates`` (datetime64[D], sorted) split by calendar month."""
    months = dates.astype("datetime64[M]")
    return [dates[months == m] for m in np.unique(months)]


def detail_dataset(cfg, plan, dates, outcome, success, f_best, synthetic: bool) -> xr.Dataset:
    """climatology.nc: outcome (day, launch_hour_utc, free_lift), success and f_best per day."""
    dh = ("day", "launch_hour_utc")
    version = metadata.version("balloon-pipeline")
    return xr.Dataset(
        {
            "outcome": (
                (*dh, "free_lift"),
                outcome,
                {
                    "units": "1",
                    "long_name": "1: the actual trajectory at this free lift reached a zone in "
                    "[h1, h2], 0: it did not, NaN: unknown (no analyses, or it left them)",
                },
            ),
            "success": (
                dh,
                success,
                {"units": "1", "long_name": "1: some free lift succeeded, 0: none, NaN: unknown"},
            ),
            "f_best": (
                dh,
                f_best,
                {"units": "1", "long_name": "median of the free lifts that succeeded"},
            ),
        },
        coords={
            "day": ("day", dates.astype("datetime64[ns]"), {"long_name": "history date (UTC)"}),
            "launch_hour_utc": ("launch_hour_utc", plan.hours, {"units": "h"}),
            "free_lift": (
                "free_lift",
                plan.free_lift,
                {"units": "1", "long_name": "fractional free lift F_L"},
            ),
        },
        attrs={
            "Conventions": "CF-1.8",
            "title": "planning climatology: actual trajectories of the history per launch hour",
            "history": f"balloon-pipeline {version} climatology --config {cfg.path.name}",
            "source": f"analyses {cfg.data.analysis}" + synthetic_label(synthetic),
            "config_sha256": cfg.sha256,
            "synthetic": int(synthetic),
            "h1_m": plan.h1_m,
            "h2_m": plan.h2_m,
        },
    )


def run(cfg, rep, **_options) -> list[Path]:
    """Fly the history's actual trajectories per hour and free lift; write the climatology."""
    t0 = time.monotonic()
    plan = climatology_plan(cfg)
    dates = np.unique(history_days(cfg).astype("datetime64[D]"))
    a_paths = analysis_paths(cfg)
    ana = open_cached("analysis", a_paths)
    check_region(ana, cfg.site.lat, cfg.site.lon, a_paths[0])
    blocks = map_blocks(
        fly_dates,
        month_blocks(dates),
        cfg,
        rep,
        label="climatology",
        plan=plan,
        analysis_paths=tuple(a_paths),
    )
    outcome = np.concatenate([b.outcome for b in blocks])
    reason = np.concatenate([b.reason for b in blocks])
    success = day_success(outcome)
    if not np.isfinite(success).any():
        raise DataError(
            f"{cfg.resolve(cfg.data.analysis)}: no history launch could be flown "
            f"({reason.flat[0] if reason.size else 'no history days'})"
        )
    f_best = best_free_lift(outcome, plan.free_lift)
    synthetic = bool(is_synthetic(cfg, ana))
    table = summarise(dates, plan.hours, success, f_best)[list(CLIMATOLOGY_COLUMNS)]
    out = cfg.out_dir
    written = [
        write_csv_atomic(table, out / CLIMATOLOGY_NAME),
        write_netcdf_atomic(
            detail_dataset(cfg, plan, dates, outcome, success, f_best, synthetic),
            out / CLIMATOLOGY_DETAIL_NAME,
        ),
        write_climatology_recording(
            ClimatologyData(
                site_name=cfg.site.name,
                dates=dates,
                season_start=season_start(dates, cfg.schedule.season_months),
                hours=plan.hours,
                success=success,
                f_best=f_best,
                free_lift_range=(float(plan.free_lift[0]), float(plan.free_lift[-1])),
                synthetic=synthetic,
            ),
            out / RECORDINGS_DIR / CLIMATOLOGY_RECORDING,
        ),
    ]
    for path in written:
        rep.wrote(path)
    skipped = {
        launch_label(d + np.timedelta64(int(h), "h"), True): str(reason[i, j])
        for i, d in enumerate(dates)
        for j, h in enumerate(plan.hours)
        if reason[i, j]
    }
    update_manifest(
        cfg,
        "climatology",
        timing_s=time.monotonic() - t0,
        skipped=skipped,
        extra={
            "launches": int(np.isfinite(success).sum()),
            "ascents": int(np.isfinite(outcome).sum()),
            "free_lifts": int(plan.free_lift.size),
            "interval": "Wilson score, 95 %",
        },
    )
    best = np.nanargmax(np.nanmean(success, axis=0)) if np.isfinite(success).any() else 0
    rep.result(
        f"climatology: {dates.size} history day(s) x {plan.hours.size} hour(s) x "
        f"{plan.free_lift.size} free lifts{synthetic_label(synthetic)}; "
        f"{len(skipped)} launch(es) without data; best hour {int(plan.hours[best]):02d} UTC "
        f"(success {np.nanmean(success[:, best]):.0%})"
    )
    return written
