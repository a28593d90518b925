"""`python -m benchmarks.measure_pooling CONFIG`: do error statistics pooled over neighbouring
launch hours (H-1, H, H+1 of the window) score better out of sample than per-hour ones?

CONFIG has a launch window and a finished `run` in its output folder. The per-hour run is
that folder; the pooled one is a copy whose error_stats.nc is refitted per hour on the
history days of the hour and its neighbours, then `optimize` runs again. Printed: the
Brier score of P_opt against the actual outcome on the campaign (out of sample: the
statistics are fitted on the history), per launch hour and over the window, for both.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from pipeline.config import load_config
from pipeline.days import launch_hour
from pipeline.io.atomic import write_netcdf_atomic
from pipeline.io.products import history_mask, open_trajectories, outcome_value
from pipeline.outputs import DECISIONS_NAME, ERROR_STATS_NAME
from pipeline.report import Reporter
from pipeline.stages import fit_stats, optimize


def pooled_stats(cfg, neighbours: int = 1) -> xr.Dataset:
    """error_stats.nc with each hour's statistics fitted on the hours within ``neighbours``."""
    db = open_trajectories(cfg)
    hist = history_mask(cfg, db)
    e_east, e_north = fit_stats.compute_errors(db)
    hour = launch_hour(db.day)
    per_hour = []
    for h in cfg.schedule.window_hours:
        sel = np.abs(hour - h) <= neighbours
        per_hour.append(fit_stats.statistics_of(cfg, db, e_east, e_north, hist, sel))
    hourly = xr.concat(per_hour, dim="launch_hour_utc", data_vars="all", coords="minimal")
    return hourly.assign_coords(launch_hour_utc=np.array(cfg.schedule.window_hours))


def squared_errors(decisions: Path) -> pd.DataFrame:
    """(p_opt - outcome)^2 of every campaign row with a known outcome, by day, hour and lead."""
    df = pd.read_csv(decisions)
    y = outcome_value(df["actual_success"])
    ok = np.isfinite(y) & np.isfinite(df["p_opt"])
    df = df[ok].assign(sq=(df["p_opt"][ok] - y[ok]) ** 2)
    return df.set_index(["day", "launch_hour_utc", "lead_h"])["sq"]


def compare(per_hour: pd.Series, pooled: pd.Series) -> pd.DataFrame:
    """Brier scores per hour and over the window, their difference and its standard error
    from the per-date mean differences (the rows of one date are not independent)."""
    both = pd.DataFrame({"per_hour": per_hour, "pooled": pooled}).dropna()
    both["diff"] = both["pooled"] - both["per_hour"]
    date = both.index.get_level_values("day").str[:10]
    hour = both.index.get_level_values("launch_hour_utc")
    rows = {}
    for key, sel in [*((h, hour == h) for h in sorted(set(hour))), ("all", slice(None))]:
        part = both[sel]
        by_date = part["diff"].groupby(date[sel] if key != "all" else date).mean()
        rows[key] = {
            "per_hour": part["per_hour"].mean(),
            "pooled_h-1..h+1": part["pooled"].mean(),
            "pooled - per_hour": part["diff"].mean(),
            "se": by_date.std(ddof=1) / np.sqrt(by_date.size),
            "n": len(part),
        }
    return pd.DataFrame(rows).T


def main(config: str) -> None:
    cfg = load_config(config)
    per_hour = squared_errors(cfg.out_dir / DECISIONS_NAME)
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copytree(cfg.out_dir, tmp, dirs_exist_ok=True)
        pooled_cfg = cfg.with_out(tmp)
        write_netcdf_atomic(pooled_stats(pooled_cfg), Path(tmp) / ERROR_STATS_NAME)
        optimize.run(pooled_cfg, Reporter(-1))
        pooled = squared_errors(Path(tmp) / DECISIONS_NAME)
    print("campaign Brier score of P_opt (out of sample), per launch hour UTC")
    print(compare(per_hour, pooled).to_string(float_format=lambda v: f"{v:.4f}"))


if __name__ == "__main__":
    main(sys.argv[1])
