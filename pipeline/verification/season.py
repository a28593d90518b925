"""The season summary of `verify-sounding` over many ascents: Table 1's inputs against real
soundings (Morani et al. 2009, Sec. V.A).

For every wind source (the analysis at flight time, each forecast lead "fc-LL", the sounding's
own profile as a forecast) and every altitude of the grid: the bias (mean) and standard
deviation of the velocity errors of Eq. (1) [m s-1] and of the position error, actual minus
predicted, east and north [m]; the share of observed positions inside the predicted Eq. (12)
ellipse of each level of :data:`SEASON_LEVELS` (from OUT/error_stats.nc); and the counts: ``n``
ascents with a prediction at that altitude, ``n_cut`` ascents that reached it but whose
prediction had left the data region below it (cut there, counted, not dropped), ``n_ellipse``
those with an ellipse. Written as OUT/verify/summary.csv (one row per source and altitude) and
OUT/verify/summary.nc (source x altitude [x level]).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from pipeline.outputs import lead_source
from pipeline.stats.calibration import CALIBRATION_LEVELS

SEASON_LEVELS = CALIBRATION_LEVELS
"""Ellipse levels whose coverage the summary reports (0.5, 0.9, 0.9973)."""

SUMMARY_ALTITUDES_M = (5_000.0, 10_000.0, 15_000.0, 20_000.0)
"""Altitudes of the printed table. [m]"""


def inside_column(level: float) -> str:
    """Summary column of the share inside the ellipse of ``level``: 'inside_99.73'."""
    return f"inside_{100 * level:g}"


def season_sources(leads_h) -> list[tuple[str, str, int | None]]:
    """(source name, --wind, --lead) of every source of the season summary."""
    forecasts = [(lead_source(lead), "forecast", int(lead)) for lead in leads_h]
    return [("analysis", "analysis", None), *forecasts, ("sounding", "sounding", None)]


def _std(x: pd.Series) -> float:
    return float(x.std(ddof=1)) if x.count() > 1 else np.nan


def summarise_season(tables: pd.DataFrame, sources: list[str]) -> pd.DataFrame:
    """Per (source, altitude) statistics of the per-sounding rows ``tables`` (the CSV
    columns plus ``source`` and one ``inside_<level>`` column per level: 1.0 inside, 0.0
    outside, NaN without an ellipse)."""
    rows = tables.assign(
        dx_east_m=tables["e_east"] * tables["t_s"],  # Eq. (1) inverted: R_e dtheta
        dx_north_m=tables["e_north"] * tables["t_s"],
        cut=tables["lat_pred"].isna() & tables["lat_obs"].notna(),
    )
    grouped = rows.groupby(["source", "altitude_m"], sort=False)
    out = pd.DataFrame(
        {
            "n": grouped["e_east"].count(),
            "n_cut": grouped["cut"].sum().astype(int),
            "e_east_bias": grouped["e_east"].mean(),
            "e_east_std": grouped["e_east"].agg(_std),
            "e_north_bias": grouped["e_north"].mean(),
            "e_north_std": grouped["e_north"].agg(_std),
            "dx_east_bias_m": grouped["dx_east_m"].mean(),
            "dx_east_std_m": grouped["dx_east_m"].agg(_std),
            "dx_north_bias_m": grouped["dx_north_m"].mean(),
            "dx_north_std_m": grouped["dx_north_m"].agg(_std),
            "error_mean_m": grouped["error_m"].mean(),
            "n_ellipse": grouped[inside_column(SEASON_LEVELS[-1])].count(),
        }
    )
    for level in SEASON_LEVELS:  # 1 inside, 0 outside, NaN without an ellipse
        out[inside_column(level)] = grouped[inside_column(level)].mean()
    out = out.reset_index()
    order = {name: i for i, name in enumerate(sources)}
    return out.sort_values(
        ["source", "altitude_m"], key=lambda c: c.map(order).fillna(c)
    ).reset_index(drop=True)


SEASON_TITLE = "verify-sounding season summary: errors against real ascents (Morani Eq. 1, 12)"


def season_dataset(summary: pd.DataFrame, attrs: dict) -> xr.Dataset:
    """summary.nc: every column on (source, altitude), the coverage on (source, altitude,
    level); ``attrs`` its global attributes."""
    ds = summary.rename(columns={"altitude_m": "altitude"}).set_index(["source", "altitude"])
    ds = xr.Dataset.from_dataframe(ds)
    inside = xr.concat(
        [ds[inside_column(level)] for level in SEASON_LEVELS],
        dim=xr.DataArray(list(SEASON_LEVELS), dims="level", name="level"),
    )
    ds = ds.drop_vars([inside_column(level) for level in SEASON_LEVELS])
    ds["inside_share"] = inside.transpose("source", "altitude", "level")
    units = {
        "e_east_bias": "m s-1",
        "e_east_std": "m s-1",
        "e_north_bias": "m s-1",
        "e_north_std": "m s-1",
        "dx_east_bias_m": "m",
        "dx_east_std_m": "m",
        "dx_north_bias_m": "m",
        "dx_north_std_m": "m",
        "error_mean_m": "m",
        "inside_share": "1",
    }
    for name, unit in units.items():
        ds[name].attrs["units"] = unit
    ds["altitude"].attrs = {"units": "m", "long_name": "altitude above mean sea level"}
    ds["level"].attrs = {"long_name": "probability held by the Eq. (12) ellipse"}
    for name in ("n", "n_cut", "n_ellipse"):
        ds[name] = ds[name].fillna(0).astype("int32")
    ds.attrs = attrs
    return ds


def format_table(summary: pd.DataFrame, altitudes_m=SUMMARY_ALTITUDES_M) -> str:
    """The printed table: one line per source and altitude of ``altitudes_m``."""
    head = (
        f"{'source':<9} {'alt km':>6} {'n':>3} {'cut':>3} {'e_east bias/std':>16} "
        f"{'e_north bias/std':>16} {'dx_east km':>12} {'dx_north km':>12} "
        + " ".join(f"{'in ' + f'{100 * lv:g}%':>8}" for lv in SEASON_LEVELS)
    )
    lines = [head]
    pick = summary[np.isin(summary["altitude_m"], altitudes_m)]
    for _, r in pick.iterrows():
        cover = " ".join(
            f"{'-' if np.isnan(r[inside_column(lv)]) else f'{100 * r[inside_column(lv)]:.0f}%':>8}"
            for lv in SEASON_LEVELS
        )
        lines.append(
            f"{r['source']:<9} {r['altitude_m'] / 1e3:>6g} {int(r['n']):>3} {int(r['n_cut']):>3} "
            f"{r['e_east_bias']:>7.2f}/{r['e_east_std']:<8.2f} "
            f"{r['e_north_bias']:>7.2f}/{r['e_north_std']:<8.2f} "
            f"{r['dx_east_bias_m'] / 1e3:>5.1f}/{r['dx_east_std_m'] / 1e3:<6.1f} "
            f"{r['dx_north_bias_m'] / 1e3:>5.1f}/{r['dx_north_std_m'] / 1e3:<6.1f} {cover}"
        )
    return "\n".join(lines)
