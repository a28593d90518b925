"""What a fetched file holds, recorded in its attributes and checked before the next fetch:
a present file is not trusted, it is asked whether it covers the need (DESIGN 4.5, 4.6).

Attributes: ``fetch_variables`` (the source's names), ``fetch_levels_hpa``, ``fetch_region``
(lat_min lat_max lon_min lon_max [deg]), and ``fetch_steps_h`` (a forecast run's steps) or
``fetch_times_utc`` (an analysis file's times).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import xarray as xr

from pipeline.coverage import iso
from pipeline.errors import DataError
from pipeline.fetch.needs import Request

EPS_DEG = 1e-6


def holdings_attrs(request: Request, steps_s=None, times_s=None) -> dict:
    """The attributes saying what a file written for ``request`` holds (its steps [s] or
    times [s since 1970], default the request's)."""
    r = request.region
    attrs = {
        "fetch_variables": " ".join(request.variables),
        "fetch_levels_hpa": _numbers(request.levels_hpa),
        "fetch_region": _numbers((r.lat_min, r.lat_max, r.lon_min, r.lon_max)),
    }
    if request.kind == "forecast":
        steps = request.steps_s if steps_s is None else steps_s
        attrs["fetch_steps_h"] = _numbers(np.asarray(steps, dtype=float) / 3600.0)
    else:
        times = request.times_s if times_s is None else times_s
        attrs["fetch_times_utc"] = " ".join(iso(t) for t in times)
    return attrs


def _numbers(values) -> str:
    return " ".join(f"{float(v):.10g}" for v in values)


def _floats(text) -> list[float]:
    return [float(v) for v in str(text).split()]


def held_by(path) -> dict | None:
    """The holdings attributes of ``path``, or None (absent, unreadable, or written without
    them: then the file is fetched again)."""
    import netCDF4

    from pipeline.fetch.grib import NETCDF_LOCK

    if not path.exists():
        return None
    try:
        with NETCDF_LOCK, netCDF4.Dataset(path) as nc:
            attrs = {k: nc.getncattr(k) for k in nc.ncattrs() if k.startswith("fetch_")}
    except OSError:
        return None
    need = {"fetch_variables", "fetch_levels_hpa", "fetch_region"}
    return attrs if need <= attrs.keys() else None


def _held_points(held: dict, kind: str) -> list[float]:
    if kind == "forecast":
        return [round(h * 3600.0, 3) for h in _floats(held.get("fetch_steps_h", ""))]
    times = str(held.get("fetch_times_utc", "")).split()
    return [float(np.datetime64(t.rstrip("Z"), "s").astype("int64")) for t in times]


def still_needed(request: Request, partial: bool) -> Request | None:
    """None when ``request.dest`` holds everything ``request`` asks; else what to fetch: only
    the missing steps or times (``merge``: to join with the file's) for a ``partial`` source
    whose file matches in variables, levels and region, the whole request otherwise."""
    held = held_by(request.dest)
    if held is None:
        return request
    region = np.array(_floats(held["fetch_region"]))
    r = request.region
    want_region = np.array([r.lat_min, r.lat_max, r.lon_min, r.lon_max])
    levels = set(_floats(held["fetch_levels_hpa"]))
    variables = str(held["fetch_variables"]).split()
    covers = region.size == 4 and (
        set(request.variables) <= set(variables)
        and set(request.levels_hpa) <= levels
        and region[0] <= want_region[0] + EPS_DEG
        and region[1] >= want_region[1] - EPS_DEG
        and region[2] <= want_region[2] + EPS_DEG
        and region[3] >= want_region[3] - EPS_DEG
    )
    if not covers:
        return request
    forecast = request.kind == "forecast"
    need = request.steps_s if forecast else request.times_s
    have = set(_held_points(held, request.kind))
    missing = [i for i, x in enumerate(need) if round(x, 3) not in have]
    if not missing:
        return None
    same = (
        tuple(variables) == request.variables
        and levels == set(request.levels_hpa)
        and np.allclose(region, want_region, atol=EPS_DEG)
    )
    if not (partial and same):
        return request
    kept = tuple(need[i] for i in missing)
    return dataclasses.replace(
        request,
        steps_s=kept if forecast else request.steps_s,
        times_s=request.times_s if forecast else kept,
        urls=tuple(request.urls[i] for i in missing),
        messages=len(missing),
        estimated_bytes=request.estimated_bytes * len(missing) // len(need),
        merge=True,
    )


def present_dataset(request: Request) -> xr.Dataset | None:
    """The canonical data ``request.dest`` holds when the request is to be merged with it."""
    from pipeline.fetch.grib import NETCDF_LOCK
    from pipeline.io.readers import open_one

    if not request.merge:
        return None
    with NETCDF_LOCK:
        _, ds = open_one(request.dest, request.kind)
        ds = ds[["u", "v", "t", "zg"]].load()
    return ds.drop_vars([c for c in ds.coords if c not in ds.dims]).astype(np.float32)


def merged(held: xr.Dataset | None, new: xr.Dataset, dim: str) -> xr.Dataset:
    """``new`` joined with what a present file holds along ``dim`` (DataError if the grids
    differ)."""
    if held is None:
        return new
    for c in ("lat", "lon", "level"):
        if held[c].size != new[c].size or not np.allclose(held[c], new[c], atol=1e-4):
            raise DataError(f"a present file's {c} grid differs from the new answers'")
    held = held.assign_coords({c: new[c].values for c in ("lat", "lon", "level")})
    return xr.concat([held, new], dim=dim, join="exact").sortby(dim)
