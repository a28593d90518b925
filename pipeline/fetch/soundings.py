"""`fetch --what soundings`: the radiosonde ascent nearest the launch hour of every history and
campaign day, from IGRA2 (NCEI's station files, the history) or the University of Wyoming
service (recent days) (DESIGN 4.5).

Every request goes through the shared :class:`pipeline.fetch.download.Downloader` (retries
with back-off on timeouts and 5xx, one-line errors for 4xx and unreachable hosts, the bytes
the progress bar shows). IGRA2 is one plain GET of the station's zip (siphon's IGRAUpperAir
would add nothing but its transport: its parser misreads RELTIME); Wyoming is siphon's
WyomingUpperAir (its request and TEXT:CSV parser) with its GET replaced by the downloader's.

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
Soundings without either (IGRA2 levels without ETIME) are listed as missing.
"""

from __future__ import annotations

import datetime as dt
import fnmatch
import io
import time
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from types import SimpleNamespace
from urllib.parse import quote

import numpy as np
import pandas as pd

from pipeline.atmosphere.standard import geometric_altitude_m
from pipeline.days import all_days, launch_time
from pipeline.errors import ConfigError, DataError, InputError
from pipeline.fetch.download import Downloader, NotFound
from pipeline.io.atomic import remove_temporaries, write_netcdf_atomic
from pipeline.io.conventions import ZERO_CELSIUS_K
from pipeline.io.manifest import read_manifest, update_manifest
from pipeline.io.soundings import Sounding, read_igra2, sounding_dataset, wind_components
from pipeline.io.soundings.core import build, with_wind_track

NOMINAL_ASCENT_M_S = 5.0
"""Ascent rate assumed where a source gives no elapsed times (a radiosonde's usual). [m s-1]"""

LICENCES = {
    "igra2": "IGRA v2, NOAA NCEI (public domain); cite doi:10.7289/V5X63K0Q",
    "wyoming": "University of Wyoming, Department of Atmospheric Science, upper-air archive",
}
NOMINAL = (
    f"reconstructed from the reported winds over a nominal {NOMINAL_ASCENT_M_S:g} m/s ascent "
    "(the source gives no elapsed times)"
)
SYNOPTIC_STEP_H = 6
"""Wyoming ascents are asked for at the synoptic hours 00, 06, 12, 18 UTC. [h]"""
RELEASE_BEFORE_NOMINAL = np.timedelta64(90, "m")
"""A sonde is released up to this long before its nominal (synoptic) hour."""
MISS_RETRY_S = 86_400.0
"""A day found without an ascent is asked again this long after it was asked [s] (late
ascents reach the archives; asking on every run would not bring them sooner)."""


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
            date = value.astype("datetime64[D]")
            out.append(launch_time(date.astype(dt.date), cfg.schedule) if value == date else value)
    return np.unique(np.array(out, dtype="datetime64[ns]"))


def target_path(folder: Path, station: str, launch: np.datetime64) -> Path:
    day = np.datetime_as_string(launch, unit="D").replace("-", "")
    return folder / f"{station}_{day}.nc"


# ----------------------------------------------------------------------------- services


def service_url(cfg, source: str) -> str:
    """The root of ``source`` ("igra2" | "wyoming") from ``[fetch]``."""
    return (cfg.fetch.igra2_url if source == "igra2" else cfg.fetch.wyoming_url).rstrip("/")


def igra2_path(station: str) -> str:
    """The station's period-of-record file under the IGRA2 root (NCEI's layout)."""
    return f"data/data-por/{station}-data.txt.zip"


def igra2_soundings(cfg, station: str, dl: Downloader) -> list[Sounding]:
    """Every ascent of the IGRA2 station file of ``station`` (one zip holding the station's
    whole record, downloaded whole), read by :func:`pipeline.io.soundings.read_igra2`."""
    url = f"{service_url(cfg, 'igra2')}/{igra2_path(station)}"
    try:
        content = dl.get(url)
    except NotFound:
        raise InputError(
            f"[fetch] station {station!r}: no IGRA2 station file {url} (HTTP 404); expected "
            "an IGRA2 id such as ITM00016560 (igra2-station-list.txt)"
        ) from None
    try:
        with zipfile.ZipFile(io.BytesIO(content)) as zf:
            text = zf.read(zf.infolist()[0]).decode("utf-8", errors="replace")
    except (zipfile.BadZipFile, IndexError) as err:
        raise DataError(f"IGRA2 {url}: not a zipped station file ({err})") from None
    return read_igra2(Path(igra2_path(station)), text=text)


def wyoming_endpoint(url: str, dl: Downloader):
    """siphon's WyomingUpperAir on ``url`` (a mirror or a test server), its one GET through
    ``dl``: a 404 ("no data then") raises NotFound, other failures DataError."""
    from siphon.simplewebservice.wyoming import WyomingUpperAir

    class Endpoint(WyomingUpperAir):
        def __init__(self):
            super().__init__()
            self._base = url.rstrip("/") + "/"

        def get(self, path, params=None):
            body = dl.get(quote(path, safe=":/?&=%"))  # siphon leaves the spaces in
            return SimpleNamespace(content=body, text=body.decode("utf-8", errors="replace"))

    return Endpoint


def wyoming_sounding(cfg, station: str, when: np.datetime64, dl: Downloader) -> Sounding | None:
    """The Wyoming ascent of ``station`` at ``when`` through siphon's WyomingUpperAir (its
    TEXT:CSV); None if the service has none then (HTTP 404). Levels with their own positions
    and times (BUFR-era) keep them; otherwise the track is reconstructed from the winds over
    a nominal :data:`NOMINAL_ASCENT_M_S` ascent."""
    url = service_url(cfg, "wyoming")
    try:
        df = wyoming_endpoint(url, dl).request_data(pd.Timestamp(when).to_pydatetime(), station)
    except NotFound:
        return None
    except (ValueError, KeyError) as err:  # pandas on an answer that is not the CSV
        raise DataError(f"Wyoming {url}: not a TEXT:CSV ascent ({err})") from None
    u, v = wind_components(df["direction"].to_numpy(float), df["speed"].to_numpy(float))
    times = df["time"].to_numpy("datetime64[ns]")
    lat, lon = df["latitude"].to_numpy(float), df["longitude"].to_numpy(float)
    columns = {
        "altitude_m": geometric_altitude_m(df["height"].to_numpy(float)),
        "pressure_pa": df["pressure"].to_numpy(float) * 100.0,
        "temperature_k": df["temperature"].to_numpy(float) + ZERO_CELSIUS_K,
        "u": u,
        "v": v,
    }
    moved = bool(np.any(np.diff(lat) != 0) or np.any(np.diff(lon) != 0))
    measured = moved and bool(np.any(np.diff(times)))
    if measured:
        columns |= {"time_s": (times - times[0]) / np.timedelta64(1, "s"), "lat": lat, "lon": lon}
    stamp = pd.Timestamp(when).strftime("%Y-%m-%d %H:%M:%S")
    s = build(
        Path(f"sounding?type=TEXT:CSV&datetime={stamp}&id={station}"),
        "wyoming",
        columns,
        station=station,
        launch_time=times[0],
        station_lat=float(lat[0]),
        station_lon=float(lon[0]),
        time0=times[0],
    )
    if measured:
        return s
    nominal = (columns["altitude_m"] - np.nanmin(columns["altitude_m"])) / NOMINAL_ASCENT_M_S
    return with_wind_track(s, columns["altitude_m"], nominal, NOMINAL)


def _nearest(soundings: list[Sounding], launch: np.datetime64, tolerance: np.timedelta64):
    """The sounding released nearest ``launch``, if within ``tolerance``; else None."""
    timed = [s for s in soundings if s.launch_time is not None]
    gaps = [abs(s.launch_time - launch) for s in timed]
    if not gaps or min(gaps) > tolerance:
        return None
    return timed[int(np.argmin(gaps))]


def synoptic_hours(launch: np.datetime64, tolerance: np.timedelta64) -> list[np.datetime64]:
    """The synoptic hours whose ascents may be released within ``tolerance`` of ``launch``,
    nearest first (the Wyoming requests of one day)."""
    step = np.timedelta64(SYNOPTIC_STEP_H, "h")
    day = launch.astype("datetime64[D]").astype("datetime64[ns]")
    hours = day + step * np.arange(-4, 9)
    hours = hours[np.abs(hours - launch) <= tolerance + RELEASE_BEFORE_NOMINAL]
    return sorted(hours, key=lambda h: abs(h - launch))


def _wyoming_day(cfg, station, launch, tolerance, dl: Downloader):
    """The Wyoming ascent nearest ``launch`` within ``tolerance``: the synoptic hours of the
    window asked nearest first; (sounding or None, number of requests answered "no data")."""
    none = 0
    for when in synoptic_hours(launch, tolerance):
        s = wyoming_sounding(cfg, station, when, dl)
        if s is None:
            none += 1
        elif abs(s.launch_time - launch) <= tolerance:
            return s, none
    return None, none


def sounding_attrs(s: Sounding, source: str, cfg) -> dict:
    """Global attributes of a fetched ascent's file (DESIGN 4.5: source URL, licence, time)."""
    return {
        "title": f"radiosonde ascent of station {s.station}",
        "station": s.station,
        "positions": s.positions,
        "source": source,
        "source_url": f"{service_url(cfg, source)}/{s.path}",
        "licence": LICENCES[source],
        "retrieved": pd.Timestamp.now("UTC").strftime("%Y-%m-%dT%H:%M:%SZ"),
    }


# ----------------------------------------------------------------------------- command


def request_plan(cfg, station: str, todo) -> str:
    """What fetching ``todo`` (launch times) will request, and the bytes where known (the
    services publish no sizes, so only at download)."""
    if cfg.fetch.soundings == "igra2":
        return (
            f"1 request, {service_url(cfg, 'igra2')}/{igra2_path(station)}: NCEI "
            "serves one zip per station holding its whole record, downloaded whole (its size "
            "is known when the download starts)"
        )
    tolerance = np.timedelta64(int(round(cfg.fetch.sounding_tolerance_h * 3600)), "s")
    n = sum(len(synoptic_hours(t, tolerance)) for t in todo)
    return (
        f"at most {n} requests to {service_url(cfg, 'wyoming')} (the synoptic hours within the "
        "tolerance, nearest first, until one has the ascent; one TEXT:CSV ascent each, size "
        "known when it arrives)"
    )


def recent_misses(cfg, source: str, station: str, now_s: float) -> dict[str, dict]:
    """The days the manifest remembers without an ascent of this source and station, asked
    less than MISS_RETRY_S before ``now_s``: {day: {"why", "asked_utc"}}."""
    record = read_manifest(cfg.out_dir)["stages"].get("fetch", {}).get("soundings", {})
    if (record.get("source"), record.get("station")) != (source, station):
        return {}
    out = {}
    for day, miss in record.get("missing", {}).items():
        if not isinstance(miss, dict) or "asked_utc" not in miss:
            continue
        asked_s = dt.datetime.fromisoformat(miss["asked_utc"]).timestamp()
        if now_s - asked_s < MISS_RETRY_S:
            out[day] = miss
    return out


def run(
    cfg,
    rep,
    *,
    days=None,
    dry_run: bool = False,
    jobs: int = 4,
    downloader: Downloader | None = None,
) -> list[Path]:
    """Fetch the soundings of ``days`` (None = every history and campaign day) into the
    folder of ``[data] soundings`` through ``downloader`` (default: a new one); the written
    paths. ``dry_run`` prints the plan only (stdout). Records ``soundings`` in the
    ``fetch`` entry of manifest.json."""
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
    if source == "wyoming":
        try:
            import siphon  # noqa: F401
        except ImportError:
            raise DataError(
                "fetch soundings from wyoming needs siphon: install the `soundings` extra "
                "(pip install 'balloon-pipeline[soundings]')"
            ) from None
    folder, _ = sounding_folder(cfg)
    launches = launch_times(cfg, days)
    tolerance = np.timedelta64(int(round(cfg.fetch.sounding_tolerance_h * 3600)), "s")
    now = dt.datetime.now(dt.UTC).replace(microsecond=0)
    recent = recent_misses(cfg, source, station, now.timestamp())
    absent = [t for t in launches if not target_path(folder, station, t).is_file()]
    todo = [t for t in absent if np.datetime_as_string(t, unit="D") not in recent]
    present = len(launches) - len(absent)
    waiting = len(absent) - len(todo)
    (rep.result if dry_run else rep.info)(
        f"fetch soundings ({source}, station {station}): {len(launches)} days, {present} "
        f"present, {len(todo)} to fetch: {request_plan(cfg, station, todo) if todo else 'nothing'}"
        f"; tolerance {cfg.fetch.sounding_tolerance_h:g} h; into {folder}"
        + (
            f"; {waiting} days found without an ascent less than "
            f"{MISS_RETRY_S / 3600:g} h ago, asked again after that"
            if waiting
            else ""
        )
    )
    if dry_run or not todo:
        return []
    remove_temporaries([target_path(folder, station, t) for t in todo], rep)
    dl = downloader or Downloader()
    found: dict[np.datetime64, Sounding] = {}
    if source == "igra2":
        ascents = igra2_soundings(cfg, station, dl)
        for launch in todo:
            s = _nearest(ascents, launch, tolerance)
            if s is not None:
                found[launch] = s
    else:
        with ThreadPoolExecutor(max_workers=max(1, int(jobs))) as pool:
            answers = list(pool.map(lambda t: _wyoming_day(cfg, station, t, tolerance, dl), todo))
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
        s = found[launch]
        if s.track is None:
            missing[day] = f"the {s.format} ascent of {np.datetime_as_string(s.launch_time, 'm')} "
            missing[day] += "has no elapsed times to place its levels"
            continue
        ds = sounding_dataset(s, sounding_attrs(s, source, cfg))
        path = write_netcdf_atomic(ds, target_path(folder, station, launch))
        rep.wrote(path)
        written.append(path)
    if missing:
        rep.warn(
            f"fetch soundings: {len(missing)} of {len(todo)} days without an ascent: "
            + ", ".join(f"{d} ({r})" for d, r in list(missing.items())[:10])
            + (" ..." if len(missing) > 10 else "")
        )
    asked = now.isoformat()
    record = {
        "source": source,
        "station": station,
        "url": service_url(cfg, source),
        "days": len(launches),
        "fetched": len(written),
        "missing": recent | {d: {"why": why, "asked_utc": asked} for d, why in missing.items()},
        "timing_s": round(time.monotonic() - t_start, 3),
    }
    update_manifest(cfg, "fetch", extra={"soundings": record})
    return written
