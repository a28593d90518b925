"""The University of Wyoming upper-air service (DESIGN 4.5): recent ascents of a station.

One Request per launch day: the synoptic hours (00, 06, 12, 18 UTC) whose ascents may be
released within the tolerance of the launch, asked nearest first until one has the ascent,
each answer one TEXT:CSV ascent. siphon's WyomingUpperAir makes the request and parses the
CSV, its GET replaced by the shared downloader's. A day whose every hour is answered 404 is
a gap; a station with no ascent on any day is an unknown station (one line).
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from urllib.parse import quote

import numpy as np
import pandas as pd

from pipeline.errors import DataError, InputError
from pipeline.fetch import soundings
from pipeline.fetch.download import Downloader, NotFound
from pipeline.fetch.needs import Needs, Request
from pipeline.io.conventions import ZERO_CELSIUS_K
from pipeline.io.soundings import Sounding
from pipeline.io.soundings.wyoming import sounding_from_levels

NAME = "wyoming"
KIND = soundings.KIND
UNIT = "requests"
NEEDS_KEY = False
URL_KEY = "wyoming_url"
"""The ``[fetch]`` key of the service's root."""
GAPS = True
LICENCE = "University of Wyoming, Department of Atmospheric Science, upper-air archive"
LATENCY_S = 3 * 3600.0
"""An ascent is served a few hours after its synoptic hour (an estimate: the sonde flies
about two hours) [s]."""
CSV_BYTES = 150_000
"""Typical size of one TEXT:CSV ascent [bytes], for --dry-run (an estimate: a BUFR-era
ascent has a few thousand levels of about 80 characters; older ones far fewer)."""
SYNOPTIC_STEP_H = 6
"""Ascents are asked for at the synoptic hours 00, 06, 12, 18 UTC. [h]"""
RELEASE_BEFORE_NOMINAL = np.timedelta64(90, "m")
"""A sonde is released up to this long before its nominal (synoptic) hour."""


def synoptic_hours(launch: np.datetime64, tolerance: np.timedelta64) -> list[np.datetime64]:
    """The synoptic hours whose ascents may be released within ``tolerance`` of ``launch``,
    nearest first (the requests of one day)."""
    step = np.timedelta64(SYNOPTIC_STEP_H, "h")
    day = launch.astype("datetime64[D]").astype("datetime64[ns]")
    hours = day + step * np.arange(-4, 9)
    hours = hours[np.abs(hours - launch) <= tolerance + RELEASE_BEFORE_NOMINAL]
    return sorted(hours, key=lambda h: abs(h - launch))


def sounding_url(root: str, when: np.datetime64, station: str) -> str:
    """The TEXT:CSV ascent of ``station`` at ``when`` (siphon's query)."""
    stamp = pd.Timestamp(when).strftime("%Y-%m-%d %H:%M:%S")
    return quote(f"{root}/sounding?type=TEXT:CSV&datetime={stamp}&id={station}", safe=":/?&=%")


def root_of(requests: list[Request]) -> str:
    """The service root the requests' URLs are under."""
    url = next((u for r in requests for u in r.urls), "the service/sounding?")
    return url.rsplit("/sounding?", 1)[0]


def plan(needs: Needs, settings) -> list[Request]:
    """One Request per launch day: the synoptic hours within the tolerance, nearest first."""
    station = soundings.station_of(settings)
    try:
        import siphon  # noqa: F401
    except ImportError:
        raise DataError(
            "fetch soundings from wyoming needs siphon: install the `soundings` extra "
            "(pip install 'balloon-pipeline[soundings]')"
        ) from None
    folder = soundings.sounding_folder(needs.soundings_pattern)
    root = settings.wyoming_url.rstrip("/")
    tolerance = np.timedelta64(int(soundings.tolerance_s(settings)), "s")
    out = []
    for t_s, launch in zip(needs.launch_s, soundings.launches(needs), strict=True):
        hours = synoptic_hours(launch, tolerance)
        out.append(
            Request(
                source=NAME,
                kind=KIND,
                dest=soundings.target_path(folder, station, launch),
                times_s=(float(t_s),),
                steps_s=(),
                levels_hpa=(),
                variables=(),
                region=needs.region,
                urls=tuple(sounding_url(root, h, station) for h in hours),
                messages=len(hours),
                estimated_bytes=CSV_BYTES,
                station=station,
                tolerance_s=soundings.tolerance_s(settings),
            )
        )
    return out


def asks(todo: list[Request]) -> str:
    """What fetching ``todo`` asks of the service (the --dry-run text)."""
    return (
        f"at most {sum(r.messages for r in todo)} requests to {root_of(todo)} (the synoptic "
        "hours within the tolerance, nearest first, until one has the ascent; one TEXT:CSV "
        f"ascent each, about {CSV_BYTES / 1e3:.0f} kB, an estimate: the size is known when it "
        "arrives)"
    )


def endpoint(root: str, dl: Downloader):
    """siphon's WyomingUpperAir on ``root`` (a mirror or a test server), its one GET through
    ``dl``: a 404 ("no data then") raises NotFound, other failures DataError."""
    from siphon.simplewebservice.wyoming import WyomingUpperAir

    class Endpoint(WyomingUpperAir):
        def __init__(self):
            super().__init__()
            self._base = root.rstrip("/") + "/"

        def get(self, path, params=None):
            body = dl.get(quote(path, safe=":/?&=%"))  # siphon leaves the spaces in
            return SimpleNamespace(content=body, text=body.decode("utf-8", errors="replace"))

    return Endpoint


def ascent(root: str, station: str, when: np.datetime64, dl: Downloader) -> Sounding:
    """The ascent of ``station`` at ``when`` through siphon's WyomingUpperAir (its TEXT:CSV);
    NotFound if the service has none then (HTTP 404). Levels with their own positions and
    times (BUFR-era) keep them; otherwise the track is reconstructed from the winds over a
    nominal ascent (:func:`pipeline.io.soundings.wyoming.sounding_from_levels`)."""
    try:
        df = endpoint(root, dl).request_data(pd.Timestamp(when).to_pydatetime(), station)
    except (ValueError, KeyError) as err:  # pandas on an answer that is not the CSV
        raise DataError(f"Wyoming {root}: not a TEXT:CSV ascent ({err})") from None
    levels = {
        "time": df["time"].to_numpy("datetime64[ns]"),
        "latitude": df["latitude"].to_numpy(float),
        "longitude": df["longitude"].to_numpy(float),
        "pressure": df["pressure"].to_numpy(float) * 100.0,
        "height": df["height"].to_numpy(float),
        "temperature": df["temperature"].to_numpy(float) + ZERO_CELSIUS_K,
        "direction": df["direction"].to_numpy(float),
        "speed": df["speed"].to_numpy(float),
    }
    stamp = pd.Timestamp(when).strftime("%Y-%m-%d %H:%M:%S")
    path = Path(f"sounding?type=TEXT:CSV&datetime={stamp}&id={station}")
    return sounding_from_levels(path, station, levels, fmt="wyoming")


def fetch(request: Request, dl: Downloader) -> dict[Path, str]:
    """The ascent nearest the day's launch within the tolerance, the synoptic hours asked
    nearest first, written to ``request.dest``; NotFound if every hour was answered 404."""
    root = root_of([request])
    launch = soundings.launch_of(request.times_s[0])
    tolerance = np.timedelta64(int(request.tolerance_s), "s")
    found, answered = None, not request.urls  # no synoptic hour near enough: nothing to ask
    for when in synoptic_hours(launch, tolerance):
        try:
            s = ascent(root, request.station, when, dl)
        except NotFound:
            continue
        answered = True
        found = soundings.nearest([s], launch, tolerance)
        if found is not None:
            break
    if not answered:
        raise NotFound(soundings.no_ascent(request))
    return soundings.write_ascents(request, [found], lambda s: f"{root}/{s.path}", LICENCE)


def none_found(requests: list[Request]) -> InputError:
    """Every day answered 404: the station is not one the service knows."""
    return InputError(
        f"[fetch] station {requests[0].station!r}: the Wyoming service {root_of(requests)} "
        f"has no ascent of it on any of the {len(requests)} days (unknown station? expected a "
        "WMO number such as 16560 or an ICAO id)"
    )
