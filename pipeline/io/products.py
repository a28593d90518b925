"""Readers of the stage outputs (DESIGN 4.4): one place that opens every file a stage wrote.

Every reader names the file in its errors; a missing upstream file is one message,
``PATH: not found; run `balloon-pipeline STAGE` first`` (InputError, exit 2). ``is_synthetic``
is the one rule for "are these data synthetic?" (the config, or any file's ``synthetic``
attribute, read by :func:`synthetic_flag`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from pipeline.days import campaign_days, history_days
from pipeline.errors import DataError, InputError
from pipeline.graph import writer_of
from pipeline.outputs import (
    DECISION_COLUMNS,
    ERROR_STATS_NAME,
    FAILURE,
    OPTIMIZE_NAME,
    SUCCESS,
    TRAJECTORIES_NAME,
)
from pipeline.stats.error_stats import BIAS_CORRECTED, VelocityErrorStats
from pipeline.timeaxis import launch_label

ACTUAL = "actual"
"""The source of trajectories.nc the others are compared with."""
FALSE_WORDS = ("", "0", "0.0", "false", "no", "off", "none")
STAT_NAMES = ("mean_east", "std_east", "mean_north", "std_north")
LEGACY_OUTCOME = {"true": SUCCESS, "1": SUCCESS, "1.0": SUCCESS}
LEGACY_OUTCOME |= {"false": FAILURE, "0": FAILURE, "0.0": FAILURE}
"""Outcomes as earlier versions wrote them (True/False, 1/0)."""


def need(path: Path) -> Path:
    """``path``, or InputError naming the stage that writes it (pipeline.graph.writer_of)."""
    if not path.exists():
        raise InputError(f"{path}: not found; run `balloon-pipeline {writer_of(path.name)}` first")
    return path


def synthetic_flag(value) -> bool:
    """A ``synthetic`` attribute as a boolean: words and numbers, 0/false/no/off/none false."""
    if isinstance(value, bytes):
        value = value.decode(errors="replace")
    if isinstance(value, str):
        return value.strip().lower() not in FALSE_WORDS
    return bool(np.nan_to_num(np.asarray(value, dtype=float)).any())


def is_synthetic(cfg, *attrs) -> bool:
    """True when ``[data] synthetic`` says so or any of the attribute dicts (or datasets)
    carries a true ``synthetic`` attribute."""
    found = (getattr(a, "attrs", a).get("synthetic", 0) for a in attrs)
    return bool(cfg.data.synthetic) or any(synthetic_flag(v) for v in found)


def outputs_synthetic(cfg) -> bool:
    """:func:`is_synthetic` over the netCDF stage outputs present under OUT."""
    attrs = []
    for name in (OPTIMIZE_NAME, ERROR_STATS_NAME, TRAJECTORIES_NAME):
        path = cfg.out_dir / name
        if path.exists():
            with _open_netcdf(path) as ds:
                attrs.append(dict(ds.attrs))
    return is_synthetic(cfg, *attrs)


def _open_netcdf(path: Path) -> xr.Dataset:
    try:
        return xr.open_dataset(need(path), engine="netcdf4")
    except (OSError, ValueError) as err:
        raise DataError(f"{path}: cannot read as netCDF ({err})") from None


def _read_csv(path: Path, **kwargs) -> pd.DataFrame:
    try:
        return pd.read_csv(need(path), **kwargs)
    except (OSError, ValueError) as err:
        raise DataError(f"{path}: cannot read as CSV ({err})") from None


# ----------------------------------------------------------------------------- trajectories.nc


@dataclass(frozen=True)
class TrajectoryDB:
    """trajectories.nc in memory: arrays (day, source, altitude), days sorted."""

    path: Path
    day: np.ndarray
    source: list[str]
    altitude_m: np.ndarray
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    t_h_s: np.ndarray
    synthetic: bool

    def index(self, source: str) -> int:
        return self.source.index(source)

    @property
    def predicted(self) -> list[str]:
        """Every source but "actual", in file order."""
        return [s for s in self.source if s != ACTUAL]


def open_trajectories(cfg) -> TrajectoryDB:
    """OUT/trajectories.nc (DESIGN 4.4); t_h (altitude,) or 3-D is broadcast to lat's shape."""
    path = cfg.out_dir / TRAJECTORIES_NAME
    with _open_netcdf(path) as ds:
        missing = [v for v in ("lat", "lon", "t_h") if v not in ds.variables]
        if missing:
            raise DataError(
                f"{path}: missing variable(s) {', '.join(missing)}; expected lat, "
                f"lon, t_h (DESIGN 4.4). Found: {', '.join(map(str, ds.variables))}"
            )
        dims = ("day", "source", "altitude")
        if set(ds["lat"].dims) != set(dims) or set(ds["lon"].dims) != set(dims):
            raise DataError(f"{path}: lat/lon: expected dims {dims}, got {ds['lat'].dims}")
        if not set(ds["t_h"].dims) <= set(dims):
            raise DataError(f"{path}: t_h: expected dims within {dims}, got {ds['t_h'].dims}")
        day = ds["day"].values
        if not np.all(day[1:] > day[:-1]):  # an index reads the variables point by point
            ds = ds.sortby("day")
        sources = [str(s) for s in ds["source"].values]
        if ACTUAL not in sources:
            raise DataError(f'{path}: source: no "{ACTUAL}" trajectories (found {sources})')
        lat = ds["lat"].transpose(*dims)
        t_h = xr.broadcast(ds["t_h"], lat)[0].transpose(*dims)
        return TrajectoryDB(
            path=path,
            day=ds["day"].values.astype("datetime64[ns]"),
            source=sources,
            altitude_m=ds["altitude"].values.astype(np.float64),
            lat_deg=lat.values.astype(np.float64),
            lon_deg=ds["lon"].transpose(*dims).values.astype(np.float64),
            t_h_s=t_h.values.astype(np.float64),
            synthetic=is_synthetic(cfg, ds),
        )


def history_mask(cfg, db: TrajectoryDB) -> np.ndarray:
    """Days of ``db`` that are history days; DataError if there are none."""
    mask = np.isin(db.day, history_days(cfg))
    if not mask.any():
        sc = cfg.schedule
        raise DataError(
            f"{db.path}: day: no history days ({sc.history_start} to "
            f"{sc.history_end}, months {list(sc.season_months)}); rerun build-db"
        )
    return mask


def skipped_days(cfg, db: TrajectoryDB) -> dict[str, str]:
    """History/campaign days absent from the database or without an actual trajectory."""
    wanted = np.unique(np.concatenate([history_days(cfg), campaign_days(cfg)]))
    windowed = cfg.schedule.windowed
    missing = np.setdiff1d(wanted, db.day)
    out = {launch_label(d, windowed): f"not in {TRAJECTORIES_NAME}" for d in missing}
    no_actual = ~np.isfinite(db.lat_deg[:, db.index(ACTUAL)]).any(axis=-1)
    out.update({launch_label(d, windowed): "no actual trajectory" for d in db.day[no_actual]})
    return out


# ----------------------------------------------------------------------------- error_stats.nc


def read_error_stats(
    path: Path, sources, altitude_m=None, centre: str = BIAS_CORRECTED, launch_hour=None
) -> VelocityErrorStats:
    """The statistics of ``sources`` from error_stats.nc under the ``centre`` convention
    (``[stats] centre``), those of ``launch_hour`` when the file holds a launch window (dim
    launch_hour_utc); DataError naming the file when a variable, a source or the hour is
    missing, or the altitude grid differs from ``altitude_m``."""
    return read_error_stats_by_hour(path, sources, [launch_hour], altitude_m, centre)[launch_hour]


def read_error_stats_by_hour(
    path: Path, sources, launch_hours, altitude_m=None, centre: str = BIAS_CORRECTED
) -> dict:
    """:func:`read_error_stats` of each of ``launch_hours`` (None: no window), the file
    opened and its statistics read once: {hour: VelocityErrorStats}."""
    with _open_netcdf(path) as ds:
        windowed = "launch_hour_utc" in ds.dims
        if windowed:
            hours = [int(h) for h in ds["launch_hour_utc"].values]
            for launch_hour in launch_hours:
                if launch_hour not in hours:
                    raise DataError(
                        f"{path}: launch_hour_utc: no statistics for hour {launch_hour} (has "
                        f"{hours}); rerun fit-stats"
                    )
        missing = [v for v in STAT_NAMES if v not in ds.variables]
        if missing:
            raise DataError(f"{path}: missing variable(s) {', '.join(missing)} (DESIGN 4.4)")
        alt = ds["altitude"].values.astype(float)
        if altitude_m is not None and (
            alt.shape != np.shape(altitude_m) or not np.allclose(alt, altitude_m)
        ):
            raise DataError(
                f"{path}: altitude: grid differs from the config's [stats] grid; "
                "rerun build-db and fit-stats"
            )
        have = [str(v) for v in ds["source"].values]
        absent = [s for s in sources if s not in have]
        if absent:
            raise DataError(f"{path}: source: no statistics for {', '.join(absent)} (has {have})")
        names = list(STAT_NAMES) + (["n"] if "n" in ds.variables else [])
        every = ds[names].sel(source=list(sources)).load()
        attrs = {**ds.attrs, "path": str(path)}
    out = {}
    for launch_hour in launch_hours:
        sel = every.sel(launch_hour_utc=launch_hour) if windowed else every
        sel = sel.transpose("source", "altitude")
        out[launch_hour] = VelocityErrorStats(
            tuple(sources),
            alt,
            mean_east=sel["mean_east"].values.astype(float),
            std_east=sel["std_east"].values.astype(float),
            mean_north=sel["mean_north"].values.astype(float),
            std_north=sel["std_north"].values.astype(float),
            n=sel["n"].values if "n" in names else None,
            centre=centre,
            attrs=dict(attrs),
        )
    return out


def read_velocity_errors(path: Path, sources) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(days (D,) datetime64[ns], e_east, e_north (D, S, A) [m s-1]) of ``sources`` from
    error_stats.nc, days sorted; DataError naming the file when a variable or source is
    missing."""
    with _open_netcdf(path) as ds:
        missing = [v for v in ("e_east", "e_north") if v not in ds.variables]
        if missing:
            raise DataError(f"{path}: missing variable(s) {', '.join(missing)} (DESIGN 4.4)")
        have = [str(v) for v in ds["source"].values]
        absent = [s for s in sources if s not in have]
        if absent:
            raise DataError(f"{path}: source: no errors for {', '.join(absent)} (has {have})")
        sel = ds[["e_east", "e_north"]].sel(source=list(sources)).sortby("day")
        sel = sel.transpose("day", "source", "altitude")
        return (
            sel["day"].values.astype("datetime64[ns]"),
            sel["e_east"].values.astype(float),
            sel["e_north"].values.astype(float),
        )


def error_stats_sources(path: Path) -> list[str]:
    """The sources error_stats.nc holds statistics for."""
    with _open_netcdf(path) as ds:
        return [str(v) for v in ds["source"].values]


# ----------------------------------------------------------------------------- CSV outputs


def read_thresholds(path: Path, leads_h, launch_hour=None) -> np.ndarray:
    """Decision threshold of each lead (L,) from thresholds.csv (NaN: undefined index), of
    ``launch_hour`` when the file holds a launch window (column launch_hour_utc)."""
    df = _read_csv(path)
    if not {"lead_h", "threshold"} <= set(df.columns):
        raise DataError(f"{path}: expected columns lead_h, threshold; found {list(df.columns)}")
    if "launch_hour_utc" in df.columns:
        df = df[df["launch_hour_utc"].astype(int) == launch_hour]
        if df.empty:
            raise DataError(f"{path}: launch_hour_utc: no thresholds for hour {launch_hour}")
    by_lead = dict(zip(df["lead_h"].astype(int), df["threshold"].astype(float), strict=True))
    missing = [int(lead) for lead in leads_h if int(lead) not in by_lead]
    if missing:
        raise DataError(f"{path}: lead_h: no threshold for lead(s) {missing} h; rerun indices")
    return np.array([by_lead[int(lead)] for lead in leads_h], dtype=float)


def outcome_text(values) -> pd.Series:
    """actual_success as success | failure | unknown | pending ("" where empty)."""
    text = pd.Series(values).astype(str).str.strip().str.lower()
    text = text.replace(LEGACY_OUTCOME)
    return text.where(~pd.Series(values).isna(), "")


def outcome_value(values) -> np.ndarray:
    """actual_success as 1.0 (success), 0.0 (failure) or NaN (unknown, pending, empty), in
    the shape of ``values`` (a column, or a (day, lead) grid)."""
    shape = np.shape(values)
    text = outcome_text(np.ravel(np.asarray(values, dtype=object))).to_numpy(dtype=str)
    return np.select([text == SUCCESS, text == FAILURE], [1.0, 0.0], np.nan).reshape(shape)


def read_decisions_csv(path: Path, required=()) -> pd.DataFrame:
    """decisions.csv (or optimize_history.csv) with ``day`` as launch datetimes, ``decision``
    as text and ``actual_success`` as success | failure | unknown | pending."""
    df = _read_csv(path, parse_dates=["day"])
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise DataError(f"{path}: missing column(s) {', '.join(missing)}")
    df["decision"] = df["decision"].fillna("").astype(str)
    for text in ("reason", "outcome_reason"):
        if text in df:
            df[text] = df[text].astype(object).fillna("").astype(str)
    df["actual_success"] = outcome_text(df["actual_success"]).to_numpy()
    return df


def read_decisions_record(path: Path) -> pd.DataFrame | None:
    """An existing decisions.csv as written (None if absent), read so that its rows write
    back byte for byte (text columns as text; floats round-trip exactly)."""
    if not path.exists():
        return None
    text = {c: object for c in ("reason", "outcome_reason", "run_init", "issued_at")}
    return _read_csv(path, parse_dates=["day"], dtype=text)


def read_campaign(path: Path) -> pd.DataFrame:
    """campaign.csv (the post-flight table)."""
    return _read_csv(path)


# ----------------------------------------------------------------------------- optimize.nc

OPTIMIZE_VARIABLES = {
    "p_hat": ("day", "lead_h", "free_lift"),
    "p_good": ("day", "lead_h", "altitude"),
    "lat_pred": ("day", "lead_h", "altitude"),
    "lon_pred": ("day", "lead_h", "altitude"),
    "t_h": ("day", "lead_h", "altitude"),
    "lat_actual": ("day", "lead_h", "altitude"),
    "lon_actual": ("day", "lead_h", "altitude"),
}
"""optimize.nc variables and their dims (DESIGN 4.4)."""


def open_optimize(path: Path) -> xr.Dataset:
    """optimize.nc, with every variable of OPTIMIZE_VARIABLES on its dims (DataError if not)."""
    ds = _open_netcdf(path)
    for name, dims in OPTIMIZE_VARIABLES.items():
        if name not in ds or tuple(ds[name].dims) != dims:
            found = tuple(ds[name].dims) if name in ds else "absent"
            ds.close()
            raise DataError(f"{path}: variable {name}: expected dims {dims}, found {found}")
    return ds


def read_decisions(path: Path) -> pd.DataFrame:
    """decisions.csv with `day` as launch datetimes and `date` as calendar dates, sorted by
    day and lead (longest first)."""
    df = read_decisions_csv(path, DECISION_COLUMNS)
    df["date"] = df["day"].dt.date
    return df.sort_values(["day", "lead_h"], ascending=[True, False]).reset_index(drop=True)
