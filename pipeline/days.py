"""Launch days of the history and of the campaign, the altitude grid and the reference ascent
of a config (DESIGN 4.2)."""

from __future__ import annotations

import datetime as dt

import numpy as np

from pipeline.balloon.ascent import (
    AscentProfile,
    flight_duration_s,
    reference_profile,
    scale_factor,
)
from pipeline.config import Config, Schedule, Stats
from pipeline.outputs import lead_source


def _dates(start: dt.date, end: dt.date) -> list[dt.date]:
    return [start + dt.timedelta(days=i) for i in range((end - start).days + 1)]


def window_launches(dates, schedule: Schedule) -> np.ndarray:
    """Launch datetimes (datetime64[ns], sorted) of every hour of the window
    (``schedule.window_hours``) on each of ``dates``."""
    day0 = np.array([np.datetime64(d.isoformat(), "ns") for d in dates], dtype="datetime64[ns]")
    hours = np.array(schedule.window_hours, dtype="timedelta64[h]").astype("timedelta64[ns]")
    return np.sort((day0[:, None] + hours[None, :]).ravel())


def date_blocks(launch_sets, max_dates: int, max_launches: int) -> list[np.ndarray]:
    """The dates (datetime64[D]) of the launches of ``launch_sets`` (datetime64 arrays) in
    consecutive blocks of nearly equal sizes, of at most ``max_dates`` dates and about
    ``max_launches`` launches (all the hours of a date stay in its block)."""
    sets = [np.asarray(s, dtype="datetime64[ns]") for s in launch_sets]
    dates = np.unique(np.concatenate([s.astype("datetime64[D]") for s in sets]))
    if not dates.size:
        return []
    per_date = sum(s.size for s in sets) / dates.size
    size = max(min(max_dates, int(max_launches // per_date)), 1)
    return np.array_split(dates, -(-dates.size // size))


def on_dates(launches: np.ndarray, dates: np.ndarray) -> np.ndarray:
    """The launches (datetime64) whose date is one of ``dates``."""
    return launches[np.isin(launches.astype("datetime64[D]"), dates)]


def launch_hour(days) -> np.ndarray:
    """The launch hour UTC (int) of launch datetimes."""
    d = np.asarray(days, dtype="datetime64[ns]")
    return ((d - d.astype("datetime64[D]")) // np.timedelta64(1, "h")).astype(np.int64)


def next_launch_day(schedule: Schedule, now: dt.datetime) -> dt.date:
    """The date of the first launch (at ``launch_hour_utc``) after ``now`` (aware, any zone):
    tomorrow's for a nightly job run after today's launch hour."""
    utc = now.astimezone(dt.UTC)
    return utc.date() + dt.timedelta(days=int(utc.hour >= schedule.launch_hour_utc))


def history_days(cfg: Config) -> np.ndarray:
    """Launch datetimes of the statistics database: history dates in the season months, every
    hour of the window."""
    sc = cfg.schedule
    dates = [d for d in _dates(sc.history_start, sc.history_end) if d.month in sc.season_months]
    return window_launches(dates, sc)


def campaign_days(cfg: Config) -> np.ndarray:
    """Launch datetimes of the launch window (every day from campaign_start to campaign_end,
    every hour of the window)."""
    sc = cfg.schedule
    return window_launches(_dates(sc.campaign_start, sc.campaign_end), sc)


def all_days(cfg: Config) -> np.ndarray:
    """History and campaign launch datetimes, sorted, without duplicates."""
    return np.unique(np.concatenate([history_days(cfg), campaign_days(cfg)]))


def altitude_grid(stats: Stats, site_altitude_m: float = 0.0) -> np.ndarray:
    """Stats altitude grid [m above MSL]: multiples of the step above the site, up to the top."""
    step = stats.altitude_step_m
    first = (np.floor(site_altitude_m / step) + 1) * step
    return np.arange(first, stats.altitude_top_m + step / 2, step, dtype=np.float64)


def source_names(schedule: Schedule) -> list[str]:
    """Trajectory sources in database order: "sounding", "fc-66" ... "fc-06", "actual"."""
    return ["sounding", *[lead_source(lead) for lead in schedule.leads_longest_first], "actual"]


def reference_ascent(cfg: Config, altitude_m: np.ndarray) -> AscentProfile:
    """The reference ascent of ``cfg.balloon`` on ``altitude_m`` [m] from the site
    (:func:`pipeline.balloon.ascent.reference_profile`; the balloon rises: checked at load)."""
    return reference_profile(cfg.balloon, altitude_m, cfg.site.altitude_m)


def slowest_flight_s(cfg: Config) -> float:
    """Duration of the slowest ascent the config allows (free_lift_min) to the top of the
    grid (Eq. 11): the window a day's data must cover. [s]"""
    b = cfg.balloon
    profile = reference_ascent(cfg, altitude_grid(cfg.stats, cfg.site.altitude_m))
    k = float(scale_factor(b.free_lift_min, b.reference_free_lift, b))
    return flight_duration_s(profile.t_h_s, k)
