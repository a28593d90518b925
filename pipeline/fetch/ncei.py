"""GFS 0.5 deg forecasts from NCEI's THREDDS server, cropped on the server by its NetCDF
Subset Service (NCSS), one request per (run, step) (DESIGN 4.6).

The archive's layout is data (:data:`NCEI`, a :class:`Thredds`; NCAR's :mod:`.rda` is
another), tried in order with a fallback on 404, as herbie keeps its templates; facts
checked with the search tool (Dec 2026):

- forecasts ``model-gfs-004-files/YYYYMM/YYYYMMDD/gfs_4_YYYYMMDD_HH00_FFF.grb2``, the older
  runs in ``model-gfs-004-files-old`` (same names); the split is near 2020-06-01 (a client of
  the archive switches trees there; runs of 2020-04-12 are served from ``-old``) and moves
  as NCEI ages files, hence the fallback;
- analyses ``model-gfs-g4-anl-files-old/.../gfsanl_4_YYYYMMDD_HH00_000.grb2`` before the split,
  ``model-gfs-g4-anl-files/.../gfs_4_YYYYMMDD_HH00_000.grb2`` after (:mod:`.ncei_analysis`);
- the service path is spelled ``/ncss/grid/<path>`` (Unidata's gallery, 2018; NCEI's
  dataset.xml links, 2020) and ``/ncss/<path>`` (NCEI's query builder, 2020): both tried;
- the 0.5 deg files start in October 2006 (2006-10-10, the first day another client of
  the archive uses) with runs at 00, 06, 12 and 18 UTC, 3-hourly steps to 192 h;
- pressure levels of u, v, t and gh: 26 from 1000 to 10 hPa before GFS v15 (2019-06-12),
  31 (to 1 hPa) until GFS v16 (2021-03-22), 41 (to 0.01 hPa) since; the server returns
  them all (NCSS subsets levels only one at a time), so --dry-run counts them all.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import urllib.parse

import numpy as np
import xarray as xr

from pipeline.errors import DataError
from pipeline.fetch.download import Downloader, NotFound, Unusable
from pipeline.fetch.grib import NETCDF_LOCK, provenance
from pipeline.fetch.holdings import holdings_attrs, merged, present_dataset
from pipeline.fetch.needs import Needs, Request, check_span, destination, stamp
from pipeline.io.writers import write_forecast

NAME = "ncei"
KIND = "forecast"
UNIT = "requests"
NEEDS_KEY = False
GAPS = True
"""A run or step the archive lacks (404 in every tree) is a gap listed in the report, not an
error: the stages skip the days it would have served."""
PARTIAL = True
"""A present file holding fewer steps than needed gets only the missing steps."""
INIT_HOURS_UTC = (0, 6, 12, 18)
STEP_S = 3 * 3600.0
LEVELS_HPA = (
    1000, 975, 950, 925, 900, 850, 800, 750, 700, 650, 600, 550, 500, 450, 400, 350, 300,
    250, 200, 150, 100, 70, 50, 30, 20, 10,
)  # fmt: skip
"""The levels every era of the archive holds (the ones fetched files keep)."""
LEVEL_COUNTS = ((dt.date(2019, 6, 12), 31), (dt.date(2021, 3, 22), 41))
"""(first day, levels the server returns) after the 26 of the early files."""
VARIABLES = (
    "u-component_of_wind_isobaric",
    "v-component_of_wind_isobaric",
    "Temperature_isobaric",
    "Geopotential_height_isobaric",
)
"""netCDF-Java's names of u, v, t and gh (gpm), in canonical order."""


@dataclasses.dataclass(frozen=True)
class Thredds:
    """One THREDDS server's GFS archive as data (herbie-style templates): per kind the file
    paths after the service, tried in order on 404 (the newest tree first from ``split_day``
    on, the oldest first before it), the service spellings, the grid and the span."""

    name: str
    paths: dict[str, tuple[str, ...]]
    services: tuple[str, ...]
    split_day: dt.date | None
    first_day: dt.date
    grid_deg: float
    stem: str
    """Start of the fetched files' names."""
    licence: str


NCEI = Thredds(
    name="ncei",
    paths={
        "forecast": (
            "model-gfs-004-files/{t:%Y%m}/{t:%Y%m%d}/gfs_4_{t:%Y%m%d}_{t:%H}00_{step:03d}.grb2",
            "model-gfs-004-files-old/{t:%Y%m}/{t:%Y%m%d}/gfs_4_{t:%Y%m%d}_{t:%H}00_{step:03d}.grb2",
        ),
        "analysis": (
            "model-gfs-g4-anl-files/{t:%Y%m}/{t:%Y%m%d}/gfs_4_{t:%Y%m%d}_{t:%H}00_000.grb2",
            "model-gfs-g4-anl-files-old/{t:%Y%m}/{t:%Y%m%d}/gfsanl_4_{t:%Y%m%d}_{t:%H}00_000.grb2",
        ),
    },
    services=("ncss/grid", "ncss"),
    split_day=dt.date(2020, 6, 1),
    first_day=dt.date(2006, 10, 10),
    grid_deg=0.5,
    stem="ncei_gfs4",
    licence="NOAA NCEI GFS archive: public domain (U.S. Government work), no restrictions",
)
LICENCE = NCEI.licence
FIRST_DAY = NCEI.first_day
HEADER_BYTES = 12_000
"""netCDF-Java's header, coordinates and attributes in one answer (estimate) [bytes]."""
CANONICAL = ("u", "v", "t", "zg")
EPS_DEG = 1e-4
"""Coordinates compared to the region within this (the answers' are float32) [deg]."""


def level_count(day: dt.date) -> int:
    """Levels the server returns for a run of ``day`` (all of them, cropping only in space)."""
    n = len(LEVELS_HPA)
    for first, count in LEVEL_COUNTS:
        if day >= first:
            n = count
    return n


def answer_bytes(day: dt.date, points: int) -> int:
    """Estimated size of one answer: four float32 variables on every level [bytes]."""
    return HEADER_BYTES + len(VARIABLES) * level_count(day) * points * 4


def region_points(needs: Needs, grid_deg: float) -> int:
    """Points of a ``grid_deg`` grid [deg] inside the region."""
    r = needs.region

    def count(lo: float, hi: float) -> int:
        return int(np.floor(hi / grid_deg + 1e-9) - np.ceil(lo / grid_deg - 1e-9)) + 1

    return count(r.lat_min, r.lat_max) * count(r.lon_min, r.lon_max)


def _when(t_s: float) -> dt.datetime:
    return np.datetime64(int(t_s), "s").astype(dt.datetime)


def candidate_urls(
    archive: Thredds, base: str, kind: str, t_s: float, step_s: float, query: str
) -> list[str]:
    """The URLs of one (run, step) file, in the order to try: the tree of the run's era
    first, then the others, each with every spelling of the service."""
    t = _when(t_s)
    paths = archive.paths[kind]
    if archive.split_day is not None and t.date() < archive.split_day:
        paths = paths[::-1]
    step_h = int(round(step_s / 3600.0))
    return [
        f"{base.rstrip('/')}/{service}/{path.format(t=t, step=step_h)}?{query}"
        for path in paths
        for service in archive.services
    ]


def ncss_query(request: Request, accept: str) -> str:
    """The NCSS grid query: the four variables, the region box, every time, the format."""
    r = request.region
    params = [("var", v) for v in request.variables] + [
        ("north", f"{r.lat_max:g}"),
        ("south", f"{r.lat_min:g}"),
        ("west", f"{r.lon_min:g}"),
        ("east", f"{r.lon_max:g}"),
        ("horizStride", "1"),
        ("temporal", "all"),
        ("accept", accept),
    ]
    return urllib.parse.urlencode(params)


def plan(needs: Needs, settings) -> list[Request]:
    """One Request (one file) per forecast run: one NCSS request per step."""
    return plan_runs(NCEI, needs, settings.ncei_url, settings.ncei_accept)


def plan_runs(archive: Thredds, needs: Needs, base: str, accept: str) -> list[Request]:
    """The forecast runs of ``archive`` the needs name: one Request per run, one NCSS
    request per step, at ``base`` (the server's THREDDS root)."""
    levels = needs.levels_hpa(archive.name, LEVELS_HPA)
    runs = needs.forecast_runs(INIT_HOURS_UTC, STEP_S)
    check_span(archive.name, archive.first_day, None, list(runs))
    points = region_points(needs, archive.grid_deg)
    out = []
    for init_s, steps in runs.items():
        req = Request(
            source=archive.name,
            kind="forecast",
            dest=destination(needs.forecast_pattern, f"{archive.stem}_{stamp(init_s)}"),
            times_s=(init_s,),
            steps_s=tuple(float(s) for s in steps),
            levels_hpa=tuple(levels),
            variables=VARIABLES,
            region=needs.region,
            urls=(),
            messages=len(steps),
            estimated_bytes=len(steps) * answer_bytes(_when(init_s).date(), points),
        )
        query = ncss_query(req, accept)
        urls = tuple(candidate_urls(archive, base, "forecast", init_s, s, query)[0] for s in steps)
        out.append(dataclasses.replace(req, urls=urls))
    return out


# ----------------------------------------------------------------------------- answers

NETCDF_MAGIC = (b"CDF\x01", b"CDF\x02", b"CDF\x05", b"\x89HDF\r\n\x1a\n")


def check_netcdf(data: bytes) -> None:
    """Unusable unless ``data`` opens as netCDF (3 or 4) and every variable reads whole."""
    if not data.startswith(NETCDF_MAGIC):
        head = data[:60].decode("latin-1", errors="replace").split("\n")[0]
        raise Unusable(f"the answer is not netCDF ({len(data)} bytes: {head!r})")
    import netCDF4

    try:
        with NETCDF_LOCK, netCDF4.Dataset("answer.nc", memory=data) as nc:
            for var in nc.variables.values():
                var[...]
    except (OSError, RuntimeError, ValueError, IndexError) as err:
        raise Unusable(f"the answer is not a complete netCDF ({len(data)} bytes: {err})") from None


def _since(units: str) -> tuple[float, np.datetime64]:
    """(seconds per unit, reference time) of CF units "<unit> since <time>"."""
    unit, sep, ref = units.partition(" since ")
    per = {"hour": 3600.0, "minute": 60.0, "second": 1.0, "day": 86_400.0}.get(
        unit.strip().lower().rstrip("s")
    )
    if not sep or per is None:
        raise ValueError(f"time units {units!r}")
    ref = ref.strip().replace("Z", "").replace(" UTC", "").replace(" ", "T")
    return per, np.datetime64(ref, "s")


def _axis(nc, var, dim: str) -> str:
    """What dimension ``dim`` of ``var`` is: "time", "level", "lat" or "lon", from its
    coordinate variable's units (netCDF-Java names them isobaric, isobaric1, time1, ...)."""
    coord = nc.variables.get(dim)
    units = str(getattr(coord, "units", "")) if coord is not None else ""
    if " since " in units:
        return "time"
    if units in ("Pa", "hPa"):
        return "level"
    if units.startswith("degrees_n") or units == "degree_north":
        return "lat"
    if units.startswith("degrees_e") or units == "degree_east":
        return "lon"
    raise ValueError(f"dimension {dim} of {var.name} (units {units!r})")


def read_answer(data: bytes, request: Request, where: str) -> dict[str, xr.DataArray]:
    """The four variables of one NCSS answer, canonical: dims (time, level [Pa], lat, lon)
    with valid times, levels of ``request``, lat ascending, lon ascending in [-180, 180),
    cropped to the region; ``reftime`` as the DataArrays' attribute ``reftime``."""
    import netCDF4

    out = {}
    r = request.region
    try:
        with NETCDF_LOCK, netCDF4.Dataset("answer.nc", memory=data) as nc:
            for canon, name in zip(CANONICAL, request.variables, strict=True):
                if name not in nc.variables:
                    raise DataError(f"{where}: the answer has no {name} (has {list(nc.variables)})")
                var = nc.variables[name]
                var.set_auto_mask(True)
                axes = [_axis(nc, var, d) for d in var.dimensions]
                if sorted(axes) != ["lat", "level", "lon", "time"]:
                    raise DataError(f"{where}: {name} has dimensions {var.dimensions}")
                coords = {}
                for axis, dim in zip(axes, var.dimensions, strict=True):
                    c = nc.variables[dim]
                    vals = np.asarray(c[:], dtype=float)
                    if axis == "time":
                        per, since = _since(c.units)
                        vals = since + (vals * per).round().astype("timedelta64[s]")
                    elif axis == "level":
                        vals = vals * (100.0 if c.units == "hPa" else 1.0)
                    coords[axis] = vals
                values = np.ma.filled(var[...].astype(np.float32), np.nan)
                units = str(getattr(var, "units", ""))
                da = xr.DataArray(values, dims=axes, coords=coords).transpose(
                    "time", "level", "lat", "lon"
                )
                out[canon] = _canonical(da, request, where, name, units)
                reftime = nc.variables.get("reftime")
                if reftime is not None:
                    per, base = _since(reftime.units)
                    offset_s = int(round(float(np.ravel(reftime[:])[0]) * per))
                    out[canon].attrs["reftime"] = base + np.timedelta64(offset_s, "s")
    except (ValueError, KeyError, AttributeError) as err:
        raise DataError(f"{where}: not netCDF-Java's grid layout ({err})") from None
    lat, lon = out["u"]["lat"].values, out["u"]["lon"].values
    if lat.size < 2 or lon.size < 2:
        raise DataError(f"{where}: the answer holds less than 2x2 points of the region {r}")
    step = max(float(lat[1] - lat[0]), float(lon[1] - lon[0])) + EPS_DEG
    if (
        lat[0] > r.lat_min + step
        or lat[-1] < r.lat_max - step
        or lon[0] > r.lon_min + step
        or lon[-1] < r.lon_max - step
    ):
        raise DataError(f"{where}: the answer does not cover the region {r}")
    return out


def _canonical(da, request, where, name, units) -> xr.DataArray:
    if units not in ("m/s", "m s-1", "K", "gpm", "m"):
        raise DataError(f"{where}: {name} in {units!r}; expected m/s, K or gpm")
    da = da.assign_coords(lon=(da["lon"] + 180.0) % 360.0 - 180.0).sortby("lon").sortby("lat")
    r, eps = request.region, EPS_DEG
    da = da.sel(
        lat=(da["lat"] >= r.lat_min - eps) & (da["lat"] <= r.lat_max + eps),
        lon=(da["lon"] >= r.lon_min - eps) & (da["lon"] <= r.lon_max + eps),
    )
    want = np.array(request.levels_hpa) * 100.0
    have = da["level"].values
    missing = [p / 100.0 for p in want if not np.isclose(have, p).any()]
    if missing:
        raise DataError(f"{where}: {name} has no level {missing[0]:g} hPa")
    return da.sel(level=[have[np.isclose(have, p)][0] for p in want]).assign_coords(level=want)


def get_answer(archive: Thredds, dl: Downloader, request: Request, t_s: float, step_s: float):
    """One (run, step) through every candidate URL until one is not a 404: (url, variables)."""
    query = request.urls[0].split("?", 1)[1]
    base = request.urls[0].split("/ncss", 1)[0]
    urls = candidate_urls(archive, base, request.kind, t_s, step_s, query)
    for url in urls:
        try:
            data = dl.get(url, check=check_netcdf)
        except NotFound:
            continue
        return url, read_answer(data, request, url.split("?", 1)[0])
    raise NotFound(f"{urls[0].split('?', 1)[0]}: HTTP 404 not found (in every tree and spelling)")


def fetch(request: Request, dl: Downloader) -> None:
    """Every step of one run, checked and cropped, merged with the steps a present file
    holds (``request.merge``), written to ``request.dest``."""
    fetch_run(NCEI, request, dl)


def fetch_run(archive: Thredds, request: Request, dl: Downloader) -> None:
    """:func:`fetch` for the runs of ``archive``."""
    init_s = request.times_s[0]
    cubes, first_url = [], ""
    for step_s in request.steps_s:
        url, fields = get_answer(archive, dl, request, init_s, step_s)
        first_url = first_url or url.split("?", 1)[0]
        valid = np.datetime64(int(init_s + step_s), "s")
        got = fields["u"]["time"].values.astype("datetime64[s]")
        if valid not in got:
            raise DataError(f"{url.split('?', 1)[0]}: holds {got}, not the step's time {valid}")
        cubes.append(
            xr.Dataset({k: v.sel(time=valid).drop_vars("time") for k, v in fields.items()})
        )
    init = np.array([int(init_s)], "datetime64[s]").astype("datetime64[ns]")
    steps = (np.array(request.steps_s) * 1e9).astype("int64").astype("timedelta64[ns]")
    ds = xr.concat(cubes, dim="step", join="exact").assign_coords(step=steps)
    ds = ds.expand_dims(init=init).transpose("init", "step", "level", "lat", "lon")
    ds = merged(present_dataset(request), ds, "step")
    attrs = provenance(first_url, archive.licence) | holdings_attrs(
        request, steps_s=ds["step"].values / np.timedelta64(1, "s")
    )
    with NETCDF_LOCK:
        write_forecast(ds, request.dest, pack=False, attrs=attrs)
