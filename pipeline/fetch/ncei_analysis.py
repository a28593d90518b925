"""GFS 0.5 deg analyses from NCEI's THREDDS server through NCSS (DESIGN 4.6): no account.

One request per analysis time (00, 06, 12, 18 UTC), the region box and the four variables;
one file per launch day with the coverage rule's times on the 6-hourly grid, written in ERA5
conventions. The trees, names and service spellings are :data:`pipeline.fetch.ncei.NCEI`.
Six-hourly where ERA5 is hourly: what that costs the statistics is in the README.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import xarray as xr

from pipeline.errors import DataError
from pipeline.fetch import ncei
from pipeline.fetch.download import Downloader
from pipeline.fetch.grib import provenance
from pipeline.fetch.holdings import holdings_attrs, merged, present_dataset
from pipeline.fetch.needs import Needs, Request, check_span, destination, stamp

NAME = "ncei-analysis"
KIND = "analysis"
UNIT = "requests"
NEEDS_KEY = False
GAPS = True
PARTIAL = True
LICENCE = ncei.LICENCE
FIRST_DAY = ncei.FIRST_DAY
STEP_S = 6 * 3600.0
LATENCY_S = 2 * 86_400.0
"""NCEI archives a day's analyses about this long after it (estimate) [s]."""


def plan(needs: Needs, settings) -> list[Request]:
    """One Request (one file) per launch day: one NCSS request per analysis time."""
    levels = tuple(needs.levels_hpa(NAME, ncei.LEVELS_HPA))
    per_day = needs.analysis_times_s(STEP_S)
    check_span(NAME, FIRST_DAY, None, np.concatenate(per_day) if per_day else [])
    points = ncei.region_points(needs, ncei.NCEI.grid_deg)
    out = []
    for launch_s, times in zip(needs.launch_s, per_day, strict=True):
        req = Request(
            source=NAME,
            kind=KIND,
            dest=destination(needs.analysis_pattern, f"ncei_gfsanl4_{stamp(launch_s)[:8]}"),
            times_s=tuple(float(t) for t in times),
            steps_s=(),
            levels_hpa=levels,
            variables=ncei.VARIABLES,
            region=needs.region,
            urls=(),
            messages=len(times),
            estimated_bytes=sum(ncei.answer_bytes(ncei._when(t).date(), points) for t in times),
        )
        query = ncei.ncss_query(req, settings.ncei_accept)
        urls = tuple(
            ncei.candidate_urls(ncei.NCEI, settings.ncei_url, KIND, t, 0.0, query)[0] for t in times
        )
        out.append(dataclasses.replace(req, urls=urls))
    return out


def fetch(request: Request, dl: Downloader) -> None:
    """Every analysis time of one launch day, checked and cropped, merged with the times a
    present file holds, written to ``request.dest`` in ERA5 conventions."""
    from pipeline.fetch.era5 import write_day

    parts, first_url = [], ""
    for t_s in request.times_s:
        url, fields = ncei.get_answer(ncei.NCEI, dl, request, t_s, 0.0)
        first_url = first_url or url.split("?", 1)[0]
        when = np.datetime64(int(t_s), "s")
        got = fields["u"]["time"].values.astype("datetime64[s]")
        if when not in got:
            raise DataError(f"{first_url}: holds {got}, not the analysis time {when}")
        parts.append(xr.Dataset({k: v.sel(time=[when]) for k, v in fields.items()}))
    ds = xr.concat(parts, dim="time", join="exact")
    ds = ds.assign_coords(time=ds["time"].values.astype("datetime64[ns]"))
    ds = merged(present_dataset(request), ds, "time")
    times_s = ds["time"].values.astype("datetime64[s]").astype("int64").astype(float)
    attrs = provenance(first_url, LICENCE) | holdings_attrs(request, times_s=times_s)
    write_day(ds.sortby("level", ascending=False), request, attrs)
