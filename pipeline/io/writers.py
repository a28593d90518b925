"""Writers: canonical datasets into real file conventions (ERA5 from the CDS, ECMWF forecasts).

The synthetic world and the tests' analytic worlds write through these, so that they are read
back by exactly the readers real archives go through (DESIGN 7). Output follows what the CDS
delivers: variables ``u``, ``v``, ``t`` and ``z`` (geopotential [m2 s-2] = g0 * zg), levels in
hPa, ``latitude``/``longitude`` coordinates, int16 packing with a per-variable
``scale_factor``/``add_offset`` (as grib_to_netcdf computes it) and CF attributes. Files are
netCDF-4 (zlib level 1 by default), chunked one time step per chunk, written atomically.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import dask
import numpy as np
import xarray as xr

from pipeline.constants import G0_M_S2
from pipeline.errors import InputError
from pipeline.io.atomic import write_netcdf_atomic
from pipeline.outputs import CF_CONVENTIONS

PACK_FILL = np.int16(-32767)
"""_FillValue of packed variables (as the CDS writes it)."""

PACK_LEVELS = 65532
"""Packed range [-32766, 32766]: the fill value -32767 stays outside it."""

RAW_VARS: dict[str, tuple[str, dict]] = {
    "u": (
        "u",
        {"units": "m s**-1", "long_name": "U component of wind", "standard_name": "eastward_wind"},
    ),
    "v": (
        "v",
        {"units": "m s**-1", "long_name": "V component of wind", "standard_name": "northward_wind"},
    ),
    "t": ("t", {"units": "K", "long_name": "Temperature", "standard_name": "air_temperature"}),
    "zg": (
        "z",
        {"units": "m**2 s**-2", "long_name": "Geopotential", "standard_name": "geopotential"},
    ),
}
"""Canonical variable -> (ERA5 name, CF attributes)."""

LAT_ATTRS = {"units": "degrees_north", "long_name": "latitude", "standard_name": "latitude"}
LON_ATTRS = {"units": "degrees_east", "long_name": "longitude", "standard_name": "longitude"}


def _netcdf_attr(value: object) -> object | None:
    """A global attribute value netCDF can store (bools as 0/1, mappings as JSON)."""
    if value is None:
        return None
    if isinstance(value, bool | np.bool_):
        return int(value)
    if isinstance(value, Mapping):
        return json.dumps(value, sort_keys=True, default=str)
    if isinstance(value, list | tuple):
        if all(isinstance(v, int | float | np.number) and not isinstance(v, bool) for v in value):
            return np.asarray(value)
        return json.dumps(list(value), default=str)
    if isinstance(value, str | int | float | np.number | np.ndarray):
        return value
    return str(value)


def _global_attrs(ds: xr.Dataset, attrs: Mapping | None, source: str) -> dict:
    merged = {"Conventions": CF_CONVENTIONS, "source": source} | dict(ds.attrs) | dict(attrs or {})
    out = {k: _netcdf_attr(v) for k, v in merged.items()}
    return {k: v for k, v in out.items() if v is not None}


def _check_canonical(ds: xr.Dataset, lead: tuple[str, ...], path: Path) -> None:
    dims = (*lead, "level", "lat", "lon")
    for name in RAW_VARS:
        if name not in ds:
            raise InputError(
                f"{path}: cannot write: dataset lacks variable {name}; "
                f"has {sorted(map(str, ds.data_vars))}"
            )
        if ds[name].dims != dims:
            raise InputError(f"{path}: cannot write {name}: dims {ds[name].dims}, expected {dims}")


def pack_params(vmin: float, vmax: float) -> tuple[float, float]:
    """(scale_factor, add_offset) mapping [vmin, vmax] onto int16 [-32766, 32766]."""
    if not (np.isfinite(vmin) and np.isfinite(vmax)):
        return 1.0, 0.0
    span = float(vmax) - float(vmin)
    scale = span / PACK_LEVELS if span > 0 else max(abs(float(vmax)), 1.0) * 1e-6
    return scale, (float(vmax) + float(vmin)) / 2.0


def _encodings(
    out: xr.Dataset, lead_dims: tuple[str, ...], pack: bool, complevel: int | None
) -> dict:
    """Per-variable netCDF encodings: int16 packing from each variable's range, chunking."""
    names = [RAW_VARS[n][0] for n in RAW_VARS]
    ranges = {}
    if pack:
        (ranges,) = dask.compute({n: (out[n].min(), out[n].max()) for n in names})
    encoding = {}
    for name in names:
        var = out[name]
        chunks = tuple(1 if d in lead_dims else n for d, n in zip(var.dims, var.shape, strict=True))
        enc: dict = {"chunksizes": chunks}
        if complevel:
            enc |= {"zlib": True, "complevel": int(complevel)}
        if pack:
            scale, offset = pack_params(float(ranges[name][0]), float(ranges[name][1]))
            enc |= {
                "dtype": "int16",
                "scale_factor": scale,
                "add_offset": offset,
                "_FillValue": PACK_FILL,
                "missing_value": PACK_FILL,
            }
        else:
            enc |= {"dtype": "float32", "_FillValue": np.float32(np.nan)}
        encoding[name] = enc
    return encoding


def _raw_variables(ds: xr.Dataset, dims: dict[str, str]) -> dict[str, xr.DataArray]:
    out = {}
    for name, (raw, attrs) in RAW_VARS.items():
        var = ds[name] * G0_M_S2 if name == "zg" else ds[name]
        var = var.drop_vars([c for c in var.coords if c not in var.dims]).rename(dims)
        var.attrs = dict(attrs)
        out[raw] = var
    return out


def _orient(
    ds: xr.Dataset, lon_0_360: bool, lat_descending: bool, level_descending: bool
) -> xr.Dataset:
    """Reorder a canonical dataset as the file should store it."""
    if lon_0_360:
        lon = ds["lon"].values % 360.0
        ds = ds.assign_coords(lon=lon).isel(lon=np.argsort(lon, kind="stable"))
    if lat_descending:
        ds = ds.isel(lat=slice(None, None, -1))
    if not level_descending:  # canonical levels are descending pressure
        ds = ds.isel(level=slice(None, None, -1))
    return ds


def write_era5_analysis(
    ds: xr.Dataset,
    path: str | Path,
    naming: str = "old",
    pack: bool = True,
    lon_0_360: bool = False,
    lat_descending: bool = True,
    attrs: Mapping | None = None,
    complevel: int | None = 1,
) -> Path:
    """Write a canonical analysis as an ERA5 pressure-level file from the CDS.

    naming "old": dims ``time`` (int32 hours since 1900-01-01), ``level`` (int32 hPa,
    ascending, units "millibars"), ``latitude``, ``longitude``. naming "new": ``valid_time``
    (int64 seconds since 1970-01-01), ``pressure_level`` (float hPa, descending), scalar
    ``number`` and ``expver`` per time, as the CDS has written since 2024. ``attrs`` are extra
    global attributes (e.g. the synthetic world's generating parameters).
    """
    path = Path(path)
    if naming not in ("old", "new"):
        raise InputError(f"{path}: naming must be 'old' or 'new', got {naming!r}")
    _check_canonical(ds, ("time",), path)
    old = naming == "old"
    time_name, level_name = ("time", "level") if old else ("valid_time", "pressure_level")
    ds = _orient(ds, lon_0_360, lat_descending, level_descending=not old)
    dims = {"time": time_name, "level": level_name, "lat": "latitude", "lon": "longitude"}
    level_hpa = ds["level"].values / 100.0
    if old and np.allclose(level_hpa, np.round(level_hpa)):
        level_hpa = np.round(level_hpa).astype("int32")
    coords = {
        time_name: (time_name, ds["time"].values, {"long_name": "time", "standard_name": "time"}),
        level_name: (
            level_name,
            level_hpa,
            {"units": "millibars" if old else "hPa", "long_name": "pressure_level"}
            | ({} if old else {"standard_name": "air_pressure", "positive": "down"}),
        ),
        "latitude": (
            "latitude",
            ds["lat"].values.astype("float32" if old else "float64"),
            LAT_ATTRS,
        ),
        "longitude": (
            "longitude",
            ds["lon"].values.astype("float32" if old else "float64"),
            LON_ATTRS,
        ),
    }
    out = xr.Dataset(_raw_variables(ds, dims)).assign_coords(coords)
    if not old:
        out = out.assign_coords(
            number=(
                (),
                np.int64(0),
                {"long_name": "ensemble member", "standard_name": "realization"},
            ),
            expver=(time_name, np.full(out.sizes[time_name], "0001")),
        )
    out.attrs = _global_attrs(
        ds, attrs, "ECMWF ERA5 conventions (Copernicus CDS), written by balloon-pipeline"
    )
    encoding = _encodings(out, (time_name,), pack, complevel)
    encoding[time_name] = (
        {"units": "hours since 1900-01-01 00:00:00.0", "calendar": "gregorian", "dtype": "int32"}
        if old
        else {
            "units": "seconds since 1970-01-01",
            "calendar": "proleptic_gregorian",
            "dtype": "int64",
        }
    )
    return write_netcdf_atomic(out, path, encoding=encoding)


def write_forecast(
    ds: xr.Dataset,
    path: str | Path,
    style: str = "init_time",
    pack: bool = True,
    attrs: Mapping | None = None,
    complevel: int | None = 1,
) -> Path:
    """Write a canonical forecast in ECMWF conventions.

    style "init_time": dims ``init_time``, ``step`` (float hours, units "hours"), ``level``
    (hPa), ``latitude`` (descending), ``longitude`` (-180..180), and ``valid_time (init_time,
    step)``. style "cfgrib": what ``xr.open_dataset(grib, engine="cfgrib").to_netcdf()`` gives:
    ``time`` (forecast_reference_time), ``step`` (timedelta, stored in hours),
    ``isobaricInhPa`` (descending), ``latitude`` (descending), ``longitude`` (0..360),
    ``valid_time (time, step)``.
    """
    path = Path(path)
    if style not in ("init_time", "cfgrib"):
        raise InputError(f"{path}: style must be 'init_time' or 'cfgrib', got {style!r}")
    _check_canonical(ds, ("init", "step"), path)
    cf = style == "cfgrib"
    init_name, level_name = ("time", "isobaricInhPa") if cf else ("init_time", "level")
    ds = _orient(ds, lon_0_360=cf, lat_descending=True, level_descending=True)
    dims = {
        "init": init_name,
        "step": "step",
        "level": level_name,
        "lat": "latitude",
        "lon": "longitude",
    }
    step_h = ds["step"].values / np.timedelta64(1, "h")
    step_attrs = {
        "long_name": "time since forecast_reference_time",
        "standard_name": "forecast_period",
    }
    coords = {
        init_name: (
            init_name,
            ds["init"].values,
            {"long_name": "initial time of forecast", "standard_name": "forecast_reference_time"},
        ),
        "step": (
            "step",
            ds["step"].values if cf else step_h,
            step_attrs | ({} if cf else {"units": "hours"}),
        ),
        level_name: (
            level_name,
            ds["level"].values / 100.0,
            {
                "units": "hPa",
                "long_name": "pressure",
                "positive": "down",
                "standard_name": "air_pressure",
            },
        ),
        "latitude": ("latitude", ds["lat"].values, LAT_ATTRS),
        "longitude": ("longitude", ds["lon"].values, LON_ATTRS),
        "valid_time": (
            (init_name, "step"),
            (ds["init"] + ds["step"]).values,
            {"long_name": "time", "standard_name": "time"},
        ),
    }
    out = xr.Dataset(_raw_variables(ds, dims)).assign_coords(coords)
    out.attrs = _global_attrs(ds, attrs, "ECMWF forecast conventions, written by balloon-pipeline")
    encoding = _encodings(out, (init_name,), pack, complevel)
    encoding[init_name] = {"units": "hours since 1970-01-01", "dtype": "float64"}
    encoding["valid_time"] = {"units": "hours since 1970-01-01", "dtype": "float64"}
    if cf:
        encoding["step"] = {"units": "hours", "dtype": "float64"}
    return write_netcdf_atomic(out, path, encoding=encoding)
