"""ECMWF open data (IFS HRES, ``oper`` stream), message by message.

Layout ``YYYYMMDD/HHz/ifs/0p25/oper/YYYYMMDDHH0000-<step>h-oper-fc.grib2`` with a JSON-lines
``.index`` beside each file (``_offset``, ``_length``). The 0.25-degree ``ifs/`` layout
holds the runs since 2024-02-01 (IFS 48r1); data.ecmwf.int keeps the last days, mirrors
keep more. Runs at 00 and 12 UTC reach 240 h (3-hourly to 144 h). Pressure levels 1000 to
50 hPa only: a top near 20.6 km.
"""

from __future__ import annotations

import datetime as dt

import numpy as np

from pipeline.fetch.download import Downloader
from pipeline.fetch.grib import fetch_run, parse_index, provenance
from pipeline.fetch.needs import Needs, Request, check_span, destination, stamp

NAME = "ecmwf-open"
KIND = "forecast"
UNIT = "messages"
"""What --dry-run counts."""
NEEDS_KEY = False

LICENCE = "ECMWF open data, CC-BY-4.0 (https://apps.ecmwf.int/datasets/licences/general/)"
FIRST_DAY = dt.date(2024, 2, 1)
INIT_HOURS_UTC = (0, 12)
STEP_S = 3 * 3600.0
LEVELS_HPA = (1000, 925, 850, 700, 600, 500, 400, 300, 250, 200, 150, 100, 50)
VARIABLES = ("u", "v", "t", "gh")
MESSAGE_BYTES = 550_000
"""Typical size of one global 0.25-degree message (CCSDS packing) [bytes], for --dry-run."""


def file_url(base: str, init_s: float, step_s: float) -> str:
    t = np.datetime64(int(init_s), "s").astype(dt.datetime)
    return (
        f"{base.rstrip('/')}/{t:%Y%m%d}/{t:%H}z/ifs/0p25/oper/"
        f"{t:%Y%m%d%H}0000-{int(step_s // 3600)}h-oper-fc.grib2"
    )


def plan(needs: Needs, settings) -> list[Request]:
    """One Request per forecast run: its steps' files and the u, v, t, gh messages."""
    levels = needs.levels_hpa(NAME, LEVELS_HPA)
    runs = needs.forecast_runs(INIT_HOURS_UTC, STEP_S)
    check_span(NAME, FIRST_DAY, None, list(runs))
    out = []
    for init_s, steps in runs.items():
        n = len(steps) * len(levels) * len(VARIABLES)
        out.append(
            Request(
                source=NAME,
                kind="forecast",
                dest=destination(needs.forecast_pattern, f"ecmwf_{stamp(init_s)}"),
                times_s=(init_s,),
                steps_s=tuple(float(s) for s in steps),
                levels_hpa=tuple(levels),
                variables=VARIABLES,
                region=needs.region,
                urls=tuple(file_url(settings.ecmwf_url, init_s, s) for s in steps),
                messages=n,
                estimated_bytes=n * MESSAGE_BYTES,
            )
        )
    return out


def _inventory(dl: Downloader, url: str):
    return url, parse_index(dl.text(url.removesuffix(".grib2") + ".index"))


def fetch(request: Request, dl: Downloader) -> None:
    """Read the messages of ``request`` by range, crop, write ``request.dest``."""
    fetch_run(request, dl, _inventory, provenance(request.urls[0], LICENCE))
