"""GRIB sources' shared part: read an inventory, fetch its messages by HTTP range (adjacent
messages in one request), decode them with ecCodes, crop to the region, and write one
forecast run in the conventions the readers read (DESIGN 4.5)."""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import tempfile
import threading

import numpy as np
import xarray as xr

from pipeline.errors import DataError
from pipeline.fetch.download import Downloader
from pipeline.fetch.holdings import holdings_attrs
from pipeline.fetch.needs import Region, Request
from pipeline.io.writers import write_forecast

CANONICAL = ("u", "v", "t", "zg")
"""Canonical variables, in the order of a Request's ``variables``."""
NETCDF_LOCK = threading.Lock()
"""One netCDF write (or read) at a time: the netCDF/HDF5 library is not thread-safe."""
GRIB_SHORT_NAMES = ("u", "v", "t", "gh")
"""ecCodes short names of the same (GFS UGRD, VGRD, TMP, HGT; ECMWF u, v, t, gh [gpm])."""
GRIB2_PARAMETERS = {(0, 2, 2): "u", (0, 2, 3): "v", (0, 0, 0): "t", (0, 3, 5): "gh"}
"""The same by GRIB2 (discipline, parameterCategory, parameterNumber) (WMO code table 4.2):
ecCodes looks these up in a few microseconds, where deriving ``shortName`` costs about a
third of a millisecond, a quarter of the decoding of a message."""


@dataclasses.dataclass(frozen=True)
class Message:
    """One GRIB message of an inventory: its variable, level [hPa] and byte range."""

    variable: str
    level_hpa: float | None
    offset: int
    length: int | None
    """None: the last message of a GFS file (to the end of the file)."""


def parse_idx(text: str) -> list[Message]:
    """A wgrib2 inventory (GFS ``.idx``: ``n:offset:d=YYYYMMDDHH:VAR:LEVEL:FCST:``); fields
    ``n.1``, ``n.2`` of one message share its offset, and a message ends at the next
    distinct offset (the last at the end of the file)."""
    rows = []
    for line in text.splitlines():
        parts = line.split(":")
        if len(parts) < 6 or not parts[1].isdigit():
            continue
        level = parts[4].strip()
        hpa = float(level[:-3]) if level.endswith(" mb") else None
        rows.append((int(parts[1]), parts[3].strip(), hpa))
    offsets = np.unique([o for o, _, _ in rows])
    out = []
    for off, var, hpa in rows:
        k = np.searchsorted(offsets, off, side="right")
        out.append(Message(var, hpa, off, int(offsets[k] - off) if k < offsets.size else None))
    return out


def parse_index(text: str) -> list[Message]:
    """An ECMWF open-data ``.index`` (JSON lines with ``param``, ``levelist``, ``levtype``,
    ``_offset`` and ``_length``); only pressure-level messages."""
    out = []
    for line in text.splitlines():
        if not line.strip():
            continue
        row = json.loads(line)
        if row.get("levtype") != "pl":
            continue
        out.append(
            Message(row["param"], float(row["levelist"]), int(row["_offset"]), int(row["_length"]))
        )
    return out


def select(inventory: list[Message], request: Request, url: str) -> list[Message]:
    """The messages of ``request``'s variables and levels; DataError naming a missing one."""
    have = {(m.variable, m.level_hpa): m for m in inventory}
    out = []
    for var in request.variables:
        for lev in request.levels_hpa:
            if (var, lev) not in have:
                raise DataError(f"{url}: inventory has no message {var} at {lev:g} hPa")
            out.append(have[(var, lev)])
    return sorted({m.offset: m for m in out}.values(), key=lambda m: m.offset)


def byte_ranges(messages: list[Message]) -> list[tuple[int, int | None]]:
    """Merged (start, end inclusive | None) ranges of messages sorted by offset."""
    ranges: list[list] = []
    for m in messages:
        end = None if m.length is None else m.offset + m.length - 1
        if ranges and ranges[-1][1] is not None and ranges[-1][1] + 1 == m.offset:
            ranges[-1][1] = end
        else:
            ranges.append([m.offset, end])
    return [tuple(r) for r in ranges]


def decode_cropped(blob: bytes, region: Region, where: str):
    """Every field of the GRIB messages in ``blob`` (several fields per message too) as
    (shortName, level [hPa], lat ascending, lon ascending in [-180, 180), values (lat, lon)),
    cropped to ``region``; regular lat-lon grids only."""
    import eccodes

    eccodes.codes_grib_multi_support_on()
    out = []
    with tempfile.TemporaryFile() as fh:
        fh.write(blob)
        fh.seek(0)
        while (h := eccodes.codes_grib_new_from_file(fh)) is not None:
            try:
                out.append(_field(h, region, where))
            finally:
                eccodes.codes_release(h)
    return out


def _field(h, region: Region, where: str):
    import eccodes

    get = lambda k: eccodes.codes_get(h, k)  # noqa: E731
    if get("gridType") != "regular_ll" or get("jPointsAreConsecutive") or get("iScansNegatively"):
        raise DataError(f"{where}: not a regular lat-lon grid scanned west to east")
    ni, nj = get("Ni"), get("Nj")
    lat = np.linspace(
        get("latitudeOfFirstGridPointInDegrees"), get("latitudeOfLastGridPointInDegrees"), nj
    )
    lon = get("longitudeOfFirstGridPointInDegrees") + np.arange(ni) * get(
        "iDirectionIncrementInDegrees"
    )
    values = eccodes.codes_get_values(h).reshape(nj, ni)
    lon = (lon + 180.0) % 360.0 - 180.0
    eps = 1e-6
    rows = np.flatnonzero((lat >= region.lat_min - eps) & (lat <= region.lat_max + eps))
    cols = np.flatnonzero((lon >= region.lon_min - eps) & (lon <= region.lon_max + eps))
    if rows.size < 2 or cols.size < 2:
        raise DataError(f"{where}: the grid holds less than 2x2 points of the region {region}")
    rows, cols = rows[np.argsort(lat[rows])], cols[np.argsort(lon[cols])]
    return _short_name(get), float(get("level")), lat[rows], lon[cols], values[np.ix_(rows, cols)]


def _short_name(get) -> str:
    """The message's ecCodes short name, from its GRIB2 parameter numbers when known."""
    if get("edition") == 2:
        key = (get("discipline"), get("parameterCategory"), get("parameterNumber"))
        if key in GRIB2_PARAMETERS:
            return GRIB2_PARAMETERS[key]
    return get("shortName")


def fetch_run(
    request: Request,
    dl: Downloader,
    inventory_of,
    attrs: dict,
) -> None:
    """Download, decode and crop every step of one forecast run and write ``request.dest``.

    ``inventory_of(dl, grib_url) -> (grib_url, [Message])`` reads a step's inventory (a
    source may move the file, as GFS's ``atmos/`` folder).
    """
    fields: dict[tuple[str, float, float], np.ndarray] = {}
    grid = None
    for step_s, url in zip(request.steps_s, request.urls, strict=True):
        url, inventory = inventory_of(dl, url)
        wanted = select(inventory, request, url)
        for start, end in byte_ranges(wanted):
            for name, level, lat, lon, values in decode_cropped(
                dl.get(url, start, end), request.region, url
            ):
                grid = grid or (lat, lon)
                if lat.shape != grid[0].shape or lon.shape != grid[1].shape:
                    raise DataError(f"{url}: message {name} {level:g} hPa on another grid")
                fields[(name, level, step_s)] = values.astype(np.float32)
    init = np.array([request.times_s[0] * 1e9], dtype="int64").astype("datetime64[ns]")
    steps = (np.array(request.steps_s) * 1e9).astype("int64").astype("timedelta64[ns]")
    level_pa = np.array(request.levels_hpa) * 100.0
    data = {}
    for canon, name in zip(CANONICAL, GRIB_SHORT_NAMES, strict=True):
        try:
            cube = np.stack(
                [
                    np.stack([fields[(name, lev, s)] for lev in request.levels_hpa])
                    for s in request.steps_s
                ]
            )
        except KeyError as err:
            raise DataError(f"{request.urls[0]}: missing message {err}") from None
        data[canon] = (("init", "step", "level", "lat", "lon"), cube[None])
    if grid is None:
        raise DataError(f"{request.urls[0]}: the request holds no message")
    ds = xr.Dataset(
        data,
        coords={"init": init, "step": steps, "level": level_pa, "lat": grid[0], "lon": grid[1]},
    )
    with NETCDF_LOCK:
        write_forecast(ds, request.dest, pack=False, attrs=attrs | holdings_attrs(request))


def provenance(url: str, licence: str) -> dict:
    """Global attributes every fetched file carries: where, under which licence, when."""
    now = dt.datetime.now(dt.UTC).replace(microsecond=0).isoformat()
    return {
        "source_url": url,
        "license": licence,
        "retrieved_utc": now,
        "history": f"{now} balloon-pipeline fetch: cropped from {url}",
    }
