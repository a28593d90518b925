"""GRIB files read with ecCodes, field by field, into one raw dataset per file.

Only the pressure-level fields of u, v, t, z/gh are kept (GRIB2 messages of other fields are
skipped from their bytes); their values stay on disk until dask asks for them (a variable's
levels at one init and step a chunk). Init time (dataDate, dataTime), step (endStep), level
(isobaricInhPa, isobaricInPa) and the regular lat-lon grid, in either scanning direction,
come from each field's own keys, never from the file name. Multi-field messages are split. A
damaged message (cut, undecodable) is left out and named in ``attrs["skipped"]``; a file
without one usable field is a DataError.
"""

from __future__ import annotations

import contextlib
import mmap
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


GRIB2_WANTED = {(0, 2, 2), (0, 2, 3), (0, 0, 0), (0, 3, 4), (0, 3, 5)}
"""(discipline, category, number) of u, v, t, z and gh in GRIB2 (WMO Code Table 4.2)."""

ISOBARIC_SURFACE = 100
"""GRIB2 Code Table 4.5: isobaric surface [Pa]."""


@dataclass(frozen=True)
class Message:
    """Where a message lies and, for GRIB2, whether it holds a field the readers want."""

    offset: int
    length: int
    fields: int
    """Fields in the message (sections 4 of a GRIB2 multi-field message; 1 for GRIB1)."""
    wanted: bool | None
    """From the bytes of its sections 4 (GRIB2); None: ecCodes decides (GRIB1)."""


def _grib2_sections(blob, start: int, end: int) -> tuple[int, bool | None]:
    """(fields, wanted) of the GRIB2 message ``blob[start:end]`` from its sections 4."""
    discipline = blob[start + 6]
    at, fields = start + 16, 0
    wanted: bool | None = False
    while at + 5 <= end - 4:
        size = int.from_bytes(blob[at : at + 4], "big")
        if size < 5:
            break
        if blob[at + 4] == 4:
            fields += 1
            template = int.from_bytes(blob[at + 7 : at + 9], "big")
            if template > 15:
                wanted = None if wanted is False else wanted
            elif (discipline, blob[at + 9], blob[at + 10]) in GRIB2_WANTED and (
                blob[at + 22] == ISOBARIC_SURFACE
            ):
                wanted = True
        at += size
    return max(fields, 1), wanted


def _index(blob) -> tuple[list[Message], str | None]:
    """The messages of a GRIB file's bytes, and why the last one is damaged (None if not)."""
    messages: list[Message] = []
    at = blob.find(b"GRIB")
    while at >= 0:
        edition = blob[at + 7] if len(blob) > at + 7 else 0
        if edition == 2:
            length = int.from_bytes(blob[at + 8 : at + 16], "big")
        elif edition == 1:
            length = int.from_bytes(blob[at + 4 : at + 7], "big")
        else:
            return messages, f"message {len(messages) + 1}: edition {edition} at byte {at}"
        if at + 16 > len(blob) or at + length > len(blob) or length < 20:
            remain = len(blob) - at
            declared = f"declares {length} bytes, " if at + 16 <= len(blob) else ""
            return messages, f"message {len(messages) + 1}: cut ({declared}{remain} remain)"
        if blob[at + length - 4 : at + length] != b"7777":
            if edition == 1:  # a large GRIB1 message codes its length otherwise: ecCodes reads it
                messages.append(Message(at, 0, 1, None))
                return messages, None
            return messages, f"message {len(messages) + 1}: no end marker '7777'"
        fields, wanted = _grib2_sections(blob, at, at + length) if edition == 2 else (1, None)
        messages.append(Message(at, length, fields, wanted))
        at = blob.find(b"GRIB", at + length)
    return messages, None


def scan(path: Path) -> tuple[list[Field], list[str], list[str]]:
    """(recognised pressure-level fields, 'shortName on typeOfLevel' of the others, damaged
    messages with why) of the GRIB file ``path``; values are not decoded. GRIB2 messages
    without a wanted field are skipped from their bytes (ecCodes reads the others)."""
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
        with (
            mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
            if path.stat().st_size
            else (contextlib.nullcontext(b"")) as blob
        ):
            messages, damage = _index(blob)
        eccodes.codes_grib_multi_support_on()
        try:
            for number, message in enumerate(messages, 1):
                if message.wanted is False and len(others) >= MAX_LISTED:
                    continue
                fh.seek(message.offset)
                eccodes.codes_grib_multi_support_reset_file(fh)
                where = f"{path}: message {number}"
                for index in range(message.fields):
                    try:
                        h = eccodes.codes_grib_new_from_file(fh, headers_only=True)
                    except eccodes.GribInternalError as err:
                        bad.append(f"message {number}: {type(err).__name__}: {err}")
                        break
                    if h is None:
                        break
                    try:
                        field = _field(h, message.offset, index, where, attrs)
                        if field is not None:
                            fields.append(field)
                        elif len(others) < MAX_LISTED:
                            text = f"{_get(h, 'shortName')} on {_get(h, 'typeOfLevel')}"
                            if text not in others:
                                others.append(text)
                    except (DataError, eccodes.GribInternalError, TypeError, ValueError) as err:
                        bad.append(f"message {number}: {err}".replace(f"{where}: ", ""))
                    finally:
                        eccodes.codes_release(h)
        finally:
            eccodes.codes_grib_multi_support_reset_file(fh)
            eccodes.codes_grib_multi_support_off()
    if damage is not None:
        bad.append(damage)
    if not messages and damage is None:
        bad.append("no GRIB message in the file")
    return fields, others, bad


def _values(path: str, fields: tuple[Field, ...]) -> np.ndarray:
    """The decoded values of ``fields`` (one variable's levels at one init and step) as
    (level, lat, lon) in their scanning order, float32; one file open for them all."""
    import eccodes

    nj, ni = fields[0].grid[2], fields[0].grid[5]
    out = np.empty((len(fields), nj, ni), dtype=np.float32)
    with _LOCK, open(path, "rb") as fh:
        eccodes.codes_grib_multi_support_on()
        try:
            for k, field in enumerate(fields):
                fh.seek(field.offset)
                eccodes.codes_grib_multi_support_reset_file(fh)
                for _ in range(field.index + 1):
                    h = eccodes.codes_grib_new_from_file(fh)
                    if h is None:
                        raise DataError(
                            f"{path}: field {field.name} at byte {field.offset} is gone"
                        )
                    try:
                        values = eccodes.codes_get_values(h)
                    finally:
                        eccodes.codes_release(h)
                out[k] = values.reshape(nj, ni)
        finally:
            eccodes.codes_grib_multi_support_reset_file(fh)
            eccodes.codes_grib_multi_support_off()
    return out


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

        def lazy(i, s, table=table):
            fields = tuple(table[(i, s, lev)] for lev in levels)
            values = dask.delayed(_values)(str(path), fields)
            return da.from_delayed(values, shape=(len(levels), nj, ni), dtype=np.float32)

        stacked = da.stack([da.stack([lazy(i, s) for s in steps]) for i in inits])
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
