"""IGRA v2 radiosonde ascents from NCEI (DESIGN 4.5): the history of a station.

NCEI serves one zip per station holding its whole period of record,
``data/data-por/<id>-data.txt.zip`` under the root: one Request per station, downloaded
whole (one plain GET; siphon's IGRAUpperAir would add nothing but its transport, and its
parser misreads RELTIME), yielding one file per launch day: the ascent released nearest the
launch hour within the tolerance (:mod:`.soundings`). The files are updated once a day; the
latest ascents usually appear within two calendar days (igra2-data-format.txt).
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

from pipeline.errors import DataError, InputError
from pipeline.fetch import soundings
from pipeline.fetch.download import Downloader, NotFound
from pipeline.fetch.needs import Needs, Request
from pipeline.io.soundings import read_igra2

NAME = "igra2"
KIND = soundings.KIND
UNIT = "requests"
NEEDS_KEY = False
URL_KEY = "igra2_url"
"""The ``[fetch]`` key of the service's root."""
LICENCE = "IGRA v2, NOAA NCEI (public domain); cite doi:10.7289/V5X63K0Q"
LATENCY_S = 2 * 86_400.0
"""An ascent is in the station file within about two calendar days (NCEI) [s]."""
ZIP_BYTES = 25_000_000
"""Typical size of a station's zipped period of record [bytes], for --dry-run (an estimate:
NCEI publishes no sizes; a long-running station's record is some 50 000 ascents of about
100 levels of 52 characters, about 250 MB of text that zips about tenfold)."""


def station_path(station: str) -> str:
    """The station's period-of-record file under the IGRA2 root (NCEI's layout)."""
    return f"data/data-por/{station}-data.txt.zip"


def plan(needs: Needs, settings) -> list[Request]:
    """One Request for the station's zip, its files one per launch day."""
    station = soundings.station_of(settings)
    folder = soundings.sounding_folder(needs.soundings_pattern)
    launches = soundings.launches(needs)
    if not launches:
        return []
    files = tuple(soundings.target_path(folder, station, t) for t in launches)
    return [
        Request(
            source=NAME,
            kind=KIND,
            dest=files[0],
            outputs=files,
            times_s=tuple(float(t) for t in needs.launch_s),
            steps_s=(),
            levels_hpa=(),
            variables=(),
            region=needs.region,
            urls=(f"{settings.igra2_url.rstrip('/')}/{station_path(station)}",),
            messages=1,
            estimated_bytes=ZIP_BYTES,
            station=station,
            tolerance_s=soundings.tolerance_s(settings),
        )
    ]


def asks(todo: list[Request]) -> str:
    """What fetching ``todo`` asks of NCEI (the --dry-run text)."""
    return (
        f"{len(todo)} request, {todo[0].urls[0]}: NCEI serves one zip per station holding "
        f"its whole record, downloaded whole (about {ZIP_BYTES / 1e6:.0f} MB, an estimate: "
        "its size is known when the download starts)"
    )


def station_ascents(request: Request, dl: Downloader):
    """Every ascent of the station's zip (downloaded whole), read by
    :func:`pipeline.io.soundings.read_igra2`; InputError naming the station on a 404."""
    url = request.urls[0]
    try:
        content = dl.get(url)
    except NotFound:
        raise InputError(
            f"[fetch] station {request.station!r}: no IGRA2 station file {url} (HTTP 404); "
            "expected an IGRA2 id such as ITM00016560 (igra2-station-list.txt)"
        ) from None
    try:
        with zipfile.ZipFile(io.BytesIO(content)) as zf:
            text = zf.read(zf.infolist()[0]).decode("utf-8", errors="replace")
    except (zipfile.BadZipFile, IndexError) as err:
        raise DataError(f"IGRA2 {url}: not a zipped station file ({err})") from None
    return read_igra2(Path(station_path(request.station)), text=text)


def fetch(request: Request, dl: Downloader) -> dict[Path, str]:
    """Download the station's zip, write the ascent nearest each launch; the days without
    one and why."""
    ascents = station_ascents(request, dl)
    tolerance = np.timedelta64(int(request.tolerance_s), "s")
    found = [soundings.nearest(ascents, soundings.launch_of(t), tolerance) for t in request.times_s]
    return soundings.write_ascents(request, found, lambda s: request.urls[0], LICENCE)
