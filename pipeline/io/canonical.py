"""One raw dataset -> the canonical analysis or forecast (docs/ARCHITECTURE.md): renamed,
converted to SI, oriented (levels bottom to top, the rest ascending, lon in [-180, 180)),
lazily in dask chunks of about :data:`CHUNK_BYTES`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import dask
import numpy as np
import pandas as pd
import xarray as xr

from pipeline.errors import DataError
from pipeline.io.conventions import (
    CANONICAL_ATTRS,
    QUANTITY,
    REQUIRED,
    VARIABLE_MAP,
    si_scale,
    units_error,
)
from pipeline.io.formats import KINDS_READ, format_name
from pipeline.io.products import synthetic_flag
from pipeline.io.recognise import (
    axis_of,
    coord_attr,
    datetimes,
    find_variable,
    level_pa,
    monotonic_order,
    require_variables,
    step_timedelta,
    units_of,
)
from pipeline.io.soundings.detect import KINDS as SOUNDING_KINDS

CHUNK_BYTES = 4 * 2**20
"""Target size of one dask chunk along the time (init) axis, in the dtype xarray decodes to
(float64 for packed int16) [bytes]: three forecast runs or a few weeks of analyses of the
default world, so that the decoded-chunk cache of :mod:`pipeline.atmosphere.snapshots`
holds what the blocks in flight need. Each chunk costs about 1 ms of Python (xarray, dask)
besides its decoding: on the 24-hour window, 4 MiB decodes 963 chunks where 2 MiB decoded
2384 (the same data), build-db 13.3 -> 11.6 s, optimize 34.5-35.2 -> 32.5-33.0 s; 8 MiB
chunks overflow the cache (twice the data decoded)."""


def _squeeze_extra(var: xr.DataArray, dim: str, name: str, path: Path) -> xr.DataArray:
    """Remove a dim the canonical layout has no place for (ERA5T expver, one member)."""
    if dim == "expver":  # ERA5 final (1) and ERA5T (5) are complementary: take the valid one
        merged = var.isel(expver=0)
        for i in range(1, var.sizes[dim]):
            merged = merged.fillna(var.isel(expver=i))
        return merged
    if var.sizes[dim] == 1:
        return var.isel({dim: 0})
    raise DataError(
        f"{path}: variable '{name}' has dimension '{dim}' of size {var.sizes[dim]}; "
        "expected only time (or init and step), level, latitude and longitude"
    )


def _chunk_len(var: xr.DataArray, dim: str | None) -> int:
    if dim is None:
        return 1
    per_step = var.dtype.itemsize * int(np.prod([n for d, n in var.sizes.items() if d != dim]))
    return int(max(1, min(var.sizes[dim], CHUNK_BYTES // max(per_step, 1))))


def canonicalize(
    raw: xr.Dataset, path: Path, kind: str | None = None, require: Sequence[str] = REQUIRED
) -> tuple[str, xr.Dataset]:
    """Rename, convert and orient one raw dataset (lazily); kind 'analysis' or 'forecast'.

    ``kind=None`` decides from the file: a step axis (a dim, or a scalar step that is not zero)
    makes it a forecast. Variables of ``require`` must be present.
    """
    raw_names = {name: find_variable(raw, name, path) for name in VARIABLE_MAP}
    found = {n: k for n, k in raw_names.items() if k is not None}
    if not found:
        raise DataError(
            f"{path}: a well-formed {format_name(path)} file of a kind not read here: none of "
            f"u, v, t, z/zg among its variables {sorted(str(k) for k in raw.variables)}; "
            f"{KINDS_READ}"
        )
    require_variables(path, require, list(found), list(raw.data_vars))

    # Axes of the data variables; scalar coordinates count for time/init/step.
    first = raw[next(iter(found.values()))]
    axes: dict[str, str] = {}
    for dim in first.dims:
        axis = axis_of(raw, str(dim))
        if axis is not None and axis not in axes:
            axes[axis] = str(dim)
    scalars = {
        axis_of(raw, str(k)): str(k)
        for k, c in raw.variables.items()  # netCDF scalars without `coordinates` are data vars
        if c.ndim == 0 and axis_of(raw, str(k)) in ("time", "init", "step")
    }
    if "level" in axes and not {"lat", "lon"} <= set(axes):
        positions = [str(k) for k in raw.variables if axis_of(raw, str(k)) in ("lat", "lon")]
        if positions:
            raise DataError(
                f"{path}: a point profile (positions {positions} without a lat x lon grid; "
                f"dims {tuple(first.dims)}): gridded analyses and forecasts need u, v, t, z on "
                f"a grid of at least 2 x 2 points; a sounding needs one of: {SOUNDING_KINDS}"
            )
    for axis in ("lat", "lon", "level"):
        if axis not in axes:
            raise DataError(
                f"{path}: variable '{first.name}' has no {axis} dimension; dims {tuple(first.dims)}"
            )
    time_dim, init_dim, step_dim = axes.get("time"), axes.get("init"), axes.get("step")
    if init_dim is None and time_dim is not None and step_dim is not None:
        init_dim, time_dim = time_dim, None  # (time, step) without CF names: time is the init
    step_name = step_dim or scalars.get("step")
    init_name = init_dim or scalars.get("init")
    if init_name is None and step_dim is not None and time_dim is None:
        init_name = scalars.get("time")  # one run: a scalar time beside a step dim
    step_values = (
        None
        if step_name is None
        else step_timedelta(
            raw[step_name].values, coord_attr(raw, step_name, "units"), step_name, path
        )
    )
    if kind is None:
        is_fc = step_dim is not None or (step_values is not None and bool(np.any(step_values)))
        kind = "forecast" if is_fc else "analysis"

    # Coordinates in canonical units, in the file's order.
    coords: dict[str, np.ndarray] = {
        "level": level_pa(raw, axes["level"], path),
        "lat": np.asarray(raw[axes["lat"]].values, dtype="float64"),
        "lon": np.asarray(raw[axes["lon"]].values, dtype="float64"),
    }
    rename = {axes["level"]: "level", axes["lat"]: "lat", axes["lon"]: "lon"}
    if kind == "analysis":
        lead_dim = time_dim or init_dim
        base = lead_dim or scalars.get("time") or init_name
        if base is None:
            raise DataError(f"{path}: no time coordinate found (expected time or valid_time)")
        times = datetimes(raw, base, path).reshape(-1)
        if base == init_name and step_values is not None and step_values.size == 1:
            times = times + step_values.reshape(())  # cfgrib analysis: valid = time + step
        if lead_dim:
            rename[lead_dim] = "time"
        coords["time"] = times
        lead: tuple[str, ...] = ("time",)
    else:
        if init_name is None:
            raise DataError(
                f"{path}: forecast without an init time (expected init_time, time "
                "or forecast_reference_time)"
            )
        if step_values is None:
            raise DataError(f"{path}: forecast without a step coordinate (expected step)")
        coords["init"] = datetimes(raw, init_name, path).reshape(-1)
        coords["step"] = step_values.reshape(-1)
        rename |= {d: c for d, c in ((init_dim, "init"), (step_dim, "step")) if d}
        lead = ("init", "step")
    expand = [c for c in lead if c not in rename.values()]

    # Data variables: drop extra dims, convert units, rename dims.
    data = {}
    for name, rawname in found.items():
        var = raw[rawname]
        for dim in [d for d in var.dims if d not in rename]:
            var = _squeeze_extra(var, str(dim), rawname, path)
        if set(var.dims) != set(rename):
            raise DataError(
                f"{path}: variable '{rawname}' has dims {tuple(var.dims)}; expected "
                f"{tuple(rename)} like '{first.name}'"
            )
        units = units_of(var)
        scale = None if units is None else si_scale(QUANTITY[name], units)
        if scale is None:
            raise DataError(
                units_error(f"{path}: variable '{rawname}' ({name})", QUANTITY[name], units)
            )
        time_axis = next((str(d) for d in var.dims if rename[str(d)] in ("time", "init")), None)
        var = var.chunk({time_axis: _chunk_len(var, time_axis)} if time_axis else {})
        if scale != (1.0, 0.0):
            var = var * scale[0] + scale[1]
        var = var.drop_vars(list(var.coords)).rename(rename)
        for dim in expand:
            var = var.expand_dims(dim)
        var.attrs = CANONICAL_ATTRS[name] | {"source_variable": rawname, "source_units": units}
        data[name] = var.transpose(*lead, "level", "lat", "lon")
    ds = xr.Dataset(data).assign_coords({k: (k, v) for k, v in coords.items()})

    # Orientation: every axis strictly monotonic; levels bottom to top, the rest ascending.
    what = {
        "time": "time",
        "init": "init time",
        "step": "step",
        "level": "level",
        "lat": "latitude",
        "lon": "longitude",
    }
    raw_name = {c: d for d, c in rename.items()}
    for dim in map(str, ds.dims):
        direction = monotonic_order(ds[dim].values, raw_name.get(dim, dim), path, what[dim])
        if direction != (-1 if dim == "level" else 1):
            ds = ds.isel({dim: slice(None, None, -1)})
    ds = _wrap_longitude(ds)
    ds["level"].attrs = {"units": "Pa", "standard_name": "air_pressure", "positive": "down"}
    ds["lat"].attrs = {"units": "degrees_north", "standard_name": "latitude"}
    ds["lon"].attrs = {"units": "degrees_east", "standard_name": "longitude"}
    if kind == "forecast":
        ds = ds.assign_coords(valid_time=ds["init"] + ds["step"])
    ds.attrs = _global_attrs(raw)
    return kind, ds


def _wrap_longitude(ds: xr.Dataset) -> xr.Dataset:
    """Longitudes into [-180, 180), ascending; a repeated 360 column of a global grid dropped."""
    lon = ds["lon"].values
    wrapped = (lon + 180.0) % 360.0 - 180.0
    keep = ~pd.Index(np.round(wrapped, 6)).duplicated()
    if not keep.all():
        ds, wrapped = ds.isel(lon=np.flatnonzero(keep)), wrapped[keep]
    ds = ds.assign_coords(lon=wrapped)
    if np.any(np.diff(wrapped) <= 0):
        ds = ds.isel(lon=np.argsort(wrapped, kind="stable"))
    return ds


def _global_attrs(raw: xr.Dataset) -> dict:
    """The file's global attributes, with ``synthetic`` normalised to 1 when it is truthy."""
    attrs = dict(raw.attrs)
    if synthetic_flag(attrs.pop("synthetic", 0)):
        attrs["synthetic"] = 1
    return attrs


def check_values(ds: xr.Dataset, path: str | Path) -> None:
    """Read every value once (chunk by chunk): DataError on NaN holes or unreadable data."""
    lead = "time" if "time" in ds.dims else "init"
    counts = {
        name: var.isnull().sum(dim=[d for d in var.dims if d != lead])
        for name, var in ds.data_vars.items()
    }
    try:
        (computed,) = dask.compute(counts)
    except Exception as err:
        raise DataError(
            f"{path}: cannot read the data values (truncated or corrupt file?): "
            f"{type(err).__name__}: {err}"
        ) from None
    for name, count in computed.items():
        bad = np.flatnonzero(count.values)
        if bad.size:
            when = np.datetime_as_string(ds[lead].values[bad[0]], unit="m")
            raise DataError(
                f"{path}: variable {name}: {int(count.values.sum())} NaN values "
                f"(holes), first at {lead} {when}; expected complete fields"
            )
