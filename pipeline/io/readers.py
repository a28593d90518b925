"""Readers: real netCDF/GRIB analyses and forecasts into the canonical datasets (DESIGN 4.3).

This module is the boundary where raw names and units exist. Everything it returns uses the
canonical layout of docs/ARCHITECTURE.md:

- analysis: dims ``(time, level, lat, lon)``; ``time`` datetime64[ns] ascending; ``level``
  pressure [Pa] from high to low (bottom to top); ``lat`` ascending [deg]; ``lon`` ascending
  in [-180, 180) [deg]; variables ``u``, ``v`` [m s-1], ``t`` [K], ``zg`` geopotential
  height [m] (= geopotential / g0).
- forecast: dims ``(init, step, level, lat, lon)``, ``init`` datetime64[ns], ``step``
  timedelta64[ns], coordinate ``valid_time (init, step)``; same variables.

Variables are recognised by name (:data:`~pipeline.io.conventions.VARIABLE_MAP`,
case-insensitive) or by their CF ``standard_name`` / cfgrib ``GRIB_cfName``; coordinates by
``standard_name``/``units`` first and by name second; units are converted with the
:data:`~pipeline.io.conventions.UNITS` table (pvlib style). Every problem is
one :class:`~pipeline.errors.DataError` naming the file and the variable.

Data stay lazy: each file is opened with dask chunks of about :data:`CHUNK_BYTES` along the
time (or init) axis, and many files are concatenated/merged by coordinates without loading them.
The value check (``check_values=True``: NaN holes, unreadable/truncated data) streams once
through the data chunk by chunk.
"""

from __future__ import annotations

import contextlib
import functools
import glob as globlib
import threading
from collections.abc import Iterable, Sequence
from pathlib import Path

import dask
import numpy as np
import pandas as pd
import xarray as xr

from pipeline.errors import DataError
from pipeline.io.conventions import (
    CANONICAL_ATTRS,
    DESCRIPTIONS,
    INIT_NAMES,
    LAT_NAMES,
    LAT_UNITS,
    LEVEL_NAMES,
    LON_NAMES,
    LON_UNITS,
    QUANTITY,
    REQUIRED,
    STANDARD_NAMES,
    STEP_NAMES,
    STEP_UNITS,
    TIME_NAMES,
    UNITS,
    VARIABLE_MAP,
    norm_units,
)
from pipeline.io.products import synthetic_flag
from pipeline.io.soundings.detect import KINDS as SOUNDING_KINDS

CHUNK_BYTES = 64 * 2**20
"""Target size of one dask chunk along the time (init) axis [bytes]."""


def _units_of(var: xr.DataArray) -> str | None:
    units = var.attrs.get("units", var.encoding.get("units"))
    return None if units is None else str(units)


# ---------------------------------------------------------------------------------------------
# Opening one raw file


def _file_format(path: Path) -> str:
    """'netcdf' or 'grib' from the file's first bytes; DataError for anything else."""
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    with open(path, "rb") as fh:
        head = fh.read(1024)
    if head[:4] in (b"CDF\x01", b"CDF\x02", b"CDF\x05") or head[:8] == b"\x89HDF\r\n\x1a\n":
        return "netcdf"
    if b"GRIB" in head:
        return "grib"
    what = "an empty file" if not head else "neither netCDF (CDF/HDF5 header) nor GRIB"
    raise DataError(f"{path}: not a netCDF or GRIB file ({what})")


FORMAT_NAMES = {
    b"CDF\x01": "netCDF-3 (classic)",
    b"CDF\x02": "netCDF-3 (64-bit offset)",
    b"CDF\x05": "netCDF-3 (64-bit data)",
    b"\x89HDF": "netCDF-4 (HDF5)",
}


def format_name(path: Path) -> str:
    """What the file is, from its first bytes: 'netCDF-3 (classic)', 'netCDF-4 (HDF5)',
    'GRIB2', ...; 'unknown' for anything else."""
    with open(path, "rb") as fh:
        head = fh.read(1024)
    if head[:4] in FORMAT_NAMES:
        return FORMAT_NAMES[head[:4]]
    at = head.find(b"GRIB")
    return f"GRIB{head[at + 7]}" if at >= 0 and len(head) > at + 7 else "unknown"


KINDS_READ = (
    "the readers read gridded analyses and forecasts (u, v, t and z or gh on pressure levels, "
    f"in netCDF or GRIB) and radiosonde files ({SOUNDING_KINDS})"
)
"""Every kind of file the package reads, for messages about files of other kinds."""


def _check_netcdf3_size(path: Path) -> None:
    """DataError if a classic (CDF-1/2) file is shorter than its header says.

    netCDF-C reads the missing tail of a truncated classic file as zeros without an error;
    scipy's reader maps each variable onto the file and fails when it does not fit.
    """
    with open(path, "rb") as fh:
        if fh.read(4) not in (b"CDF\x01", b"CDF\x02"):
            return
    from scipy.io import netcdf_file

    try:
        with netcdf_file(path, mmap=True, maskandscale=False):
            pass
    except Exception as err:
        raise DataError(
            f"{path}: truncated or corrupt netCDF-3 file (the data do not fit "
            f"the size its header declares: {err})"
        ) from None


GRIB_FILTER = {"typeOfLevel": "isobaricInhPa"}
"""The GRIB messages read: pressure levels only."""


NETCDF_CHUNK_CACHE_BYTES = 256 * 2**10
"""Chunk cache of each variable of the netCDF files we read [bytes] (netCDF-C: 64 MiB)."""


@contextlib.contextmanager
def _small_netcdf_chunk_cache():
    """Files opened inside get a small chunk cache per variable; writers keep the default.

    Each open variable keeps up to 64 MiB of decompressed chunks by default and the files stay
    open (xarray's file cache), so the memory grew with the number of files read (0.4 GB
    for the default world's 18). dask reads whole chunks once per block: a cache does not help.
    """
    import netCDF4

    size, nelems, preemption = netCDF4.get_chunk_cache()
    netCDF4.set_chunk_cache(min(size, NETCDF_CHUNK_CACHE_BYTES), nelems, preemption)
    try:
        yield
    finally:
        netCDF4.set_chunk_cache(size, nelems, preemption)


def _open_raw(path: Path) -> xr.Dataset:
    """Open one file lazily (no dask yet) with times decoded and timedeltas left numeric."""
    fmt = _file_format(path)
    kwargs: dict = {"decode_timedelta": False, "cache": False}
    try:
        if fmt == "grib":
            return _open_grib(path, kwargs)
        _check_netcdf3_size(path)
        with _small_netcdf_chunk_cache():
            try:
                return xr.open_dataset(path, engine="netcdf4", **kwargs)
            except ValueError:  # times it cannot decode: open undecoded to say what it is
                return xr.open_dataset(path, engine="netcdf4", decode_times=False, **kwargs)
    except DataError:
        raise
    except Exception as err:  # netCDF-C, HDF5 and ecCodes raise assorted types
        raise DataError(
            f"{path}: cannot open ({fmt}, truncated or corrupt?): {type(err).__name__}: {err}"
        ) from None


def _open_grib(path: Path, kwargs: dict) -> xr.Dataset:
    """The pressure-level messages of a GRIB file as one dataset: every variable, each on the
    levels (and steps, times) all recognised variables share; ``attrs["dropped"]`` says what
    was left out (cfgrib alone keeps the first variable's levels and skips the others)."""
    try:
        import cfgrib
    except ImportError:
        raise DataError(
            f"{path}: GRIB files need cfgrib and eccodes: install the `grib` extra "
            "(pip install 'balloon-pipeline[grib]')"
        ) from None
    backend = {"indexpath": "", "filter_by_keys": GRIB_FILTER, "errors": "raise"}
    try:
        parts = cfgrib.open_datasets(str(path), backend_kwargs=backend, **kwargs)
    except KeyError:  # cfgrib's index has no paramId when no message passes the filter
        parts = []
    if not parts:
        raise DataError(
            f"{path}: a well-formed {format_name(path)} file of a kind not read here: no "
            f"messages on pressure levels (isobaricInhPa); it holds {_grib_inventory(path)}; "
            f"{KINDS_READ}"
        )
    if len(parts) == 1:
        return parts[0]
    used = [ds for ds in parts if any(_canonical_name(ds[k]) for k in ds.data_vars)] or parts
    dims = sorted({str(d) for ds in used for d in ds.dims if d in ds.coords})
    shared: dict[str, np.ndarray] = {}
    notes = []
    for dim in dims:
        having = [ds for ds in used if dim in ds.dims]
        values = functools.reduce(np.intersect1d, [ds[dim].values for ds in having])
        union = functools.reduce(np.union1d, [ds[dim].values for ds in having])
        if values.size < union.size:
            shared[dim] = values
            lost_values = np.setdiff1d(union, values)[:: -1 if dim == "isobaricInhPa" else 1]
            lost = ", ".join(_coord_text(v) for v in lost_values)
            what = f"levels {lost} hPa" if dim == "isobaricInhPa" else f"{dim} {lost}"
            short = sorted(
                str(k) for ds in having if ds.sizes[dim] > values.size for k in ds.data_vars
            )
            notes.append(f"{what} dropped (only {', '.join(short)} have them)")
        if values.size == 0:
            raise DataError(
                f"{path}: the variables {sorted(str(k) for ds in having for k in ds.data_vars)} "
                f"share no {dim} values; expected common pressure levels"
            )
    merged = xr.merge(
        [ds.sel({d: v for d, v in shared.items() if d in ds.dims}) for ds in used],
        join="exact",
        compat="override",
        combine_attrs="drop_conflicts",
    )
    merged.attrs["dropped"] = "; ".join(notes)
    return merged


def _grib_inventory(path: Path, most: int = 12) -> list[str]:
    """'shortName on typeOfLevel' of the GRIB messages of ``path`` (distinct, at most
    ``most``), read with ecCodes."""
    import eccodes

    found: list[str] = []
    with open(path, "rb") as fh:
        while len(found) < most and (handle := eccodes.codes_grib_new_from_file(fh)) is not None:
            try:
                text = (
                    f"{eccodes.codes_get(handle, 'shortName')} on "
                    f"{eccodes.codes_get(handle, 'typeOfLevel')}"
                )
            finally:
                eccodes.codes_release(handle)
            if text not in found:
                found.append(text)
    return found


def _coord_text(value) -> str:
    """One coordinate value as text: levels in hPa, steps in hours."""
    if np.issubdtype(np.asarray(value).dtype, np.timedelta64):
        return f"{value / np.timedelta64(1, 'h'):g} h"
    if np.issubdtype(np.asarray(value).dtype, np.datetime64):
        return np.datetime_as_string(value, unit="m")
    return f"{value:g}"


# ---------------------------------------------------------------------------------------------
# Recognising variables and axes


def _canonical_name(var: xr.DataArray) -> str | None:
    """The canonical name (u, v, t, zg) of a raw variable, by name or CF standard name."""
    lname = str(var.name).lower()
    cf = str(var.attrs.get("standard_name", var.attrs.get("GRIB_cfName", "")))
    for name in VARIABLE_MAP:
        if lname in VARIABLE_MAP[name] or cf in STANDARD_NAMES[name]:
            return name
    return None


def _find_variable(raw: xr.Dataset, name: str, path: Path) -> str | None:
    """Raw name of canonical variable ``name`` (by name first, then by CF standard name)."""
    candidates = [k for k in raw.data_vars if raw[k].ndim >= 2]
    for alias in VARIABLE_MAP[name]:
        for k in candidates:
            if str(k).lower() == alias:
                return str(k)
    found = [
        str(k)
        for k in candidates
        if str(raw[k].attrs.get("standard_name", raw[k].attrs.get("GRIB_cfName", "")))
        in STANDARD_NAMES[name]
    ]
    if len(found) > 1:
        raise DataError(
            f"{path}: variables {found} all look like {name} ({DESCRIPTIONS[name]}); expected one"
        )
    return found[0] if found else None


def _require(source, require: Sequence[str], present: list, have: list) -> None:
    """DataError naming what is missing and what the data contains (pvlib style)."""
    missing = [n for n in require if n not in present]
    if missing:
        wanted = ", ".join(f"{n} ({DESCRIPTIONS[n]})" for n in missing)
        raise DataError(
            f"{source}: missing variable {wanted}; data contains {sorted(str(k) for k in have)}"
        )


def _coord_attr(raw: xr.Dataset, name: str, key: str) -> str:
    if name not in raw.variables:
        return ""
    var = raw[name]
    value = (
        var.attrs.get(key, var.encoding.get(key, "")) if key == "units" else var.attrs.get(key, "")
    )
    return str(value)


def _axis_of(raw: xr.Dataset, name: str) -> str | None:
    """Which axis the coordinate ``name`` is: 'lat', 'lon', 'level', 'init', 'step', 'time'."""
    lname = name.lower()
    sn = _coord_attr(raw, name, "standard_name").lower()
    units = norm_units(_coord_attr(raw, name, "units"))
    dtype = raw[name].dtype if name in raw.variables else None
    if sn == "latitude" or units in LAT_UNITS or lname in LAT_NAMES:
        return "lat"
    if sn == "longitude" or units in LON_UNITS or lname in LON_NAMES:
        return "lon"
    if sn == "forecast_period" or lname in STEP_NAMES or (dtype is not None and dtype.kind == "m"):
        return "step"
    if sn == "forecast_reference_time" or lname in INIT_NAMES:
        return "init"
    if (
        sn == "air_pressure"
        or units in UNITS["pressure"]
        or lname in LEVEL_NAMES
        or lname.startswith("isobaric")
    ):
        return "level"
    if sn == "time" or lname in TIME_NAMES or (dtype is not None and dtype.kind == "M"):
        return "time"
    return None


def _level_pa(raw: xr.Dataset, dim: str, path: Path) -> np.ndarray:
    """Pressure of the level axis ``dim`` [Pa]; from another air_pressure coordinate if needed."""
    names = [dim] + [
        str(k)
        for k, c in raw.coords.items()
        if k != dim and c.dims == (dim,) and _axis_of(raw, str(k)) == "level"
    ]
    for name in names:
        if name not in raw.variables:
            continue
        units = norm_units(_coord_attr(raw, name, "units"))
        if units in UNITS["pressure"]:
            scale, _ = UNITS["pressure"][units]
            return np.asarray(raw[name].values, dtype="float64") * scale
    units = _coord_attr(raw, dim, "units") or "none"
    raise DataError(
        f"{path}: level coordinate '{dim}': unknown units {units!r}; expected "
        f"pressure in one of {sorted(UNITS['pressure'])}"
    )


def _step_timedelta(values: np.ndarray, units: str, name: str, path: Path) -> np.ndarray:
    """Forecast steps as timedelta64[ns] from timedeltas or numbers with units like 'hours'."""
    values = np.asarray(values)
    if values.dtype.kind == "m":
        return values.astype("timedelta64[ns]")
    unit = STEP_UNITS.get(norm_units(units).split(" since ")[0])
    if unit is None:
        raise DataError(
            f"{path}: step coordinate '{name}': unknown units {units!r}; expected "
            f"one of {sorted(set(STEP_UNITS))}"
        )
    flat = pd.to_timedelta(values.astype("float64").reshape(-1), unit=unit)
    return flat.to_numpy("timedelta64[ns]").reshape(values.shape)


def _datetimes(raw: xr.Dataset, name: str, path: Path) -> np.ndarray:
    values = np.asarray(raw[name].values)
    if values.dtype.kind != "M":
        raise DataError(
            f"{path}: time coordinate '{name}': cannot decode times from units "
            f"{_coord_attr(raw, name, 'units')!r}; expected '<unit> since <date>'"
        )
    return values.astype("datetime64[ns]")


def _monotonic_order(values: np.ndarray, name: str, path: Path, what: str) -> int:
    """+1 if strictly increasing, -1 if strictly decreasing; DataError otherwise."""
    if values.size < 2:
        return 1
    diff = np.diff(values)
    zero = np.zeros((), dtype=diff.dtype)
    if (diff > zero).all():
        return 1
    if (diff < zero).all():
        return -1
    dup = pd.Index(values)[pd.Index(values).duplicated()]
    if len(dup):
        raise DataError(f"{path}: {what} '{name}' has duplicated values {list(dup[:3])}")
    raise DataError(f"{path}: {what} '{name}' is not monotonic: {values[:8]}...")


# ---------------------------------------------------------------------------------------------
# One file -> canonical dataset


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
    found = {n: k for n in VARIABLE_MAP if (k := _find_variable(raw, n, path)) is not None}
    if not found:
        raise DataError(
            f"{path}: a well-formed {format_name(path)} file of a kind not read here: none of "
            f"u, v, t, z/zg among its variables {sorted(str(k) for k in raw.variables)}; "
            f"{KINDS_READ}"
        )
    _require(path, require, list(found), list(raw.data_vars))

    # Axes of the data variables; scalar coordinates count for time/init/step.
    first = raw[next(iter(found.values()))]
    axes: dict[str, str] = {}
    for dim in first.dims:
        axis = _axis_of(raw, str(dim))
        if axis is not None and axis not in axes:
            axes[axis] = str(dim)
    scalars = {
        _axis_of(raw, str(k)): str(k)
        for k, c in raw.variables.items()  # netCDF scalars without `coordinates` are data vars
        if c.ndim == 0 and _axis_of(raw, str(k)) in ("time", "init", "step")
    }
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
        else _step_timedelta(
            raw[step_name].values, _coord_attr(raw, step_name, "units"), step_name, path
        )
    )
    if kind is None:
        is_fc = step_dim is not None or (step_values is not None and bool(np.any(step_values)))
        kind = "forecast" if is_fc else "analysis"

    # Coordinates in canonical units, in the file's order.
    coords: dict[str, np.ndarray] = {
        "level": _level_pa(raw, axes["level"], path),
        "lat": np.asarray(raw[axes["lat"]].values, dtype="float64"),
        "lon": np.asarray(raw[axes["lon"]].values, dtype="float64"),
    }
    rename = {axes["level"]: "level", axes["lat"]: "lat", axes["lon"]: "lon"}
    if kind == "analysis":
        lead_dim = time_dim or init_dim
        base = lead_dim or scalars.get("time") or init_name
        if base is None:
            raise DataError(f"{path}: no time coordinate found (expected time or valid_time)")
        times = _datetimes(raw, base, path).reshape(-1)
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
        coords["init"] = _datetimes(raw, init_name, path).reshape(-1)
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
        units = _units_of(var)
        table = UNITS[QUANTITY[name]]
        if units is None or norm_units(units) not in table:
            raise DataError(
                f"{path}: variable '{rawname}' ({name}): unknown units {units!r}; "
                f"expected one of {sorted(table)}"
            )
        time_axis = next((str(d) for d in var.dims if rename[str(d)] in ("time", "init")), None)
        var = var.chunk({time_axis: _chunk_len(var, time_axis)} if time_axis else {})
        scale, offset = table[norm_units(units)]
        if scale != 1.0 or offset != 0.0:
            var = var * scale + offset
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
        direction = _monotonic_order(ds[dim].values, raw_name.get(dim, dim), path, what[dim])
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


# ---------------------------------------------------------------------------------------------
# Public readers


def expand_paths(paths_or_glob: str | Path | Iterable[str | Path]) -> list[Path]:
    """Files named by a path, a glob, or a list of them (sorted, no duplicates)."""
    items = [paths_or_glob] if isinstance(paths_or_glob, str | Path) else list(paths_or_glob)
    paths: list[Path] = []
    for item in items:
        text = str(item)
        if any(ch in text for ch in "*?["):
            matches = sorted(globlib.glob(text, recursive=True))
            if not matches:
                raise DataError(f"{text}: no files match this glob")
            paths += [Path(m) for m in matches]
        else:
            paths.append(Path(text))
    if not paths:
        raise DataError("no input files given")
    return list(dict.fromkeys(paths))


def open_one(
    path: str | Path,
    kind: str | None = None,
    *,
    require: Sequence[str] = REQUIRED,
    check: bool = True,
) -> tuple[str, xr.Dataset]:
    """One file -> (kind, canonical dataset), lazily; ``check`` reads the values once."""
    path = Path(path)
    raw = _open_raw(path)
    kind, ds = canonicalize(raw, path, kind, require)
    if check:
        check_values(ds, path)
    return kind, ds


def open_dataset_any(
    path: str | Path, *, require: Sequence[str] = REQUIRED, check: bool = True
) -> tuple[str, xr.Dataset]:
    """One file -> ("analysis" | "forecast", canonical dataset); the kind comes from the file."""
    return open_one(path, None, require=require, check=check)


def _combine(parts: list[tuple[Path, xr.Dataset]], lead: str, source: str) -> xr.Dataset:
    """Concatenate files along ``lead`` (time or init) and merge files of other variables."""
    synthetic = {bool(ds.attrs.get("synthetic")) for _, ds in parts}
    if len(synthetic) > 1:
        real = [str(p) for p, ds in parts if not ds.attrs.get("synthetic")][:3]
        raise DataError(f"{source}: mixes synthetic and real files (real: {real})")
    groups: dict[frozenset, list[tuple[Path, xr.Dataset]]] = {}
    for path, ds in parts:
        groups.setdefault(frozenset(ds.data_vars), []).append((path, ds))
    merged = []
    for group in groups.values():
        group.sort(key=lambda item: item[1][lead].values[0])
        seen: dict = {}
        for path, ds in group:
            for value in ds[lead].values:
                if value in seen:
                    raise DataError(f"{path}: duplicated {lead} {value} (also in {seen[value]})")
                seen[value] = path
        datasets = [ds for _, ds in group]
        if lead == "init":
            steps = np.unique(np.concatenate([ds["step"].values for ds in datasets]))
            datasets = [ds.reindex(step=steps) for ds in datasets]
        try:
            merged.append(
                xr.concat(
                    datasets,
                    dim=lead,
                    join="exact",
                    data_vars="minimal",
                    coords="minimal",
                    combine_attrs="drop_conflicts",
                )
                if len(datasets) > 1
                else datasets[0]
            )
        except ValueError as err:
            raise DataError(
                f"{source}: files {[str(p) for p, _ in group[:2]]}... have different "
                f"grids or levels: {err}"
            ) from None
    try:
        out = xr.merge(merged, join="exact", combine_attrs="drop_conflicts")
    except ValueError as err:
        raise DataError(
            f"{source}: files holding different variables have different {lead}s or grids: {err}"
        ) from None
    if lead == "init":
        out = out.assign_coords(valid_time=out["init"] + out["step"])
    return out


def _open_many(paths_or_glob, kind: str, require: Sequence[str], check: bool) -> xr.Dataset:
    paths = expand_paths(paths_or_glob)
    source = str(paths_or_glob) if isinstance(paths_or_glob, str | Path) else str(paths[0])
    parts = []
    for path in paths:
        file_kind, ds = open_one(path, None, require=(), check=False)
        if file_kind != kind:
            if kind == "forecast" and file_kind == "analysis" and "time" in ds.dims:
                raise DataError(
                    f"{path}: is an analysis (no forecast step axis); expected a "
                    "forecast with init and step dims"
                )
            if kind == "analysis":
                raise DataError(
                    f"{path}: is a forecast (init and step dims); expected an "
                    "analysis with a time dim"
                )
            _, ds = open_one(path, kind, require=(), check=False)
        if check:
            check_values(ds, path)
        parts.append((path, ds))
    ds = _combine(parts, "time" if kind == "analysis" else "init", source)
    _require(source, require, list(ds.data_vars), list(ds.data_vars))
    ds.attrs["source_files"] = source  # what later read errors name
    return ds


def open_analysis(
    paths_or_glob, *, require: Sequence[str] = REQUIRED, check: bool = True
) -> xr.Dataset:
    """Analyses from a path, glob or list -> canonical ``(time, level, lat, lon)`` dataset."""
    return _open_many(paths_or_glob, "analysis", require, check)


def open_forecast(
    paths_or_glob, *, require: Sequence[str] = REQUIRED, check: bool = True
) -> xr.Dataset:
    """Forecasts from a path, glob or list -> canonical ``(init, step, level, lat, lon)``."""
    return _open_many(paths_or_glob, "forecast", require, check)


@functools.lru_cache(maxsize=4)
def _open_cached(kind: str, key: tuple) -> xr.Dataset:
    opener = open_analysis if kind == "analysis" else open_forecast
    return opener([k[0] for k in key], check=False)


_OPEN_LOCK = threading.Lock()


def open_cached(kind: str, paths: Sequence[Path]) -> xr.Dataset:
    """Analyses (``kind="analysis"``) or forecasts of ``paths``, opened lazily once per process
    and per file version (path, mtime, size), without the full-read NaN check: the stages check
    each day's window instead and skip that day. One thread at a time: the netCDF library is
    not thread-safe while opening files."""
    key = tuple((str(p), Path(p).stat().st_mtime_ns, Path(p).stat().st_size) for p in paths)
    with _OPEN_LOCK:
        return _open_cached(kind, key)


def grid_spacing_deg(values: np.ndarray) -> float | None:
    """Median spacing of a coordinate [deg]; None for a single value."""
    return float(np.median(np.diff(values))) if len(values) > 1 else None


def check_region(ds: xr.Dataset, lat: float, lon: float, path: str | Path) -> None:
    """DataError unless the grid of ``ds`` contains the launch base (lat, lon) [deg]."""
    lats, lons = ds["lat"].values, ds["lon"].values
    lon_w = (float(lon) + 180.0) % 360.0 - 180.0
    step = grid_spacing_deg(lons) or 0.0
    global_lon = lons[-1] - lons[0] + step >= 360.0 - 1e-6
    inside_lon = global_lon or lons[0] <= lon_w <= lons[-1]
    if not (lats[0] <= lat <= lats[-1] and inside_lon):
        raise DataError(
            f"{path}: region lat {lats[0]:g}..{lats[-1]:g}, lon {lons[0]:g}..{lons[-1]:g} "
            f"does not contain the launch base (lat {lat:g}, lon {lon:g})"
        )


__all__ = [
    "REQUIRED",
    "UNITS",
    "VARIABLE_MAP",
    "canonicalize",
    "check_region",
    "check_values",
    "expand_paths",
    "grid_spacing_deg",
    "open_analysis",
    "open_dataset_any",
    "open_forecast",
    "open_one",
]
