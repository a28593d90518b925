"""NOAA GFS from NOAA's open-data bucket (AWS ``noaa-gfs-bdp-pds``), message by message.

Layout ``gfs.YYYYMMDD/HH/atmos/gfs.tHHz.pgrb2.0p25.fFFF`` with a wgrib2 ``.idx`` beside
each file (``0p50`` at 0.5 degrees, ``1p00`` at 1); older days lack the ``atmos/`` folder,
so a missing inventory is tried there too (as herbie does). The bucket starts on 2021-01-01;
runs at 00, 06, 12 and 18 UTC; 3-hourly steps are read (hourly exist to 120 h at 0.25 deg).
Pressure levels of pgrb2 (v16, since March 2021) from 1000 to 1 hPa; the 0.4-0.01 hPa
levels are not used.
"""

from __future__ import annotations

import datetime as dt

import numpy as np

from pipeline.fetch.download import Downloader, NotFound
from pipeline.fetch.grib import fetch_run, parse_idx, provenance
from pipeline.fetch.needs import Needs, Request, check_span, destination, stamp

NAME = "gfs"
KIND = "forecast"
UNIT = "messages"
"""What --dry-run counts."""
NEEDS_KEY = False

LICENCE = "NOAA open data: public domain (U.S. Government work), no restrictions"
FIRST_DAY = dt.date(2021, 1, 1)
INIT_HOURS_UTC = (0, 6, 12, 18)
STEP_S = 3 * 3600.0
LEVELS_HPA = (
    1000, 975, 950, 925, 900, 850, 800, 750, 700, 650, 600, 550, 500, 450, 400, 350, 300,
    250, 200, 150, 100, 70, 50, 40, 30, 20, 15, 10, 7, 5, 3, 2, 1,
)  # fmt: skip
VARIABLES = ("UGRD", "VGRD", "TMP", "HGT")
RESOLUTION_NAMES = {0.25: "0p25", 0.5: "0p50", 1.0: "1p00"}
"""Grid step [deg] -> the name in the archive's file names."""
MESSAGE_BYTES = {0.25: 850_000, 0.5: 212_000, 1.0: 53_000}
"""Typical size of one global upper-air message [bytes], for --dry-run (the download reads
the real sizes from the inventories): a real 1-degree inventory (gfs.t12z.pgrb2.1p00.f000,
9 Nov 2026) has UGRD and VGRD at 250 mb of 52 748 and 54 083 bytes; times the point
count, 16 at 0.25 degrees and 4 at 0.5."""


def file_url(base: str, init_s: float, step_s: float, resolution_deg: float, atmos=True) -> str:
    t = np.datetime64(int(init_s), "s").astype(dt.datetime)
    res = RESOLUTION_NAMES[resolution_deg]
    folder = f"gfs.{t:%Y%m%d}/{t:%H}/" + ("atmos/" if atmos else "")
    return f"{base.rstrip('/')}/{folder}gfs.t{t:%H}z.pgrb2.{res}.f{int(step_s // 3600):03d}"


def plan(needs: Needs, settings) -> list[Request]:
    """One Request per forecast run: its steps' files and the u, v, t, z messages."""
    levels = needs.levels_hpa(NAME, LEVELS_HPA)
    runs = needs.forecast_runs(INIT_HOURS_UTC, STEP_S)
    check_span(NAME, FIRST_DAY, None, list(runs))
    res = settings.gfs_resolution_deg
    out = []
    for init_s, steps in runs.items():
        n = len(steps) * len(levels) * len(VARIABLES)
        stem = f"gfs{'' if res == 0.25 else RESOLUTION_NAMES[res]}_{stamp(init_s)}"
        out.append(
            Request(
                source=NAME,
                kind="forecast",
                dest=destination(needs.forecast_pattern, stem),
                times_s=(init_s,),
                steps_s=tuple(float(s) for s in steps),
                levels_hpa=tuple(levels),
                variables=VARIABLES,
                region=needs.region,
                urls=tuple(file_url(settings.gfs_url, init_s, s, res) for s in steps),
                messages=n,
                estimated_bytes=n * MESSAGE_BYTES[res],
            )
        )
    return out


def _inventory(dl: Downloader, url: str):
    try:
        return url, parse_idx(dl.text(url + ".idx"))
    except NotFound:
        if "/atmos/" not in url:
            raise
        old = url.replace("/atmos/", "/")
        try:
            return old, parse_idx(dl.text(old + ".idx"))
        except NotFound:
            raise NotFound(f"{url}.idx: HTTP 404 not found (nor without atmos/)") from None


def fetch(request: Request, dl: Downloader) -> None:
    """Read the messages of ``request`` by range, crop, write ``request.dest``."""
    fetch_run(request, dl, _inventory, provenance(request.urls[0], LICENCE))
