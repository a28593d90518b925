"""What both ERA5 sources (arco, cds) share: the 37 pressure levels, the span, one file per
launch day, and the write in ERA5 conventions."""

from __future__ import annotations

import datetime as dt

import numpy as np
import xarray as xr

from pipeline.fetch.needs import Needs, Request, check_span, destination, stamp
from pipeline.io.writers import write_era5_analysis

FIRST_DAY = dt.date(1940, 1, 1)
LATENCY_S = 5 * 86_400.0
"""ERA5 (ERA5T) reaches about 5 days behind real time. [s]"""
STEP_S = 3600.0
LEVELS_HPA = (
    1000, 975, 950, 925, 900, 875, 850, 825, 800, 775, 750, 700, 650, 600, 550, 500, 450, 400,
    350, 300, 250, 225, 200, 175, 150, 125, 100, 70, 50, 30, 20, 10, 7, 5, 3, 2, 1,
)  # fmt: skip
LICENCE = (
    "Copernicus Climate Change Service (C3S) ERA5, Licence to use Copernicus Products; "
    "contains modified Copernicus Climate Change Service information"
)


def day_requests(
    needs: Needs, source: str, variables, urls, bytes_of, messages_of
) -> list[Request]:
    """One Request per launch day: the analysis times of the coverage rule, the levels up to
    the top, ``bytes_of(n_times, n_levels)`` estimated bytes."""
    levels = tuple(needs.levels_hpa(source, LEVELS_HPA))
    per_day = needs.analysis_times_s(STEP_S)
    check_span(source, FIRST_DAY, None, np.concatenate(per_day))
    out = []
    for launch_s, times in zip(needs.launch_s, per_day, strict=True):
        out.append(
            Request(
                source=source,
                kind="analysis",
                dest=destination(needs.analysis_pattern, f"era5_{stamp(launch_s)[:8]}"),
                times_s=tuple(float(t) for t in times),
                steps_s=(),
                levels_hpa=levels,
                variables=tuple(variables),
                region=needs.region,
                urls=tuple(urls),
                messages=messages_of(len(times), len(levels)),
                estimated_bytes=bytes_of(len(times), len(levels)),
            )
        )
    return out


def write_day(ds: xr.Dataset, request: Request, attrs: dict) -> None:
    """A canonical analysis of ``request``'s times and levels into ``request.dest``, with
    the holdings attributes (``attrs`` may carry them already, for a merged file)."""
    from pipeline.fetch.grib import NETCDF_LOCK
    from pipeline.fetch.holdings import holdings_attrs

    attrs = holdings_attrs(request) | attrs
    with NETCDF_LOCK:
        write_era5_analysis(ds, request.dest, naming="new", pack=False, attrs=attrs)


def canonical_axes(ds: xr.Dataset) -> xr.Dataset:
    """Longitudes to [-180, 180) ascending, latitudes ascending, levels bottom to top [Pa]."""
    ds = ds.assign_coords(lon=(ds["lon"] + 180.0) % 360.0 - 180.0).sortby("lon").sortby("lat")
    return ds.sortby("level", ascending=False)
