"""`fetch --what soundings`: the radiosonde ascent nearest the launch hour of every history and
campaign day, from IGRA2 (NCEI's station files, the history) or the University of Wyoming
service (recent days), through siphon (DESIGN 4.5).

Keys: ``[fetch] soundings`` ("igra2" | "wyoming" | "none"), ``station`` (an IGRA2 id such as
"ITM00016560" for IGRA2; a WMO number or ICAO id for Wyoming), ``sounding_tolerance_h`` (the
ascent must be released within this of the launch hour), ``igra2_url`` / ``wyoming_url`` (the
services' roots: a mirror, or a test server). Each day's ascent is written to the folder of
``[data] soundings`` as a CF trajectory netCDF (:mod:`pipeline.io.soundings.cf`), which
`verify-sounding` reads: ``<station>_<YYYYmmdd>.nc``. A day already present is not fetched again;
days without an ascent within the tolerance are listed.

Positions: Wyoming's CSV gives each level's position and time where the sonde measured them
(BUFR-era ascents): written as measured. IGRA2 gives none (and older Wyoming ascents only the
station's): the track is reconstructed from the reported winds
(:func:`pipeline.io.soundings.track_from_winds`) over the elapsed time of each level (IGRA2
ETIME), or over a nominal 5 m/s ascent where the source has no times; the file says which.
"""

from __future__ import annotations

import datetime as dt
import fnmatch
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.atmosphere.standard import geometric_altitude_m
from pipeline.days import all_days, launch_time
from pipeline.errors import ConfigError, DataError, InputError
from pipeline.io.atomic import write_netcdf_atomic
from pipeline.io.conventions import ZERO_CELSIUS_K
from pipeline.io.manifest import update_manifest
from pipeline.io.soundings import track_from_winds, trajectory_dataset, wind_components

NOMINAL_ASCENT_M_S = 5.0
"""Ascent rate assumed where a source gives no elapsed times (a radiosonde's usual). [m s-1]"""

LICENCES = {
    "igra2": "IGRA v2, NOAA NCEI (public domain); cite doi:10.7289/V5X63K0Q",
    "wyoming": "University of Wyoming, Department of Atmospheric Science, upper-air archive",
}
SYNOPTIC_STEP_H = 6
"""Wyoming ascents are asked for at the synoptic hours 00, 06, 12, 18 UTC. [h]"""
RELEASE_BEFORE_NOMINAL = np.timedelta64(90, "m")
"""A sonde is released up to this long before its nominal (synoptic) hour."""


# ----------------------------------------------------------------------------- plan


def sounding_folder(cfg) -> tuple[Path, str]:
    """The folder fetched soundings go to and the file pattern, from ``[data] soundings``."""
    pattern = cfg.data.soundings
    if not pattern:
        raise ConfigError(
            f"{cfg.path}: [data] soundings: empty; expected a glob such as "
            '"soundings/*.nc" (where fetch writes the soundings and verify-sounding reads them)'
        )
    path = cfg.resolve(pattern)
    folder = path.parent
    if any(c in str(folder) for c in "*?["):
        raise ConfigError(
            f"{cfg.path}: [data] soundings: {pattern!r}: wildcards only in the file name "
            "part, e.g. 'soundings/*.nc'"
        )
    if not fnmatch.fnmatch("XXXXX_20000101.nc", path.name):
        raise ConfigError(
            f"{cfg.path}: [data] soundings: {pattern!r} would not match the files fetch "
            "writes (<station>_<YYYYmmdd>.nc); use e.g. 'soundings/*.nc'"
        )
    return folder, path.name


def launch_times(cfg, days) -> np.ndarray:
    """Launch datetimes [ns] of ``days`` (dates or datetimes; None = every history and
    campaign day)."""
    if days is None:
        return all_days(cfg)
    out = []
    for day in days:
        if isinstance(day, dt.datetime):
            out.append(np.datetime64(day, "ns"))
        elif isinstance(day, dt.date):
            out.append(launch_time(day, cfg.schedule))
        else:
            value = np.datetime64(day, "ns")
            if value == value.astype("datetime64[D]"):
                value = launch_time(value.astype(dt.date), cfg.schedule)
            out.append(value)
    return np.unique(np.array(out, dtype="datetime64[ns]"))


def target_path(folder: Path, station: str, launch: np.datetime64) -> Path:
    day = np.datetime_as_string(launch, unit="D").replace("-", "")
    return folder / f"{station}_{day}.nc"


# ----------------------------------------------------------------------------- siphon


def _pointed(cls, url: str):
    """siphon's endpoint class ``cls`` with its base URL replaced by ``url`` (a mirror or a
    test server); siphon builds its request paths on that base."""
    from siphon.http_util import HTTPEndPoint

    class Pointed(cls):
        def __init__(self):
            cls.__init__(self)
            HTTPEndPoint.__init__(self, url.rstrip("/") + "/")

    return Pointed


def _http_status(err: BaseException) -> int | None:
    """The HTTP status behind a siphon error (it wraps requests' HTTPError), if any."""
    cause = err.__cause__ or err
    response = getattr(cause, "response", None)
    if response is not None:
        return response.status_code
    text = str(cause)
    for code in (404, 400, 403, 410, 500, 502, 503):
        if f"({code}" in text:
            return code
    return None


def _release(nominal: pd.Timestamp, release_s: float) -> np.datetime64:
    """IGRA2 release time from the nominal hour and RELTIME (seconds of day; NaN = absent)."""
    nominal = np.datetime64(nominal, "ns")
    if not np.isfinite(release_s):
        return nominal
    rel = nominal.astype("datetime64[D]").astype("datetime64[ns]") + np.timedelta64(
        int(release_s), "s"
    )
    return rel - np.timedelta64(1, "D") if rel - nominal > np.timedelta64(12, "h") else rel


def igra2_ascents(cfg, station: str, first: np.datetime64, last: np.datetime64) -> list[dict]:
    """The IGRA2 ascents of ``station`` released in [first, last], through siphon's
    IGRAUpperAir (one download of the station's period-of-record file)."""
    from siphon.simplewebservice.igra2 import IGRAUpperAir

    url = cfg.fetch.igra2_url
    endpoint = _pointed(IGRAUpperAir, url)
    begin, end = (pd.Timestamp(t).to_pydatetime() for t in (first, last))
    try:
        body, header = endpoint.request_data([begin, end], station)
    except ValueError as err:
        if "No dates match" in str(err):
            return []
        status = _http_status(err)
        if status in (404, 400, 410):
            raise InputError(
                f"[fetch] station {station!r}: no IGRA2 station file "
                f"{url.rstrip('/')}/data/data-por/{station}-data.txt.zip (HTTP {status}); "
                "expected an IGRA2 id such as ITM00016560 (igra2-station-list.txt)"
            ) from None
        raise DataError(f"IGRA2 {url}: {err} ({type(err.__cause__).__name__})") from None
    except OSError as err:  # connection refused, DNS, timeouts (requests' errors)
        raise DataError(f"IGRA2 {url}: cannot reach the service ({err})") from None
    ascents = []
    for _, head in header.iterrows():
        levels = body[body["date"] == head["date"]]
        height = levels["height"].to_numpy(float)
        height[height <= -8888] = np.nan
        u, v = wind_components(levels["direction"].to_numpy(float), levels["speed"].to_numpy(float))
        ascents.append(
            {
                "release": _release(head["date"], float(head["release_time"])),
                "lat": float(head["latitude"]),
                "lon": float(head["longitude"]),
                "altitude_m": geometric_altitude_m(height),
                "pressure_pa": levels["pressure"].to_numpy(float) * 100.0,
                "temperature_k": levels["temperature"].to_numpy(float) + ZERO_CELSIUS_K,
                "u": u,
                "v": v,
                "elapsed_s": levels["etime"].to_numpy(float),
                "source_url": f"{url.rstrip('/')}/data/data-por/{station}-data.txt.zip",
            }
        )
    return ascents


def wyoming_ascent(cfg, station: str, when: np.datetime64) -> dict | None:
    """The Wyoming ascent of ``station`` at ``when`` through siphon's WyomingUpperAir (its
    TEXT:CSV); None if the service has none then (HTTP 404)."""
    from siphon.simplewebservice.wyoming import WyomingUpperAir

    url = cfg.fetch.wyoming_url
    endpoint = _pointed(WyomingUpperAir, url)
    try:
        df = endpoint.request_data(pd.Timestamp(when).to_pydatetime(), station)
    except ValueError as err:
        if _http_status(err) == 404:
            return None
        raise DataError(f"Wyoming {url}: {err.__cause__ or err}") from None
    except OSError as err:
        raise DataError(f"Wyoming {url}: cannot reach the service ({err})") from None
    u, v = wind_components(df["direction"].to_numpy(float), df["speed"].to_numpy(float))
    times = df["time"].to_numpy("datetime64[ns]")
    lat, lon = df["latitude"].to_numpy(float), df["longitude"].to_numpy(float)
    measured = np.nanmax(np.abs(np.diff(lat)), initial=0.0) > 0 and np.any(np.diff(times))
    stamp = pd.Timestamp(when).strftime("%Y-%m-%d %H:%M:%S")
    return {
        "release": times[0],
        "lat": float(lat[0]),
        "lon": float(lon[0]),
        "altitude_m": geometric_altitude_m(df["height"].to_numpy(float)),
        "pressure_pa": df["pressure"].to_numpy(float) * 100.0,
        "temperature_k": df["temperature"].to_numpy(float) + ZERO_CELSIUS_K,
        "u": u,
        "v": v,
        "elapsed_s": (times - times[0]) / np.timedelta64(1, "s") if measured else None,
        "track_lat": lat if measured else None,
        "track_lon": lon if measured else None,
        "source_url": f"{url.rstrip('/')}/sounding?type=TEXT:CSV&datetime={stamp}&id={station}",
    }


# ----------------------------------------------------------------------------- writing


def ascent_dataset(ascent: dict, station: str, source: str):
    """The CF trajectory dataset of one fetched ascent (levels with a height and a wind,
    bottom to top); its positions measured or reconstructed from the winds."""
    z = ascent["altitude_m"]
    keep = np.isfinite(z) & np.isfinite(ascent["u"]) & np.isfinite(ascent["v"])
    order = np.flatnonzero(keep)[np.argsort(z[keep], kind="stable")]
    col = {k: np.asarray(ascent[k], dtype=float)[order] for k in ("altitude_m", "pressure_pa")}
    col |= {k: np.asarray(ascent[k], dtype=float)[order] for k in ("temperature_k", "u", "v")}
    if len(order) < 2:
        raise DataError(f"{station} ascent {ascent['release']}: fewer than 2 levels with winds")
    elapsed = None if ascent.get("elapsed_s") is None else np.asarray(ascent["elapsed_s"])[order]
    if ascent.get("track_lat") is not None:
        lat, lon = (np.asarray(ascent[k])[order] for k in ("track_lat", "track_lon"))
        positions = "measured"
    else:
        known = None if elapsed is None else np.isfinite(elapsed)
        if known is not None and known.sum() >= 2:
            elapsed = np.interp(col["altitude_m"], col["altitude_m"][known], elapsed[known])
            positions = "reconstructed from the reported winds over the elapsed times"
        else:
            elapsed = (col["altitude_m"] - col["altitude_m"][0]) / NOMINAL_ASCENT_M_S
            positions = (
                f"reconstructed from the reported winds over a nominal "
                f"{NOMINAL_ASCENT_M_S:g} m/s ascent (the source gives no elapsed times)"
            )
        lat, lon = track_from_winds(elapsed, col["u"], col["v"], ascent["lat"], ascent["lon"])
    if elapsed is None:
        elapsed = (col["altitude_m"] - col["altitude_m"][0]) / NOMINAL_ASCENT_M_S
    time_ns = ascent["release"] + (np.asarray(elapsed) * 1e9).astype("timedelta64[ns]")
    attrs = {
        "title": f"radiosonde ascent of station {station}",
        "station": station,
        "positions": positions,
        "source": source,
        "source_url": ascent["source_url"],
        "licence": LICENCES[source],
        "retrieved": pd.Timestamp.now("UTC").strftime("%Y-%m-%dT%H:%M:%SZ"),
    }
    return trajectory_dataset({"time": time_ns, "lat": lat, "lon": lon} | col, attrs)


def _nearest(ascents: list[dict], launch: np.datetime64, tolerance: np.timedelta64):
    gaps = [abs(a["release"] - launch) for a in ascents]
    if not gaps or min(gaps) > tolerance:
        return None
    return ascents[int(np.argmin(gaps))]


def _wyoming_day(cfg, station: str, launch: np.datetime64, tolerance: np.timedelta64):
    """The Wyoming ascent nearest ``launch`` within ``tolerance``: the synoptic hours in the
    window, nearest first; (ascent or None, number of requests answered "no data")."""
    step = np.timedelta64(SYNOPTIC_STEP_H, "h")
    day = launch.astype("datetime64[D]").astype("datetime64[ns]")
    hours = day + step * np.arange(-4, 9)
    hours = hours[np.abs(hours - launch) <= tolerance + RELEASE_BEFORE_NOMINAL]
    none = 0
    for when in sorted(hours, key=lambda h: abs(h - launch)):
        ascent = wyoming_ascent(cfg, station, when)
        if ascent is None:
            none += 1
            continue
        if abs(ascent["release"] - launch) <= tolerance:
            return ascent, none
    return None, none


# ----------------------------------------------------------------------------- command


def run(cfg, rep, *, days=None, dry_run: bool = False, jobs: int = 4) -> list[Path]:
    """Fetch the soundings of ``days`` (None = every history and campaign day) into the
    folder of ``[data] soundings``; the written paths. ``dry_run`` prints the plan only."""
    t_start = time.monotonic()
    source, station = cfg.fetch.soundings, cfg.fetch.station.strip()
    if source == "none":
        rep.info("fetch: [fetch] soundings = none: no soundings fetched")
        return []
    if not station:
        raise ConfigError(
            f"{cfg.path}: [fetch] station: empty; expected the radiosonde station "
            "(an IGRA2 id such as ITM00016560, or a WMO number for wyoming)"
        )
    folder, _ = sounding_folder(cfg)
    launches = launch_times(cfg, days)
    tolerance = np.timedelta64(int(round(cfg.fetch.sounding_tolerance_h * 3600)), "s")
    todo = [t for t in launches if not target_path(folder, station, t).is_file()]
    present = len(launches) - len(todo)
    plan = (
        f"1 station file ({cfg.fetch.igra2_url})"
        if source == "igra2"
        else f"one request per synoptic hour in the window ({cfg.fetch.wyoming_url})"
    )
    rep.info(
        f"fetch soundings ({source}, station {station}): {len(launches)} days, {present} "
        f"present, {len(todo)} to fetch: {plan if todo else 'nothing'}; tolerance "
        f"{cfg.fetch.sounding_tolerance_h:g} h; into {folder}"
    )
    if dry_run or not todo:
        return []
    found: dict[np.datetime64, dict] = {}
    if source == "igra2":
        ascents = igra2_ascents(cfg, station, todo[0] - tolerance, todo[-1] + tolerance)
        for launch in todo:
            ascent = _nearest(ascents, launch, tolerance)
            if ascent is not None:
                found[launch] = ascent
    else:
        with ThreadPoolExecutor(max_workers=max(1, int(jobs))) as pool:
            answers = list(pool.map(lambda t: _wyoming_day(cfg, station, t, tolerance), todo))
        if all(a is None for a, _ in answers) and all(n > 0 for _, n in answers):
            raise InputError(
                f"[fetch] station {station!r}: the Wyoming service {cfg.fetch.wyoming_url} has "
                f"no ascent of it on any of the {len(todo)} days (unknown station? expected a "
                "WMO number such as 16560 or an ICAO id)"
            )
        found = {t: a for t, (a, _) in zip(todo, answers, strict=True) if a is not None}
    written, missing = [], {}
    folder.mkdir(parents=True, exist_ok=True)
    for launch in todo:
        day = np.datetime_as_string(launch, unit="D")
        if launch not in found:
            missing[day] = f"no ascent within {cfg.fetch.sounding_tolerance_h:g} h of the launch"
            continue
        try:
            ds = ascent_dataset(found[launch], station, source)
        except DataError as err:
            missing[day] = str(err)
            continue
        path = write_netcdf_atomic(ds, target_path(folder, station, launch))
        rep.wrote(path)
        written.append(path)
    if missing:
        rep.warn(
            f"fetch soundings: {len(missing)} of {len(todo)} days without an ascent: "
            + ", ".join(f"{d} ({r})" for d, r in list(missing.items())[:10])
            + (" ..." if len(missing) > 10 else "")
        )
    update_manifest(
        cfg,
        "fetch-soundings",
        timing_s=time.monotonic() - t_start,
        skipped=missing,
        extra={"source": source, "station": station, "written": [str(p) for p in written]},
    )
    return written
