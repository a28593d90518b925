"""ERA5 from the anonymous ARCO zarr store on Google Cloud (``full_37-1h-0p25deg-chunk-1``).

Its chunks are one hour of one variable on every level and the whole globe (time 1, level
37, latitude 721, longitude 1440, float32): a read costs whole chunks, whatever the region,
about 154 MB per variable and hour before compression; --dry-run states that cost. Opened
with xarray + zarr through fsspec (gcsfs for ``gs://``, anonymous); a local path works too.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from pipeline.constants import G0_M_S2
from pipeline.errors import DataError
from pipeline.fetch.download import Downloader
from pipeline.fetch.era5 import LATENCY_S as ERA5_LATENCY_S
from pipeline.fetch.era5 import LICENCE, canonical_axes, day_requests, write_day
from pipeline.fetch.grib import provenance
from pipeline.fetch.needs import Needs, Request

NAME = "arco"
KIND = "analysis"
UNIT = "chunks"
"""What --dry-run counts."""
NEEDS_KEY = False
LATENCY_S = ERA5_LATENCY_S

VARIABLES = ("u_component_of_wind", "v_component_of_wind", "temperature", "geopotential")
CHUNK_BYTES = 1 * 37 * 721 * 1440 * 4
"""One chunk of the store, uncompressed [bytes] (what a read of any point costs)."""


def plan(needs: Needs, settings) -> list[Request]:
    """One Request per launch day; its cost is whole chunks: hours x variables."""
    return day_requests(
        needs,
        NAME,
        VARIABLES,
        (settings.arco_url,),
        bytes_of=lambda n_t, n_l: n_t * len(VARIABLES) * CHUNK_BYTES,
        messages_of=lambda n_t, n_l: n_t * len(VARIABLES),
    )


def open_store(url: str) -> xr.Dataset:
    """The store, lazily (dask-free: xarray's lazy indexing reads only the chunks selected)."""
    options = {"token": "anon"} if url.startswith("gs://") else None
    try:
        return xr.open_zarr(url, chunks=None, storage_options=options, consolidated=None)
    except ImportError as err:
        raise DataError(
            f"{url}: the arco source needs zarr (and gcsfs for gs://): "
            f"pip install 'balloon-pipeline[fetch]' ({err})"
        ) from None
    except (OSError, KeyError, ValueError) as err:
        raise DataError(
            f"{url}: cannot open the zarr store ({type(err).__name__}: {err})"
        ) from None


def fetch(request: Request, dl: Downloader) -> None:
    """Select the day's hours, levels and region, and write ``request.dest``."""
    url = request.urls[0]
    store = open_store(url)
    missing = [v for v in request.variables if v not in store]
    if missing:
        raise DataError(f"{url}: store lacks {missing}")
    times = (np.array(request.times_s) * 1e9).astype("int64").astype("datetime64[ns]")
    have = np.isin(times, store["time"].values)
    if not have.all():
        raise DataError(f"{url}: store has no time {times[~have][0]}")
    r = request.region
    lon = (store["longitude"].values + 180.0) % 360.0 - 180.0
    lat = store["latitude"].values
    cols = np.flatnonzero((lon >= r.lon_min - 1e-6) & (lon <= r.lon_max + 1e-6))
    rows = np.flatnonzero((lat >= r.lat_min - 1e-6) & (lat <= r.lat_max + 1e-6))
    sel = store[list(request.variables)].sel(time=times, level=list(request.levels_hpa))
    sel = sel.isel(latitude=rows, longitude=cols).load()
    if dl.progress is not None:
        dl.progress.add(request.estimated_bytes)
    ds = xr.Dataset(
        {
            "u": sel["u_component_of_wind"],
            "v": sel["v_component_of_wind"],
            "t": sel["temperature"],
            "zg": sel["geopotential"] / G0_M_S2,
        }
    ).rename(latitude="lat", longitude="lon")
    ds = ds.assign_coords(level=ds["level"].astype(float) * 100.0)
    ds = canonical_axes(ds.drop_vars([c for c in ds.coords if c not in ds.dims]))
    write_day(ds, request, provenance(url, LICENCE))
