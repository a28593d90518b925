"""ERA5 on pressure levels through the Copernicus CDS API (``cdsapi``, the user's key).

One area-cropped request per launch day to ``reanalysis-era5-pressure-levels`` (netCDF,
the hours, levels and region of the coverage rule); the delivered file goes through the
readers and is written with provenance in ERA5 conventions. The key lives in
``~/.cdsapirc`` (``url:`` and ``key:`` lines) or in CDSAPI_URL and CDSAPI_KEY.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.errors import ConfigError, DataError
from pipeline.fetch.download import Downloader
from pipeline.fetch.era5 import LATENCY_S as ERA5_LATENCY_S
from pipeline.fetch.era5 import LICENCE, canonical_axes, day_requests, write_day
from pipeline.fetch.grib import NETCDF_LOCK, provenance
from pipeline.fetch.needs import Needs, Request

NAME = "cds"
KIND = "analysis"
UNIT = "requests"
"""What --dry-run counts."""
NEEDS_KEY = True
LATENCY_S = ERA5_LATENCY_S

DATASET = "reanalysis-era5-pressure-levels"
VARIABLES = ("u_component_of_wind", "v_component_of_wind", "temperature", "geopotential")
POINT_BYTES = 2
"""Bytes per delivered value (netCDF with compression, about half of float32), estimate."""


def plan(needs: Needs, settings) -> list[Request]:
    """One Request per launch day, area-cropped on ``[fetch] cds_grid_deg`` (the CDS
    interpolates from ERA5's native 0.25 degrees when asked for a coarser grid)."""
    r, grid = needs.region, settings.cds_grid_deg
    points = (round((r.lat_max - r.lat_min) / grid) + 1) * (
        round((r.lon_max - r.lon_min) / grid) + 1
    )
    reqs = day_requests(
        needs,
        NAME,
        VARIABLES,
        (f"{settings.cds_url.rstrip('/')}/{DATASET}",),
        bytes_of=lambda n_t, n_l: n_t * n_l * len(VARIABLES) * points * POINT_BYTES,
        messages_of=lambda n_t, n_l: 1,
    )
    return [dataclasses.replace(q, grid_deg=grid) for q in reqs]


def cds_requests(request: Request) -> list[dict]:
    """The CDS API requests of ``request``, one per month its times touch (the API's
    year/month/day lists are a product, so a day across a month boundary is two requests):
    dates, hours, levels, area [N, W, S, E]."""
    times = np.array(request.times_s) * 1e9
    when = times.astype("int64").astype("datetime64[ns]").astype("datetime64[s]").astype(object)
    r = request.region
    out = []
    for year, month in sorted({(t.year, t.month) for t in when}):
        part = [t for t in when if (t.year, t.month) == (year, month)]
        out.append(
            {
                "product_type": ["reanalysis"],
                "variable": list(request.variables),
                "year": [f"{year}"],
                "month": [f"{month:02d}"],
                "day": sorted({f"{t.day:02d}" for t in part}),
                "time": sorted({f"{t.hour:02d}:00" for t in part}),
                "pressure_level": [f"{p:g}" for p in request.levels_hpa],
                "data_format": "netcdf",
                "download_format": "unarchived",
                "area": [r.lat_max, r.lon_min, r.lat_min, r.lon_max],
            }
            | ({} if request.grid_deg in (None, 0.25) else {"grid": [request.grid_deg] * 2})
        )
    return out


def key_location(home: Path | None = None) -> str | None:
    """Where the CDS key was found, or None."""
    if os.environ.get("CDSAPI_URL") and os.environ.get("CDSAPI_KEY"):
        return "CDSAPI_URL/CDSAPI_KEY"
    rc = Path(os.environ.get("CDSAPI_RC", (home or Path.home()) / ".cdsapirc"))
    return str(rc) if rc.is_file() else None


def check_key() -> None:
    """ConfigError naming where the key goes when there is none."""
    if key_location() is None:
        raise ConfigError(
            "cds: no CDS API key: put 'url: https://cds.climate.copernicus.eu/api' and "
            "'key: <your personal access token>' in ~/.cdsapirc (or set CDSAPI_URL and "
            "CDSAPI_KEY); the token is on your CDS profile page"
        )


def fetch(request: Request, dl: Downloader) -> None:
    """Retrieve the day through cdsapi, keep the coverage rule's hours, write ``request.dest``."""
    from pipeline.io.readers import open_one

    check_key()
    try:
        import cdsapi
    except ImportError:
        raise DataError("cds: needs cdsapi: pip install 'balloon-pipeline[fetch]'") from None
    url = request.urls[0].removesuffix("/" + DATASET)
    client = cdsapi.Client(url=url if "CDSAPI_URL" not in os.environ else None, quiet=True)
    times = (np.array(request.times_s) * 1e9).astype("int64").astype("datetime64[ns]")
    parts = []
    with tempfile.TemporaryDirectory(prefix="balloon-cds-") as folder:
        for k, body in enumerate(cds_requests(request)):
            tmp = Path(folder) / f"download{k}.nc"
            try:
                client.retrieve(DATASET, body, str(tmp))
            except Exception as err:  # cdsapi raises requests' and its own types
                raise DataError(f"cds: {DATASET}: {type(err).__name__}: {err}") from None
            with NETCDF_LOCK:
                _, part = open_one(tmp, "analysis")
                parts.append(part.sel(time=times[np.isin(times, part["time"].values)]).load())
        ds = canonical_axes(xr.concat(parts, dim="time") if len(parts) > 1 else parts[0])
        if ds.sizes["time"] != times.size:
            raise DataError(f"cds: {DATASET}: the delivery lacks some of the hours {times}")
        write_day(ds, request, provenance(request.urls[0], LICENCE) | {"cds_dataset": DATASET})
        if dl.progress is not None:
            dl.progress.add(request.estimated_bytes)
