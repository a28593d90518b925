"""Recognising the canonical variables (u, v, t, zg) and the axes of a raw dataset."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from pipeline.errors import DataError
from pipeline.io.conventions import (
    DESCRIPTIONS,
    INIT_NAMES,
    LAT_NAMES,
    LAT_UNITS,
    LEVEL_NAMES,
    LON_NAMES,
    LON_UNITS,
    STANDARD_NAMES,
    STEP_NAMES,
    TIME_NAMES,
    VARIABLE_MAP,
    norm_units,
    si_scale,
    units_error,
)


def units_of(var: xr.DataArray) -> str | None:
    """The ``units`` attribute of a variable (or of its encoding), None if it has none."""
    units = var.attrs.get("units", var.encoding.get("units"))
    return None if units is None else str(units)


def canonical_of(name: str, standard_name: str) -> str | None:
    """The canonical name (u, v, t, zg) of a raw variable name or CF standard name, or None."""
    lname = name.lower()
    for canonical in VARIABLE_MAP:
        if lname in VARIABLE_MAP[canonical] or standard_name in STANDARD_NAMES[canonical]:
            return canonical
    return None


def find_variable(raw: xr.Dataset, name: str, path: Path) -> str | None:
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


def require_variables(source, require: Sequence[str], present: list, have: list) -> None:
    """DataError naming what is missing and what the data contains (pvlib style)."""
    missing = [n for n in require if n not in present]
    if missing:
        wanted = ", ".join(f"{n} ({DESCRIPTIONS[n]})" for n in missing)
        raise DataError(
            f"{source}: missing variable {wanted}; data contains {sorted(str(k) for k in have)}"
        )


def coord_attr(raw: xr.Dataset, name: str, key: str) -> str:
    if name not in raw.variables:
        return ""
    var = raw[name]
    value = (
        var.attrs.get(key, var.encoding.get(key, "")) if key == "units" else var.attrs.get(key, "")
    )
    return str(value)


def axis_of(raw: xr.Dataset, name: str) -> str | None:
    """Which axis the coordinate ``name`` is: 'lat', 'lon', 'level', 'init', 'step', 'time'."""
    lname = name.lower()
    sn = coord_attr(raw, name, "standard_name").lower()
    units = norm_units(coord_attr(raw, name, "units"))
    pressure = si_scale("pressure", coord_attr(raw, name, "units")) is not None
    dtype = raw[name].dtype if name in raw.variables else None
    if sn == "latitude" or units in LAT_UNITS or lname in LAT_NAMES:
        return "lat"
    if sn == "longitude" or units in LON_UNITS or lname in LON_NAMES:
        return "lon"
    if sn == "forecast_period" or lname in STEP_NAMES or (dtype is not None and dtype.kind == "m"):
        return "step"
    if sn == "forecast_reference_time" or lname in INIT_NAMES:
        return "init"
    if sn == "air_pressure" or pressure or lname in LEVEL_NAMES or lname.startswith("isobaric"):
        return "level"
    if sn == "time" or lname in TIME_NAMES or (dtype is not None and dtype.kind == "M"):
        return "time"
    return None


def level_pa(raw: xr.Dataset, dim: str, path: Path) -> np.ndarray:
    """Pressure of the level axis ``dim`` [Pa]; from another air_pressure coordinate if needed."""
    names = [dim] + [
        str(k)
        for k, c in raw.coords.items()
        if k != dim and c.dims == (dim,) and axis_of(raw, str(k)) == "level"
    ]
    for name in names:
        scale = si_scale("pressure", coord_attr(raw, name, "units"))
        if name in raw.variables and scale is not None:
            return np.asarray(raw[name].values, dtype="float64") * scale[0]
    units = coord_attr(raw, dim, "units") or "none"
    raise DataError(units_error(f"{path}: level coordinate '{dim}'", "pressure", units))


def step_timedelta(values: np.ndarray, units: str, name: str, path: Path) -> np.ndarray:
    """Forecast steps as timedelta64[ns] from timedeltas or numbers with units like 'hours'."""
    values = np.asarray(values)
    if values.dtype.kind == "m":
        return values.astype("timedelta64[ns]")
    scale = si_scale("time", str(units).split(" since ")[0])
    if scale is None:
        raise DataError(units_error(f"{path}: step coordinate '{name}'", "time", units))
    seconds = values.astype("float64") * scale[0]
    return np.round(seconds * 1e9).astype("timedelta64[ns]")


def datetimes(raw: xr.Dataset, name: str, path: Path) -> np.ndarray:
    values = np.asarray(raw[name].values)
    if values.dtype.kind != "M":
        raise DataError(
            f"{path}: time coordinate '{name}': cannot decode times from units "
            f"{coord_attr(raw, name, 'units')!r}; expected '<unit> since <date>'"
        )
    return values.astype("datetime64[ns]")


def monotonic_order(values: np.ndarray, name: str, path: Path, what: str) -> int:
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
