"""Radiosonde soundings, the third kind of fetched data (DESIGN 4.5): what the two sounding
sources, :mod:`.igra2` (NCEI's station files, the history) and :mod:`.wyoming` (the
University of Wyoming service, recent days), share. Each source is a ``plan``/``fetch``
pair like the gridded ones, downloaded by :func:`pipeline.fetch.session.download`.

Keys: ``[fetch] soundings`` ("igra2" | "wyoming" | "none"), ``station`` (an IGRA2 id such as
"ITM00016560" for IGRA2; a WMO number or ICAO id for Wyoming), ``sounding_tolerance_h`` (the
ascent must be released within this of the launch hour), ``igra2_url`` / ``wyoming_url`` (the
services' roots: a mirror, or a test server). Each day's ascent is written to the folder of
``[data] soundings`` as a CF trajectory netCDF (:mod:`pipeline.io.soundings.cf`), which
`verify-sounding` reads: ``<station>_<YYYYmmdd>.nc``. A day already present is not fetched
again; days without an ascent within the tolerance are listed, remembered in the ``fetch``
entry of manifest.json with the time they were asked, and asked again only MISS_RETRY_S
later.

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
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.errors import ConfigError
from pipeline.fetch.needs import Needs, Request
from pipeline.io.atomic import write_netcdf_atomic
from pipeline.io.soundings import Sounding, sounding_dataset

KIND = "soundings"
MISS_RETRY_S = 86_400.0
"""A day found without an ascent is asked again this long after it was asked [s] (late
ascents reach the archives; asking on every run would not bring them sooner)."""


# ----------------------------------------------------------------------------- plan


def sounding_folder(pattern: Path | None) -> Path:
    """The folder fetched soundings go to, from ``[data] soundings`` resolved (``pattern``,
    None when the key is empty); ConfigError unless fetch's file names match it."""
    if pattern is None:
        raise ConfigError(
            "[data] soundings: empty; expected a glob such as "
            '"soundings/*.nc" (where fetch writes the soundings and verify-sounding reads them)'
        )
    if any(c in str(pattern.parent) for c in "*?["):
        raise ConfigError(
            f"[data] soundings: {str(pattern)!r}: wildcards only in the file name "
            "part, e.g. 'soundings/*.nc'"
        )
    if not fnmatch.fnmatch("XXXXX_20000101.nc", pattern.name):
        raise ConfigError(
            f"[data] soundings: {str(pattern)!r} would not match the files fetch "
            "writes (<station>_<YYYYmmdd>.nc); use e.g. 'soundings/*.nc'"
        )
    return pattern.parent


def station_of(settings) -> str:
    """``[fetch] station``; ConfigError when empty."""
    station = settings.station.strip()
    if not station:
        raise ConfigError(
            "[fetch] station: empty; expected the radiosonde station "
            "(an IGRA2 id such as ITM00016560, or a WMO number for wyoming)"
        )
    return station


def tolerance_s(settings) -> float:
    """``[fetch] sounding_tolerance_h`` [s]."""
    return float(round(settings.sounding_tolerance_h * 3600))


def launch_of(t_s: float) -> np.datetime64:
    """A launch time [s since 1970] as datetime64[ns]."""
    return np.datetime64(int(round(t_s)), "s").astype("datetime64[ns]")


def launches(needs: Needs) -> list[np.datetime64]:
    """The launch times of the needs [ns]."""
    return [launch_of(t) for t in needs.launch_s]


def target_path(folder: Path, station: str, launch: np.datetime64) -> Path:
    day = np.datetime_as_string(launch, unit="D").replace("-", "")
    return folder / f"{station}_{day}.nc"


def day_of(t_s: float) -> str:
    """YYYY-mm-dd of a launch time [s since 1970]."""
    return str(launch_of(t_s).astype("datetime64[D]"))


def recent_misses(recorded: dict, source: str, station: str, now_s: float) -> dict[str, dict]:
    """The days the manifest's ``fetch`` entry (``recorded``) remembers without an ascent of
    this source and station, asked less than MISS_RETRY_S before ``now_s``:
    {day: {"why", "asked_utc"}}."""
    record = recorded.get("soundings", {})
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


def still_needed(request: Request, recorded: dict, now_s: float) -> Request | None:
    """The request for its days whose file is absent and that were not found without an
    ascent less than MISS_RETRY_S ago; None when there are none."""
    recent = recent_misses(recorded, request.source, request.station, now_s)
    keep = [
        i
        for i, (path, t_s) in enumerate(zip(request.files, request.times_s, strict=True))
        if not path.is_file() and day_of(t_s) not in recent
    ]
    return request.only(keep) if keep else None


def plan_line(module, planned: list[Request], todo: list[Request], settings) -> str:
    """The --dry-run line of a sounding source: days, present, to fetch (and what that asks
    of the service, ``module.asks``), days waiting after a recent miss."""
    files = [p for r in planned for p in r.files]
    present = sum(p.is_file() for p in files)
    fetching = sum(len(r.files) for r in todo)
    waiting = len(files) - present - fetching
    folder = files[0].parent if files else "-"
    station = planned[0].station if planned else settings.station
    return (
        f"  {module.NAME}: soundings of station {station}: {len(files)} days, {present} "
        f"present, {fetching} to fetch: {module.asks(todo) if todo else 'nothing'}"
        f"; tolerance {settings.sounding_tolerance_h:g} h; into {folder}"
        + (
            f"; {waiting} days found without an ascent less than "
            f"{MISS_RETRY_S / 3600:g} h ago, asked again after that"
            if waiting
            else ""
        )
    )


# ----------------------------------------------------------------------------- fetch


def nearest(soundings: list[Sounding], launch: np.datetime64, tolerance: np.timedelta64):
    """The sounding released nearest ``launch``, if within ``tolerance``; else None."""
    timed = [(s.launch_time, s) for s in soundings if s.launch_time is not None]
    gaps = [abs(launch_time - launch) for launch_time, _ in timed]
    if not gaps or min(gaps) > tolerance:
        return None
    return timed[int(np.argmin(gaps))][1]


def no_ascent(request: Request) -> str:
    """Why a day has no file: no ascent released within the tolerance of its launch."""
    return f"no ascent within {request.tolerance_s / 3600:g} h of the launch"


def write_ascents(
    request: Request, found: list[Sounding | None], source_url, licence: str
) -> dict[Path, str]:
    """Write the ascent found for each file of ``request`` (``found`` in its order, None:
    none within the tolerance) atomically, with ``source_url(sounding)`` and ``licence`` in
    its attributes; the files not written and why."""
    from pipeline.fetch.grib import NETCDF_LOCK

    missing = {}
    for path, t_s, s in zip(request.files, request.times_s, found, strict=True):
        if s is None:
            missing[path] = no_ascent(request)
            continue
        if s.track is None:
            released = launch_of(t_s) if s.launch_time is None else s.launch_time
            missing[path] = (
                f"the {s.format} ascent of {np.datetime_as_string(released, 'm')} has no "
                "elapsed times to place its levels"
            )
            continue
        ds = sounding_dataset(s, sounding_attrs(s, request.source, source_url(s), licence))
        path.parent.mkdir(parents=True, exist_ok=True)
        with NETCDF_LOCK:
            write_netcdf_atomic(ds, path)
    return missing


def sounding_attrs(s: Sounding, source: str, source_url: str, licence: str) -> dict:
    """Global attributes of a fetched ascent's file (DESIGN 4.5: source URL, licence, time)."""
    return {
        "title": f"radiosonde ascent of station {s.station}",
        "station": s.station,
        "positions": s.positions,
        "source": source,
        "source_url": source_url,
        "licence": licence,
        "retrieved": pd.Timestamp.now("UTC").strftime("%Y-%m-%dT%H:%M:%SZ"),
    }


# ----------------------------------------------------------------------------- record


def record(
    rep,
    source: str,
    url: str,
    planned: list[Request],
    fetched: list[Request],
    gaps: dict[str, str],
    recorded: dict,
    now: dt.datetime,
    timing_s: float,
) -> dict:
    """After a download of ``fetched`` (of ``planned``): warn of the days without an ascent
    and return the ``soundings`` record of the manifest's ``fetch`` entry, the misses with
    the time they were asked (those still waiting kept)."""
    station = planned[0].station
    asked = [(path, t_s) for r in fetched for path, t_s in zip(r.files, r.times_s, strict=True)]
    missing = {day_of(t_s): gaps[str(path)] for path, t_s in asked if str(path) in gaps}
    if missing:
        rep.warn(
            f"fetch soundings: {len(missing)} of {len(asked)} days without an ascent: "
            + ", ".join(f"{d} ({r})" for d, r in list(missing.items())[:10])
            + (" ..." if len(missing) > 10 else "")
        )
    recent = recent_misses(recorded, source, station, now.timestamp())
    stamp = now.replace(microsecond=0).isoformat()
    return {
        "source": source,
        "station": station,
        "url": url,
        "days": sum(len(r.files) for r in planned),
        "fetched": len(asked) - len(missing),
        "missing": recent | {d: {"why": why, "asked_utc": stamp} for d, why in missing.items()},
        "timing_s": round(timing_s, 3),
    }
