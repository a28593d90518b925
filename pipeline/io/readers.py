"""Readers: netCDF/GRIB analyses and forecasts from paths or globs into the canonical datasets
of docs/ARCHITECTURE.md (DESIGN 4.3), lazily; every problem one DataError naming the file.

A forecast glob may hold one file per run or one per step (GFS ``gfs.tHHz.pgrb2.*.fFFF``,
ECMWF open data ``*-{step}h-oper-fc.grib2``): files are assembled into runs by their own init
times and steps, never by their names.
"""

from __future__ import annotations

import functools
import glob as globlib
import threading
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.errors import DataError
from pipeline.io.canonical import CHUNK_BYTES, canonicalize, check_values
from pipeline.io.conventions import REQUIRED, VARIABLE_MAP
from pipeline.io.formats import KINDS_READ, file_format, format_name
from pipeline.io.grib import open_grib
from pipeline.io.netcdf import NETCDF_CHUNK_CACHE_BYTES, open_netcdf
from pipeline.io.recognise import require_variables


def open_raw(path: Path) -> xr.Dataset:
    """One netCDF or GRIB file as the raw dataset its format gives (no dask yet)."""
    fmt = file_format(path)
    try:
        return open_grib(path) if fmt == "grib" else open_netcdf(path)
    except DataError:
        raise
    except Exception as err:  # netCDF-C, HDF5 and ecCodes raise assorted types
        raise DataError(
            f"{path}: cannot open ({fmt}, truncated or corrupt?): {type(err).__name__}: {err}"
        ) from None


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
    raw = open_raw(path)
    kind, ds = canonicalize(raw, path, kind, require)
    if check:
        check_values(ds, path)
    return kind, ds


def open_dataset_any(
    path: str | Path, *, require: Sequence[str] = REQUIRED, check: bool = True
) -> tuple[str, xr.Dataset]:
    """One file -> ("analysis" | "forecast", canonical dataset); the kind comes from the file."""
    return open_one(path, None, require=require, check=check)


def _runs_from_steps(
    parts: list[tuple[Path, xr.Dataset]], source: str
) -> list[tuple[Path, xr.Dataset]]:
    """Forecast files of the same init times (one file per step, as GFS and ECMWF open data
    serve them) joined along ``step``; each run once, named by its first file."""
    runs: dict[tuple, list[tuple[Path, xr.Dataset]]] = {}
    for path, ds in parts:
        runs.setdefault(tuple(ds["init"].values), []).append((path, ds))
    joined = []
    for files in runs.values():
        if len(files) == 1:
            joined.append(files[0])
            continue
        files.sort(key=lambda item: item[1]["step"].values[0])
        seen: dict = {}
        for path, ds in files:
            for value in ds["step"].values:
                if value in seen:
                    hours = value / np.timedelta64(1, "h")
                    raise DataError(
                        f"{path}: duplicated step {hours:g} h of init "
                        f"{np.datetime_as_string(ds['init'].values[0], unit='m')} "
                        f"(also in {seen[value]})"
                    )
                seen[value] = path
        try:
            ds = xr.concat(
                [ds for _, ds in files],
                dim="step",
                join="exact",
                data_vars="minimal",
                coords="minimal",
                combine_attrs="drop_conflicts",
            )
        except ValueError as err:
            raise DataError(
                f"{source}: the step files {[str(p) for p, _ in files[:2]]}... of one run have "
                f"different grids or levels: {err}"
            ) from None
        ds.attrs["step_files"] = len(files)
        joined.append((files[0][0], ds))
    return joined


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
        if lead == "init":
            group = _runs_from_steps(group, source)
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
        raw = open_raw(path)
        file_kind, ds = canonicalize(raw, path, None, ())
        if file_kind != kind:
            if kind == "analysis":
                raise DataError(
                    f"{path}: is a forecast (init and step dims); expected an "
                    "analysis with a time dim"
                )
            try:  # a step-0 file of a run (GFS f000) reads as a forecast
                _, ds = canonicalize(raw, path, kind, ())
            except DataError:
                raise DataError(
                    f"{path}: is an analysis (no forecast step axis); expected a "
                    "forecast with init and step dims"
                ) from None
        if check:
            check_values(ds, path)
        parts.append((path, ds))
    ds = _combine(parts, "time" if kind == "analysis" else "init", source)
    damaged = [
        f"{path}: {part.attrs['skipped']}" for path, part in parts if "skipped" in part.attrs
    ]
    if damaged:
        ds.attrs["damaged"] = "; ".join(damaged)  # the messages each file's reader left out
    require_variables(source, require, list(ds.data_vars), list(ds.data_vars))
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


OPEN_FILES = 12
"""Input files kept open at once by the stages (xarray's file cache, least recently used
closed first, reopened when read again): the blocks in flight read a few months' files, and
an open file holds the HDF5 library's caches (18 winters of files, build-db: 1.7 GB with all
108 open, 0.80 GB with 12)."""


@functools.lru_cache(maxsize=4)
def _open_cached(kind: str, key: tuple) -> xr.Dataset:
    xr.set_options(file_cache_maxsize=OPEN_FILES)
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
    "CHUNK_BYTES",
    "KINDS_READ",
    "NETCDF_CHUNK_CACHE_BYTES",
    "OPEN_FILES",
    "REQUIRED",
    "VARIABLE_MAP",
    "canonicalize",
    "check_region",
    "check_values",
    "expand_paths",
    "format_name",
    "grid_spacing_deg",
    "open_analysis",
    "open_dataset_any",
    "open_forecast",
    "open_one",
    "open_raw",
]
