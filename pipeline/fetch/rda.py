"""GFS 0.25 deg forecasts from NCAR's archive (ds084.1, now served by NCAR GDEX) through the
same THREDDS NetCDF Subset Service as :mod:`.ncei`: a second server-side route.

Layout (checked with the search tool, Dec 2026: GDEX catalogues and NCSS URLs of other
clients): ``{rda_url}/ncss/grid/files/g/d084001/YYYY/YYYYMMDD/gfs.0p25.YYYYMMDDHH.fFFF.grib2``,
runs since 2015-01-15 (the start of GFS's 0.25 deg output), no account for NCSS. The variables,
query, answers and files are those of :mod:`.ncei`; four times the points per answer.
"""

from __future__ import annotations

import datetime as dt

from pipeline.fetch import ncei
from pipeline.fetch.download import Downloader
from pipeline.fetch.needs import Needs, Request

NAME = "rda"
KIND = "forecast"
UNIT = "requests"
NEEDS_KEY = False
GAPS = True
PARTIAL = True
RDA = ncei.Thredds(
    name=NAME,
    paths={
        "forecast": ("files/g/d084001/{t:%Y}/{t:%Y%m%d}/gfs.0p25.{t:%Y%m%d%H}.f{step:03d}.grib2",),
    },
    services=("ncss/grid",),
    split_day=None,
    first_day=dt.date(2015, 1, 15),
    grid_deg=0.25,
    stem="rda_gfs0p25",
    licence="NCAR GDEX ds084.1 (NCEP GFS 0.25 deg): NCEP products, no restrictions on use; "
    "cite doi:10.5065/D65D8PWK",
)


def plan(needs: Needs, settings) -> list[Request]:
    """One Request (one file) per forecast run: one NCSS request per step."""
    return ncei.plan_runs(RDA, needs, settings.rda_url, settings.ncei_accept)


def fetch(request: Request, dl: Downloader) -> None:
    """Every step of one run, checked and cropped, written to ``request.dest``."""
    ncei.fetch_run(RDA, request, dl)
