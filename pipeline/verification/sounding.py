"""Predictions flown along real radiosonde ascents (Morani et al. 2009, Sec. V.A).

The predicted trajectory flies the sounding's own altitude-time profile (zero error in rate
of climb, as in the paper) through a wind source: the gridded analysis, a forecast lead, or
the sounding's own profile. At each altitude of a grid it gives the position error, the
velocity errors of Eq. (1) and whether the real balloon is inside the ellipses of Eq. (12).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from pipeline.atmosphere.sounding_field import ProfileField
from pipeline.atmosphere.wind_field import AnalysisField, ForecastField
from pipeline.coverage import (
    analyses_cover,
    analysis_step_s,
    forecast_inits_s,
    run_axes,
    run_covers,
)
from pipeline.errors import DataError
from pipeline.io.readers import open_analysis, open_forecast
from pipeline.io.soundings import Sounding, Track, great_circle_m, path_length_m
from pipeline.outputs import lead_source
from pipeline.stats.dispersion import PAPER_LEVEL, dispersion_ellipse, inside_ellipse
from pipeline.stats.error_stats import VelocityErrorStats
from pipeline.stats.velocity import velocity_errors
from pipeline.timeaxis import iso, to_datetime64, to_seconds
from pipeline.trajectory import integrate_ascents
from pipeline.verification.season import SEASON_LEVELS, inside_column, season_sources

# ----------------------------------------------------------------------------- integration


def predict_track(field, track: Track, run=None) -> tuple[np.ndarray, np.ndarray]:
    """Predicted (lat, lon) [deg] at every sample of ``track``: the balloon flies the track's
    own altitude-time profile (zero rate-of-climb error, Sec. V.A) through ``field``, from
    the track's first position, with :func:`pipeline.trajectory.integrate_ascents` stepping
    from sample to sample (1 Hz for ARM). NaN from the first sample the field does not cover.
    """
    t_s = to_seconds(track.time)
    traj = integrate_ascents(
        field,
        t_s[:1],
        track.lat[:1],
        track.lon[:1],
        track.altitude_m[1:],
        t_s[1:] - t_s[0],
        run=run,
        launch_altitude_m=float(track.altitude_m[0]),
    )
    lat = np.concatenate([track.lat[:1], traj.lat[0]])
    lon = np.concatenate([track.lon[:1], traj.lon[0]])
    return lat, lon


# ----------------------------------------------------------------------------- wind sources


@dataclass
class WindSource:
    """A wind field for one sounding, with its forecast run index and a label."""

    field: object
    run: np.ndarray | None
    label: str
    stats_source: str | None
    """The source of OUT/error_stats.nc whose ellipse applies, or None."""


class GriddedData:
    """Opens the gridded analysis/forecast once for many soundings."""

    def __init__(self, cfg, wind: str):
        self.cfg, self.wind = cfg, wind
        self._ds = None

    def dataset(self):
        if self._ds is None:
            pattern = self.cfg.data.analysis if self.wind == "analysis" else self.cfg.data.forecast
            opener = open_analysis if self.wind == "analysis" else open_forecast
            self._ds = opener(str(self.cfg.resolve(pattern)))
        return self._ds


def flight_track(sounding: Sounding) -> Track:
    """The measured positions of ``sounding``; DataError where the file has none."""
    if sounding.track is None:
        raise DataError(
            f"{sounding.path}: {sounding.format} sounding has no positions (no GPS track); "
            f"verify-sounding needs a track, e.g. an ARM sondewnpn file"
        )
    return sounding.track


def nominal_time(launch: np.datetime64) -> np.datetime64:
    """The synoptic hour a sounding belongs to: its release time rounded to the hour."""
    hour = np.timedelta64(1, "h")
    base = launch.astype("datetime64[h]").astype("datetime64[ns]")
    return base + hour if launch - base >= np.timedelta64(30, "m") else base


def wind_source(
    sounding: Sounding,
    wind: str,
    lead_h: int | None,
    gridded: GriddedData | None,
) -> WindSource:
    """The field the prediction flies through (see the module docstring and
    :func:`forecast_run`)."""
    if wind == "sounding":
        return WindSource(ProfileField(sounding.profile), None, "sounding profile", "sounding")
    if gridded is None:
        raise ValueError(f"wind {wind!r} needs the gridded data")
    t = flight_track(sounding).time
    init = forecast_run(sounding, wind, lead_h, gridded)
    if init is None:
        analysis = AnalysisField.from_dataset(gridded.dataset(), t[0], t[-1])
        return WindSource(analysis, None, "analysis at flight time", None)
    field = ForecastField.from_dataset(gridded.dataset(), [init], valid_start=t[0], valid_end=t[-1])
    effective = int((nominal_time(t[0]) - init) / np.timedelta64(1, "h"))
    label = f"forecast init {iso(init, 'm')[:13]} (lead {effective} h)"
    return WindSource(field, np.zeros(1, dtype=int), label, lead_source(lead_h))


def forecast_run(
    sounding: Sounding, wind: str, lead_h: int | None, gridded: GriddedData
) -> np.datetime64 | None:
    """Check that the gridded data cover the flight; the init time of the forecast run it
    flies through (None for the analysis).

    The gridded sources are chosen as build-db chooses them, so that the fitted statistics
    apply: the analyses must bracket the flight without a gap (at most 1.5 analysis steps
    between two snapshots); "fc-LL" is the run initialised on the data's init hours at or
    before the sounding's synoptic hour minus LL, and its steps must bracket the flight.
    DataError (naming the sounding) where the data do not have them.
    """
    ds = gridded.dataset()
    t = flight_track(sounding).time
    t0_s, t1_s = to_seconds(t[[0, -1]])
    flight = f"{sounding.path}: flight {iso(t[0], 'm')} .. {iso(t[-1], 'm')}"
    if wind == "analysis":
        times_s = to_seconds(ds["time"].values)
        native_s = analysis_step_s(times_s)
        if not analyses_cover(times_s, np.array([t0_s]), np.array([t1_s]))[0]:
            raise DataError(
                f"{flight}: the analyses {gridded.cfg.data.analysis} do not cover it without a "
                f"gap (they cover {iso(ds['time'].values[0], 'm')} .. "
                f"{iso(ds['time'].values[-1], 'm')}"
                f" every {native_s / 3600:g} h)"
            )
        return None
    if lead_h is None:
        raise ValueError(f"wind {wind!r} needs lead_h")
    nominal = nominal_time(t[0])
    inits_s, steps_s = run_axes(ds)
    wanted_s = to_seconds(nominal) - lead_h * 3600.0
    init_s = float(forecast_inits_s(inits_s, np.array([wanted_s]))[0])
    init = to_datetime64([init_s])[0]
    run = f"forecast init {iso(init, 'm')} ({lead_source(lead_h)} of {iso(nominal, 'm')})"
    if not np.isin(init_s, inits_s):
        raise DataError(
            f"{flight}: {run} not in the data {gridded.cfg.data.forecast} (inits "
            f"{iso(ds['init'].values.min(), 'm')} .. {iso(ds['init'].values.max(), 'm')})"
        )
    lo_s, hi_s = t0_s - init_s, t1_s - init_s
    if not run_covers(steps_s, init_s, np.array([t0_s]), np.array([t1_s]))[0]:
        have = ", ".join(f"{h:g}" for h in steps_s / 3600)
        raise DataError(
            f"{flight}: {run} needs steps at or before {lo_s / 3600:g} h and at or after "
            f"{hi_s / 3600:g} h; the data's steps are {have} h"
        )
    return init


# ----------------------------------------------------------------------------- verification


@dataclass(frozen=True)
class Verification:
    """One sounding against its prediction: full-rate arrays and the table on the grid."""

    sounding: Sounding
    label: str
    t_s: np.ndarray
    """Seconds since launch of every track sample. [s]"""
    lat_pred: np.ndarray
    lon_pred: np.ndarray
    error_m: np.ndarray
    path_m: np.ndarray
    table: pd.DataFrame
    """One row per grid altitude (the CSV)."""
    ellipses: object | None
    """:class:`pipeline.stats.dispersion.Ellipse` on the grid, or None."""


def ellipse_test(table: pd.DataFrame, stats: VelocityErrorStats | None, level: float):
    """The Eq. (12) ellipses of ``level`` around the predictions of ``table`` (one row per
    altitude: altitude_m, t_s, lat_pred, lon_pred, lat_obs, lon_obs) from ``stats``, and
    whether each observed position is inside: (Ellipse or None, boolean Series with NA where
    there is no prediction or no statistics). The ellipses are centred on the prediction
    shifted by the fitted mean error when the statistics are bias-corrected ([stats] centre),
    as P_good is; ``stats`` holds one source."""
    inside = pd.Series([pd.NA] * len(table), dtype="boolean", index=table.index)
    if stats is None:
        return None, inside
    z, t_h = table["altitude_m"].to_numpy(), table["t_s"].to_numpy()
    lat_pred, lon_pred = table["lat_pred"].to_numpy(), table["lon_pred"].to_numpy()
    mean_e, std_e, mean_n, std_n = stats.at(z)
    ellipses = dispersion_ellipse(
        lat_pred,
        lon_pred,
        t_h,
        std_e,
        std_n,
        level=level,
        mean_east_m_s=mean_e,
        mean_north_m_s=mean_n,
        bias_corrected=stats.bias_corrected,
    )
    have = np.isfinite(std_e) & np.isfinite(std_n) & np.isfinite(lat_pred)
    observed = inside_ellipse(table["lat_obs"].to_numpy(), table["lon_obs"].to_numpy(), ellipses)
    inside[:] = observed
    inside[~have] = pd.NA
    return ellipses, inside


def verify(
    sounding: Sounding,
    source: WindSource,
    altitudes_m: np.ndarray,
    stats: VelocityErrorStats | None,
) -> Verification:
    """Predict along the sounding's own altitude-time profile and compare (Eqs. 1, 12), with
    the ellipses of :func:`ellipse_test`."""
    tr = flight_track(sounding)
    lat_p, lon_p = predict_track(source.field, tr, run=source.run)
    t_s = to_seconds(tr.time) - to_seconds(tr.time[:1])
    error_full = great_circle_m(lat_p, lon_p, tr.lat, tr.lon)
    path_full = path_length_m(tr.lat, tr.lon)
    z = grid_altitudes(tr, altitudes_m)
    lat_pred, lon_pred = (np.interp(z, tr.altitude_m, y) for y in (lat_p, lon_p))
    table = comparison_table(tr, z, lat_pred, lon_pred)  # NaN propagates where the field ended
    ellipses, inside = ellipse_test(table, stats, PAPER_LEVEL)
    if stats is not None:  # then the ellipses are drawn
        table["std_east"], table["std_north"] = stats.at(z)[1::2]
        table["ellipse_east_m"] = ellipses.semi_east_m
        table["ellipse_north_m"] = ellipses.semi_north_m
    table["inside_ellipse"] = inside
    return Verification(
        sounding, source.label, t_s, lat_p, lon_p, error_full, path_full, table, ellipses
    )


def grid_altitudes(track: Track, altitudes_m: np.ndarray) -> np.ndarray:
    """The grid altitudes the track passes through (above its first fix, up to its top). [m]"""
    return altitudes_m[(altitudes_m > track.altitude_m[0]) & (altitudes_m <= track.altitude_m[-1])]


def comparison_table(track: Track, z, lat_pred, lon_pred) -> pd.DataFrame:
    """Observed against predicted at grid altitudes ``z``: positions, the position error, the
    path flown and the Eq. (1) velocity errors (actual minus predicted)."""
    t_s = to_seconds(track.time) - to_seconds(track.time[:1])

    def at_z(y):
        return np.interp(z, track.altitude_m, y)

    t_h = at_z(t_s)
    lat_obs, lon_obs = at_z(track.lat), at_z(track.lon)
    e_east, e_north = velocity_errors(lat_pred, lon_pred, lat_obs, lon_obs, t_h)
    table = pd.DataFrame(
        {
            "altitude_m": z,
            "t_s": t_h,
            "lat_pred": lat_pred,
            "lon_pred": lon_pred,
            "lat_obs": lat_obs,
            "lon_obs": lon_obs,
            "error_m": great_circle_m(lat_pred, lon_pred, lat_obs, lon_obs),
            "path_m": at_z(path_length_m(track.lat, track.lon)),
            "e_east": e_east,
            "e_north": e_north,
        }
    )
    table["error_pct_path"] = 100.0 * table["error_m"] / table["path_m"].where(table["path_m"] > 0)
    return table


SeasonSkipped = dict[str, str | dict[str, str]]
"""Per season source, why it was left out, or per sounding its data do not cover why."""

SEASON_SUBSTEPS = 5
"""Midpoint steps per altitude-grid interval of the season's predictions (50 m at a 250 m
grid: about 10 s of a 5 m/s ascent, the resolution of a radiosonde's reported levels)."""


def season_predictions(field, soundings: list[Sounding], runs, altitudes_m: np.ndarray):
    """Predicted (lat, lon) [deg], shape (n soundings, m altitudes), of every sounding at
    once along its own altitude-time profile through ``field`` (run ``runs[i]``), stepping
    on the altitude grid (:data:`SEASON_SUBSTEPS` per interval, as build-db); NaN above a
    sounding's top and from where its prediction left the data."""
    tracks = [flight_track(s) for s in soundings]
    t_h = np.stack(
        [
            np.interp(
                altitudes_m,
                tr.altitude_m,
                to_seconds(tr.time) - to_seconds(tr.time[:1]),
                left=0.0,
                right=np.nan,
            )
            for tr in tracks
        ]
    )
    traj = integrate_ascents(
        field,
        np.array([to_seconds(tr.time[:1])[0] for tr in tracks]),
        np.array([tr.lat[0] for tr in tracks]),
        np.array([tr.lon[0] for tr in tracks]),
        altitudes_m,
        t_h,
        run=runs,
        launch_altitude_m=min(float(tr.altitude_m[0]) for tr in tracks),
        substeps=SEASON_SUBSTEPS,
    )
    return traj.lat, traj.lon


def season_tables(cfg, results: list[Verification], stats_of, altitudes_m, gridded, rep):
    """Every sounding of ``results`` through every source of the season summary: the
    per-sounding comparison tables with ``source`` and the coverage at each ellipse level.
    ``stats_of(name)`` gives a source's statistics; ``gridded`` maps --wind to its data. A
    source whose data cannot be opened is left out (warned); a sounding its data do not
    cover is listed. Returns (tables, {source: reason or {sounding: reason}})."""

    soundings = [r.sounding for r in results]
    top = max(float(flight_track(s).altitude_m[-1]) for s in soundings)
    grid = altitudes_m[altitudes_m <= top + altitudes_m[0]]
    frames = []
    skipped: SeasonSkipped = {}
    for name, wind, lead in season_sources(cfg.schedule.forecast_leads_h):
        covered, inits, not_covered = [], [], {}
        if wind != "sounding":
            gridded.setdefault(wind, GriddedData(cfg, wind))
            try:
                ds = gridded[wind].dataset()
            except DataError as err:
                rep.warn(f"season summary without {name}: {err}")
                skipped[name] = str(err)
                continue
        for s in soundings:
            try:
                inits.append(
                    forecast_run(s, wind, lead, gridded[wind]) if wind != "sounding" else None
                )
            except DataError as err:
                not_covered[str(s.path)] = str(err)
                continue
            covered.append(s)
        if not_covered:
            skipped[name] = not_covered
        if not covered:
            continue
        starts = np.array([flight_track(s).time[0] for s in covered])
        ends = np.array([flight_track(s).time[-1] for s in covered])
        runs = np.arange(len(covered))
        if wind == "analysis":
            lat, lon = season_predictions(
                AnalysisField.from_dataset(ds, starts, ends), covered, runs, grid
            )
        elif wind == "forecast":
            field = ForecastField.from_dataset(ds, inits, valid_start=starts, valid_end=ends)
            lat, lon = season_predictions(field, covered, runs, grid)
        else:
            rows = [season_predictions(ProfileField(s.profile), [s], None, grid) for s in covered]
            lat, lon = (np.concatenate([r[k] for r in rows]) for k in (0, 1))
        stats = stats_of(name)
        for i, s in enumerate(covered):
            track = flight_track(s)
            z = grid_altitudes(track, grid)
            at = np.searchsorted(grid, z)
            table = comparison_table(track, z, lat[i, at], lon[i, at])
            inside = {
                inside_column(lv): ellipse_test(table, stats, lv)[1].to_numpy(
                    float, na_value=np.nan
                )
                for lv in SEASON_LEVELS
            }
            frames.append(table.assign(source=name, **inside))
    return pd.concat(frames, ignore_index=True), skipped
