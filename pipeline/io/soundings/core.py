"""The canonical radiosonde ascent (:class:`Sounding`) and the cleaning every format shares.

Every reader renames and converts once, into a :class:`Sounding`: an optional GPS ``track``
(time, lat, lon, altitude) and a wind ``profile`` (altitude, pressure, u, v, temperature) in SI
units, rows ordered bottom to top with altitude strictly increasing. Bad rows are removed and
counted by reason (:data:`REMOVAL_REASONS`). Wind components follow the meteorological
convention: a wind *from* direction d with speed s blows towards d + 180, u = -s sin(d),
v = -s cos(d) (WMO No. 8), so a wind from 270 deg has u > 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from pipeline.errors import DataError
from pipeline.io.soundings.geodesy import track_from_winds

REMOVAL_REASONS = ("missing", "qc_flagged", "dropout", "not_ascending", "descent")
"""Why rows are removed: a needed value is absent; a QC flag marks it bad; the sonde repeats
its previous fix (telemetry or GPS dropout); the altitude is not above the highest level so
far; the row follows the highest level (descent after burst)."""

FORMATS = (
    "arm",
    "wyoming",
    "wyoming-csv",
    "igra2-raw",
    "igra2-derived",
    "raob",
    "cf-trajectory",
    "bufr-temp",
)


@dataclass(frozen=True)
class Track:
    """Measured positions of the balloon, one row per kept sample."""

    time: np.ndarray
    """UTC, datetime64[ns]."""
    lat: np.ndarray
    """[deg north]"""
    lon: np.ndarray
    """[deg east]"""
    altitude_m: np.ndarray
    """Above mean sea level. [m]"""


@dataclass(frozen=True)
class Profile:
    """Measured wind and thermodynamic profile, altitude strictly increasing."""

    altitude_m: np.ndarray
    """Geometric altitude above mean sea level: GPS altitude (ARM), or the geopotential height
    of the text formats converted like the gridded fields' zg (US76 Eq. 18 inverted). [m]"""
    pressure_pa: np.ndarray
    """[Pa]"""
    u: np.ndarray
    """Eastward wind. [m s-1]"""
    v: np.ndarray
    """Northward wind. [m s-1]"""
    temperature_k: np.ndarray
    """[K]"""


@dataclass(frozen=True)
class Sounding:
    """One radiosonde ascent in canonical form."""

    path: Path
    format: str
    """One of :data:`FORMATS`."""
    station: str
    launch_time: np.datetime64 | None
    """Release time (UTC), datetime64[ns]; None when the file does not say."""
    station_lat: float | None
    station_lon: float | None
    profile: Profile
    track: Track | None
    """None when the file has no positions (Wyoming, IGRA2)."""
    n_rows: int
    """Data rows in the file before cleaning."""
    removed: dict[str, int] = field(default_factory=dict)
    """Rows removed, by reason (every key of :data:`REMOVAL_REASONS`)."""
    filled: int = 0
    """Rows whose pressure or temperature was interpolated in altitude from neighbours."""
    positions: str = "measured"
    """How the track's positions were obtained: "measured" (GPS, radar), or reconstructed
    from the reported winds (CF trajectory files written by `fetch` say how)."""

    @property
    def stem(self) -> str:
        return self.path.stem


# ----------------------------------------------------------------------------- cleaning


def _clean(
    path: Path,
    columns: dict[str, np.ndarray],
    *,
    flagged: np.ndarray | None = None,
    has_track: bool = False,
) -> tuple[dict[str, np.ndarray], dict[str, int], int]:
    """Remove and count bad rows; fill pressure/temperature holes; keep the ascent only.

    ``columns`` holds float arrays of one length with NaN for absent values: ``altitude_m``,
    ``u``, ``v`` (needed), ``pressure_pa``, ``temperature_k`` (filled by interpolation in
    altitude, pressure log-linearly, inside the range of rows that have them), and for a
    track ``time_s``, ``lat``, ``lon`` (needed). ``flagged``: rows a QC flag marks bad
    (counted as qc_flagged even where the flagged value is also absent).
    Returns the kept columns, the removal counts and the number of filled rows.
    """
    n = len(columns["altitude_m"])
    needed = ["altitude_m", "u", "v"] + (["time_s", "lat", "lon"] if has_track else [])
    flagged = np.zeros(n, dtype=bool) if flagged is None else np.asarray(flagged, dtype=bool)
    missing = np.zeros(n, dtype=bool)
    for name in needed:
        missing |= ~np.isfinite(columns[name])
    missing &= ~flagged
    good = ~missing & ~flagged

    cols = {k: np.asarray(v, dtype=np.float64).copy() for k, v in columns.items()}
    filled = np.zeros(n, dtype=bool)
    for name, transform, inverse in (
        ("pressure_pa", np.log, np.exp),
        ("temperature_k", lambda x: x, lambda x: x),
    ):
        have = good & np.isfinite(cols[name])
        hole = good & ~have
        if hole.any() and have.sum() >= 2:
            order = np.argsort(cols["altitude_m"][have])
            z_have = cols["altitude_m"][have][order]
            y_have = transform(cols[name][have][order])
            z_hole = cols["altitude_m"][hole]
            inside = (z_hole >= z_have[0]) & (z_hole <= z_have[-1])
            values = np.full(z_hole.shape, np.nan)
            values[inside] = inverse(np.interp(z_hole[inside], z_have, y_have))
            cols[name][hole] = values
            filled[hole] = inside
        unfillable = good & ~np.isfinite(cols[name])
        missing |= unfillable
        good &= ~unfillable

    dropout = np.zeros(n, dtype=bool)
    if has_track:
        idx = np.flatnonzero(good)
        same = np.ones(len(idx) - 1, dtype=bool) if len(idx) > 1 else np.zeros(0, dtype=bool)
        for name in ("lat", "lon", "altitude_m"):
            same &= np.diff(cols[name][idx]) == 0
        dropout[idx[1:][same]] = True
        good &= ~dropout

    idx = np.flatnonzero(good)
    descent = np.zeros(n, dtype=bool)
    not_ascending = np.zeros(n, dtype=bool)
    if len(idx):
        z = cols["altitude_m"][idx]
        top = int(np.argmax(z))
        descent[idx[top + 1 :]] = True
        z_up = z[: top + 1]
        prev_max = np.concatenate([[-np.inf], np.maximum.accumulate(z_up)[:-1]])
        not_ascending[idx[: top + 1][z_up <= prev_max]] = True
        good &= ~descent & ~not_ascending

    removed = {
        "missing": int(missing.sum()),
        "qc_flagged": int(flagged.sum()),
        "dropout": int(dropout.sum()),
        "not_ascending": int(not_ascending.sum()),
        "descent": int(descent.sum()),
    }
    if good.sum() < 2:
        reasons = ", ".join(f"{k} {v}" for k, v in removed.items() if v)
        raise DataError(
            f"{path}: no usable sounding rows: {int(good.sum())} of {n} kept "
            f"(removed: {reasons or 'none'}); need at least 2 levels with "
            f"altitude, wind, pressure and temperature"
        )
    return {k: v[good] for k, v in cols.items()}, removed, int((filled & good).sum())


def wind_components(direction_deg, speed_m_s) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) [m s-1] of a wind from ``direction_deg`` (meteorological, clockwise from north)."""
    d = np.deg2rad(np.asarray(direction_deg, dtype=np.float64))
    s = np.asarray(speed_m_s, dtype=np.float64)
    return -s * np.sin(d), -s * np.cos(d)


def build(
    path: Path,
    fmt: str,
    columns: dict[str, np.ndarray],
    *,
    station: str,
    launch_time,
    station_lat,
    station_lon,
    flagged=None,
    time0=None,
    positions: str = "measured",
) -> Sounding:
    """Clean ``columns`` and assemble the Sounding (track when ``time_s`` is present)."""
    has_track = "time_s" in columns
    cols, removed, filled = _clean(path, columns, flagged=flagged, has_track=has_track)
    profile = Profile(
        altitude_m=cols["altitude_m"],
        pressure_pa=cols["pressure_pa"],
        u=cols["u"],
        v=cols["v"],
        temperature_k=cols["temperature_k"],
    )
    track = None
    if has_track:
        time = time0 + np.round(cols["time_s"] * 1e9).astype("timedelta64[ns]")
        track = Track(time=time, lat=cols["lat"], lon=cols["lon"], altitude_m=cols["altitude_m"])
        launch_time = time[0] if launch_time is None else launch_time
        station_lat = float(cols["lat"][0]) if station_lat is None else station_lat
        station_lon = float(cols["lon"][0]) if station_lon is None else station_lon
    return Sounding(
        path=path,
        format=fmt,
        station=station,
        launch_time=launch_time,
        station_lat=station_lat,
        station_lon=station_lon,
        profile=profile,
        track=track,
        n_rows=len(columns["altitude_m"]),
        removed=removed,
        filled=filled,
        positions=positions,
    )


def read_records(path: Path, records, read_one, skipped: list[str] | None) -> list[Sounding]:
    """The soundings of a multi-record file: ``read_one(record)`` for each (label, record) of
    ``records``; a record that raises DataError is left out and named with why in ``skipped``
    (when given). DataError if no record is good."""
    soundings: list[Sounding] = []
    bad: list[str] = []
    for label, record in records:
        try:
            soundings.append(read_one(record))
        except DataError as err:
            bad.append(f"{label}: {str(err).removeprefix(f'{path}: ')}")
    if not soundings:
        first = f" ({bad[0]})" if bad else ""
        raise DataError(f"{path}: no usable sounding in {len(bad)} records{first}")
    if skipped is not None:
        skipped += bad
    return soundings


def heights_from_pressure(height_m, pressure_pa) -> np.ndarray:
    """``height_m`` with its holes filled log-linearly in pressure from the levels that have
    both (inside their range; NaN elsewhere). [m, Pa]"""
    z, p = np.asarray(height_m, np.float64).copy(), np.asarray(pressure_pa, np.float64)
    known = np.isfinite(z) & np.isfinite(p) & (p > 0)
    hole = ~np.isfinite(z) & np.isfinite(p) & (p > 0)
    if known.sum() >= 2 and hole.any():
        order = np.argsort(-p[known])
        lnp = -np.log(p[known][order])
        z[hole] = np.interp(-np.log(p[hole]), lnp, z[known][order], left=np.nan, right=np.nan)
    return z


def read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8", errors="replace")
    except OSError as err:
        raise DataError(f"{path}: cannot read ({err.strerror or err})") from None


def with_wind_track(sounding: Sounding, altitude_m, elapsed_s, positions: str) -> Sounding:
    """``sounding`` with a track reconstructed from its own winds
    (:func:`~pipeline.io.soundings.geodesy.track_from_winds`) from the station at the launch
    time, each level reached at the elapsed time interpolated in altitude from
    (``altitude_m``, ``elapsed_s``) [m, s]; unchanged where the file gives no station
    position, no launch time or fewer than two elapsed times. ``positions`` says how."""
    z, t = np.asarray(altitude_m, dtype=np.float64), np.asarray(elapsed_s, dtype=np.float64)
    ok = np.isfinite(z) & np.isfinite(t)
    launch, lat0, lon0 = sounding.launch_time, sounding.station_lat, sounding.station_lon
    if ok.sum() < 2 or launch is None or lat0 is None or lon0 is None:
        return sounding
    p = sounding.profile
    order = np.argsort(z[ok])
    at = np.maximum.accumulate(np.interp(p.altitude_m, z[ok][order], t[ok][order]))
    lat, lon = track_from_winds(at, p.u, p.v, lat0, lon0)
    time = launch + np.round(at * 1e9).astype("timedelta64[ns]")
    track = Track(time=time, lat=lat, lon=lon, altitude_m=p.altitude_m)
    return replace(sounding, track=track, positions=positions)


def open_netcdf(path: Path, needed, kind: str):
    """``path`` opened with netCDF4 (masked arrays on), after checking that it has the
    variables ``needed`` of a ``kind`` file; DataError otherwise. Use as a context manager."""
    import netCDF4

    try:
        nc = netCDF4.Dataset(path)
    except OSError as err:
        raise DataError(f"{path}: cannot read as netCDF ({err})") from None
    nc.set_auto_mask(True)
    absent = [name for name in needed if name not in nc.variables]
    if absent:
        nc.close()
        raise DataError(
            f"{path}: variables {', '.join(absent)} missing (a {kind} file has {', '.join(needed)})"
        )
    return nc
