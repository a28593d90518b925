"""GRIB files read with ecCodes, field by field, into one raw dataset per file.

Only the pressure-level fields of the variables the readers recognise are kept; their values
stay on disk until dask asks for them (one field a chunk). Everything else comes from each
field's own keys, never from the file name: init time (dataDate, dataTime), step (endStep),
level (isobaricInhPa or isobaricInPa), the regular lat-lon grid in either scanning direction.
Multi-field messages are split. A damaged message (cut, undecodable) is skipped and named in
``attrs["skipped"]``; a file without one usable field is a DataError.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path

import dask
import dask.array as da
import numpy as np
import xarray as xr

from pipeline.errors import DataError
from pipeline.io.formats import KINDS_READ, format_name
from pipeline.io.recognise import canonical_of

LEVEL_PA = {"isobaricInhPa": 100.0, "isobaricInPa": 1.0}
"""typeOfLevel of the pressure levels read -> Pa per unit of its ``level`` key."""

DIMS = ("time", "step", "isobaric", "latitude", "longitude")
"""Dims of every variable of the raw dataset (time is the init time)."""

MAX_LISTED = 12
"""Distinct other fields named in messages."""

_LOCK = threading.Lock()
"""One ecCodes file read at a time (its multi-field state is per file handle, not per thread)."""


@dataclass(frozen=True)
class Field:
    """One GRIB field's keys: what it is, where its message starts, which field of it."""

    name: str
    init: np.datetime64
    step: np.timedelta64
    level_pa: float
    grid: tuple
    """(first lat, last lat, Nj, first lon, last lon, Ni) [deg, points], in scanning order."""
    offset: int
    """Byte offset of the message. [bytes]"""
    index: int
    """Field number inside a multi-field message (0 for most)."""
    attrs: dict


def _get(h, key: str, default=None):
    import eccodes

    try:
        return eccodes.codes_get(h, key)
    except eccodes.KeyValueNotFoundError:
        return default


def _grid(h, where: str) -> tuple:
    """The field's lat-lon axes in the order of its values (rows j, columns i)."""
    if _get(h, "gridType") != "regular_ll" or _get(h, "jPointsAreConsecutive"):
        raise DataError(f"{where}: grid {_get(h, 'gridType')!r}; expected regular_ll (rows of i)")
    lat0, lat1 = (
        _get(h, "latitudeOfFirstGridPointInDegrees"),
        _get(h, "latitudeOfLastGridPointInDegrees"),
    )
    lon0, lon1 = (
        _get(h, "longitudeOfFirstGridPointInDegrees"),
        _get(h, "longitudeOfLastGridPointInDegrees"),
    )
    west_to_east = not _get(h, "iScansNegatively", 0)
    if west_to_east and lon1 < lon0:
        lon1 += 360.0
    elif not west_to_east and lon1 > lon0:
        lon0 += 360.0
    return (
        float(lat0),
        float(lat1),
        int(_get(h, "Nj")),
        float(lon0),
        float(lon1),
        int(_get(h, "Ni")),
    )


def _attrs(h) -> dict:
    return {
        "units": str(_get(h, "units", "")),
        "GRIB_cfName": str(_get(h, "cfName", "")),
        "long_name": str(_get(h, "name", "")),
    }


def _field(h, offset: int, index: int, where: str, attrs: dict) -> Field | None:
    """The Field of handle ``h`` if it is a recognised variable on pressure levels, else None;
    ``attrs``: the attributes of each variable met so far (shortName -> attrs), filled here."""
    import eccodes

    level_type = _get(h, "typeOfLevel")
    if level_type not in LEVEL_PA:
        return None
    name = str(_get(h, "shortName", ""))
    if canonical_of(name, "") is None and canonical_of(name, str(_get(h, "cfName", ""))) is None:
        return None
    date, time = int(_get(h, "dataDate")), int(_get(h, "dataTime"))
    init = np.datetime64(
        f"{date // 10000:04d}-{date // 100 % 100:02d}-{date % 100:02d}T"
        f"{time // 100:02d}:{time % 100:02d}",
        "ns",
    )
    eccodes.codes_set(h, "stepUnits", "m")
    step = np.timedelta64(eccodes.codes_get_long(h, "endStep"), "m").astype("timedelta64[ns]")
    return Field(
        name=name,
        init=init,
        step=step,
        level_pa=float(_get(h, "level")) * LEVEL_PA[level_type],
        grid=_grid(h, where),
        offset=offset,
        index=index,
        attrs=attrs.get(name) or attrs.setdefault(name, _attrs(h)),
    )


def scan(path: Path) -> tuple[list[Field], list[str], list[str]]:
    """(recognised pressure-level fields, 'shortName on typeOfLevel' of the others, damaged
    messages with why) of the GRIB file ``path``; values are not decoded."""
    try:
        import eccodes
    except ImportError:
        raise DataError(
            f"{path}: GRIB files need eccodes: install the `grib` extra "
            "(pip install 'balloon-pipeline[grib]')"
        ) from None

    fields: list[Field] = []
    others: list[str] = []
    bad: list[str] = []
    attrs: dict[str, dict] = {}
    with _LOCK, open(path, "rb") as fh:
        eccodes.codes_grib_multi_support_on()
        try:
            number, last_offset, index = 0, -1, 0
            while True:
                try:
                    h = eccodes.codes_grib_new_from_file(fh, headers_only=True)
                except eccodes.GribInternalError as err:
                    bad.append(f"message {number + 1}: {type(err).__name__}: {err}")
                    break
                if h is None:
                    break
                try:
                    offset = int(_get(h, "offset", 0))
                    index = index + 1 if offset == last_offset else 0
                    number += offset != last_offset
                    last_offset = offset
                    where = f"{path}: message {number}"
                    try:
                        field = _field(h, offset, index, where, attrs)
                    except (DataError, eccodes.GribInternalError, TypeError, ValueError) as err:
                        bad.append(f"message {number}: {err}".replace(f"{where}: ", ""))
                        continue
                    if field is not None:
                        fields.append(field)
                    elif len(others) < MAX_LISTED:
                        text = f"{_get(h, 'shortName')} on {_get(h, 'typeOfLevel')}"
                        if text not in others:
                            others.append(text)
                finally:
                    eccodes.codes_release(h)
        finally:
            eccodes.codes_grib_multi_support_reset_file(fh)
            eccodes.codes_grib_multi_support_off()
    return fields, others, bad


def _values(path: str, field: Field) -> np.ndarray:
    """The decoded values of ``field`` as (lat, lon) rows in its scanning order, float32."""
    import eccodes

    with _LOCK, open(path, "rb") as fh:
        fh.seek(field.offset)
        eccodes.codes_grib_multi_support_on()
        try:
            for _ in range(field.index + 1):
                h = eccodes.codes_grib_new_from_file(fh)
                if h is None:
                    raise DataError(f"{path}: field {field.name} at byte {field.offset} is gone")
                try:
                    values = eccodes.codes_get_values(h)
                finally:
                    eccodes.codes_release(h)
        finally:
            eccodes.codes_grib_multi_support_reset_file(fh)
            eccodes.codes_grib_multi_support_off()
    nj, ni = field.grid[2], field.grid[5]
    return values.astype(np.float32).reshape(nj, ni)


def _shared(values_by_name: dict[str, set], what: str, notes: list[str]) -> list:
    """Values every variable has (sorted); a note names those only some have."""
    shared = sorted(set.intersection(*values_by_name.values()))
    union = set.union(*values_by_name.values())
    if len(shared) < len(union):
        lost = sorted(union - set(shared))
        having = sorted(n for n, v in values_by_name.items() if v - set(shared))
        text = ", ".join(_text(v, what) for v in (lost[::-1] if what == "levels" else lost))
        unit = " hPa" if what == "levels" else ""
        notes.append(f"{what} {text}{unit} dropped (only {', '.join(having)} have them)")
    return shared


def _text(value, what: str) -> str:
    if what == "levels":
        return f"{value / 100.0:g}"
    if isinstance(value, tuple):
        return " + ".join(_text(v, what) for v in value)
    if isinstance(value, np.timedelta64):
        return f"{value / np.timedelta64(1, 'h'):g} h"
    return np.datetime_as_string(value, unit="m")


def open_grib(path: Path) -> xr.Dataset:
    """The recognised pressure-level fields of a GRIB file as one raw dataset: variables by
    shortName with dims (time, step, isobaric, latitude, longitude), time and step scalar when
    single (as cfgrib decodes them), each on the levels, inits and steps they all share;
    ``attrs["dropped"]`` says what was left out, ``attrs["skipped"]`` the damaged messages."""
    fields, others, bad = scan(path)
    if not fields:
        if bad:
            raise DataError(f"{path}: no readable GRIB message ({bad[0]})")
        raise DataError(
            f"{path}: a well-formed {format_name(path)} file of a kind not read here: no u, v, "
            f"t or z/gh fields on pressure levels; it holds {others[:12]}; {KINDS_READ}"
        )
    grids = {f.grid for f in fields}
    if len(grids) > 1:
        raise DataError(
            f"{path}: the fields lie on {len(grids)} different grids (first lat, last lat, "
            f"rows, first lon, last lon, columns): {sorted(grids)[:2]}; expected one grid"
        )
    by_name: dict[str, dict] = {}
    for f in fields:
        by_name.setdefault(f.name, {})[(f.init, f.step, f.level_pa)] = f
    notes: list[str] = []
    runs = _shared({n: {k[:2] for k in d} for n, d in by_name.items()}, "runs", notes)
    levels = _shared(
        {n: {k[2] for k in d if all((*r, k[2]) in d for r in runs)} for n, d in by_name.items()},
        "levels",
        notes,
    )
    inits = sorted({r[0] for r in runs})
    steps = sorted({r[1] for r in runs})
    missing = [(i, s) for i in inits for s in steps if (i, s) not in runs]
    if missing:
        raise DataError(
            f"{path}: init times and steps do not form a grid: no fields for "
            + ", ".join(_text(run, "runs") for run in missing[:3])
        )
    lat0, lat1, nj, lon0, lon1, ni = next(iter(grids))
    data = {}
    for name, table in by_name.items():

        def lazy(i, s, lev, table=table):
            field = table[(i, s, lev)]
            values = dask.delayed(_values)(str(path), field)
            return da.from_delayed(values, shape=(nj, ni), dtype=np.float32)

        stacked = da.stack(
            [
                da.stack([da.stack([lazy(i, s, lev) for lev in levels]) for s in steps])
                for i in inits
            ]
        )
        data[name] = (DIMS, stacked, next(iter(table.values())).attrs)
    ds = xr.Dataset(
        data,
        coords={
            "time": ("time", np.array(inits), {"standard_name": "forecast_reference_time"}),
            "step": (
                "step",
                np.array(steps, dtype="timedelta64[ns]"),
                {"standard_name": "forecast_period"},
            ),
            "isobaric": (
                "isobaric",
                np.array(levels),
                {"units": "Pa", "standard_name": "air_pressure"},
            ),
            "latitude": ("latitude", np.linspace(lat0, lat1, nj), {"units": "degrees_north"}),
            "longitude": ("longitude", np.linspace(lon0, lon1, ni), {"units": "degrees_east"}),
        },
    )
    ds = ds.squeeze([d for d in ("time", "step") if ds.sizes[d] == 1])
    attrs = {"dropped": "; ".join(notes), "skipped": "; ".join(bad), "not_read": ", ".join(others)}
    ds.attrs = {k: v for k, v in attrs.items() if v}
    return ds
