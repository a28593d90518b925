"""The planning climatology (DESIGN 4.8): which hours and weeks of the history reach the zone.

For every history date, every launch hour of the window and every free lift of a grid, the
"actual" trajectory (analyses followed in time) is flown with t_h = t_h_hat / k (Eq. 11)
and tagged by the zone in [h1, h2] (:func:`pipeline.stats.zones.zone_outcome`). The hours of
one date share one analysis run (:class:`pipeline.atmosphere.wind_field.AnalysisField`:
every snapshot from the first launch to the end of the last flight, loaded once), and every
(date, hour, free lift) of a block flies in one vectorised call. A block is one calendar
month of dates, so a monthly analysis file is read once.

Per (month, hour), :func:`summarise` gives the share of days on which some free lift
succeeds with its Wilson score interval, and the median over those days of the best free
lift: the middle of the free lifts that succeed (the one farthest from both failing edges
of the grid's successful range).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
from scipy.special import ndtri

from pipeline.balloon.ascent import flight_duration_s
from pipeline.coverage import analysis_availability
from pipeline.io.readers import open_cached
from pipeline.stats.zones import zone_outcome

Z_95 = float(ndtri(0.975))
"""Two-sided 95 % normal quantile of the Wilson interval (scipy.stats.norm.ppf: ndtri)."""


@dataclasses.dataclass(frozen=True)
class ClimatologyPlan:
    """What every date's flights share.

    hours (H,) launch hours UTC; free_lift (F,) [-]; altitude_m (A,) up to the first grid
    altitude at or above h2 [m]; t_h_s (F, A) time since launch at each free lift [s];
    zones (Z, 4) [deg]; h1_m, h2_m [m]; site_lat_deg, site_lon_deg [deg]; site_altitude_m [m].
    """

    hours: np.ndarray
    free_lift: np.ndarray
    altitude_m: np.ndarray
    t_h_s: np.ndarray
    zones: np.ndarray
    h1_m: float
    h2_m: float
    site_lat_deg: float
    site_lon_deg: float
    site_altitude_m: float = 0.0

    @property
    def flight_s(self) -> float:
        """The slowest flight to the top of ``altitude_m``. [s]"""
        return flight_duration_s(self.t_h_s)


@dataclasses.dataclass
class ClimatologyBlock:
    """The flights of one block of dates."""

    dates: np.ndarray
    """(D,) datetime64[D]."""
    outcome: np.ndarray
    """(D, H, F) 1.0 success, 0.0 failure, NaN unknown (no data or left the data)."""
    reason: np.ndarray
    """(D, H) object: why the analyses cannot fly that launch, "" when they can."""


def launch_seconds(dates: np.ndarray, hours: np.ndarray) -> np.ndarray:
    """Launch times (D, H) [s since 1970] of ``dates`` (datetime64[D]) at ``hours`` UTC."""
    day_s = np.asarray(dates, dtype="datetime64[D]").astype("datetime64[s]").astype(np.int64)
    return day_s[:, None].astype(float) + np.asarray(hours, dtype=float)[None, :] * 3600.0


def fly_dates(dates, *, plan: ClimatologyPlan, analysis_paths) -> ClimatologyBlock:
    """Outcomes of every (date, hour, free lift) of ``dates`` (one dask task)."""
    from pipeline.atmosphere.wind_field import AnalysisField
    from pipeline.trajectory import integrate_ascents

    dates = np.asarray(dates, dtype="datetime64[D]")
    ana = open_cached("analysis", analysis_paths)
    n_d, n_h, n_f = dates.size, plan.hours.size, plan.free_lift.size
    launch_s = launch_seconds(dates, plan.hours)
    reason = analysis_availability(launch_s.ravel(), plan.flight_s, ana).reshape(n_d, n_h)
    outcome = np.full((n_d, n_h, n_f), np.nan)
    ok = reason == ""
    flown = np.flatnonzero(ok.any(axis=1))
    if flown.size:
        first = np.where(ok[flown], launch_s[flown], np.inf).min(axis=1)
        last = np.where(ok[flown], launch_s[flown], -np.inf).max(axis=1)
        field = AnalysisField.from_dataset(ana, first, last + plan.flight_s)
        for r in np.flatnonzero(~field.finite_run):
            reason[flown[r]] = np.where(ok[flown[r]], "NaN in the analyses", reason[flown[r]])
        ok &= reason == ""
        run_of_date = np.full(n_d, -1)
        run_of_date[flown] = np.arange(flown.size)
        d, h = np.nonzero(ok)
        n = d.size * n_f
        traj = integrate_ascents(
            field,
            np.repeat(launch_s[d, h], n_f),
            np.full(n, plan.site_lat_deg),
            np.full(n, plan.site_lon_deg),
            plan.altitude_m,
            np.tile(plan.t_h_s, (d.size, 1)),
            run=np.repeat(run_of_date[d], n_f),
            launch_altitude_m=plan.site_altitude_m,
        )
        shape = (d.size, n_f, plan.altitude_m.size)
        outcome[d, h] = zone_outcome(
            traj.lat.reshape(shape),
            traj.lon.reshape(shape),
            plan.t_h_s,
            plan.altitude_m,
            plan.h1_m,
            plan.h2_m,
            plan.zones,
        )
    return ClimatologyBlock(dates, outcome, reason)


def day_success(outcome: np.ndarray) -> np.ndarray:
    """Per launch (..., F) -> (...): 1.0 if some free lift succeeds, 0.0 if every one fails,
    NaN otherwise (no success and some unknown)."""
    any_success = (outcome == 1.0).any(axis=-1)
    all_fail = (outcome == 0.0).all(axis=-1)
    return np.where(any_success, 1.0, np.where(all_fail, 0.0, np.nan))


def best_free_lift(outcome: np.ndarray, free_lift: np.ndarray) -> np.ndarray:
    """Per launch (..., F) -> (...): the median of the free lifts that succeed, NaN if none."""
    lifts = np.where(outcome == 1.0, np.asarray(free_lift, dtype=float), np.nan)
    with np.errstate(all="ignore"):
        ok = np.asarray(np.isfinite(lifts).any(axis=-1))
        return np.where(ok, np.nanmedian(np.where(ok[..., None], lifts, 0.0), axis=-1), np.nan)


def wilson_interval(k, n, z: float = Z_95) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of a binomial proportion k / n (NaN where n = 0)."""
    k, n = np.asarray(k, dtype=float), np.asarray(n, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        centre = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z / (1 + z * z / n) * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


def summarise(dates: np.ndarray, hours: np.ndarray, success: np.ndarray, f_best: np.ndarray):
    """climatology.csv rows per (month, launch_hour_utc): n_days (known outcomes),
    success_rate, ci_lo, ci_hi (Wilson 95 %), f_best_median. success, f_best (D, H)."""
    months = pd.DatetimeIndex(np.asarray(dates, dtype="datetime64[ns]")).month.to_numpy()
    rows = []
    for m in pd.unique(months):
        sel = months == m
        for j, hour in enumerate(np.asarray(hours)):
            s = success[sel, j]
            n = int(np.isfinite(s).sum())
            k = int((s == 1.0).sum())
            lo, hi = wilson_interval(k, n)
            fb = f_best[sel, j]
            rows.append(
                {
                    "month": int(m),
                    "launch_hour_utc": int(hour),
                    "n_days": n,
                    "success_rate": k / n if n else np.nan,
                    "ci_lo": float(lo),
                    "ci_hi": float(hi),
                    "f_best_median": float(np.median(fb[np.isfinite(fb)])) if k else np.nan,
                }
            )
    return pd.DataFrame(rows)


def season_start(dates: np.ndarray, season_months) -> np.ndarray:
    """The 1st of the season's first month (the month of ``season_months`` whose predecessor
    is not in the season; January for a whole year) at or before each date (datetime64[D])."""
    months = set(season_months)
    first = next((m for m in sorted(months) if ((m - 2) % 12) + 1 not in months), 1)
    d = np.asarray(dates, dtype="datetime64[D]")
    month = d.astype("datetime64[M]")
    month_of_year = month.astype(np.int64) % 12 + 1
    back = (month_of_year - first) % 12
    return (month - back.astype("timedelta64[M]")).astype("datetime64[D]")
