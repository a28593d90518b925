"""Atomic file output: write to a temporary file in the same folder, then rename (DESIGN 4.4)."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    On an exception the temporary file is removed and ``path`` is left as it was, so an
    interrupted run never leaves a half-written file where a good one was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp makes 0600; outputs get the usual mode
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def temporaries(path: str | Path) -> list[Path]:
    """What interrupted atomic writes of ``path`` left beside it (a killed process cannot
    remove them itself); ``path`` may be a folder: then every such file in it."""
    path = Path(path)
    if path.is_dir():
        return sorted(path.glob(".*.tmp"))
    return sorted(path.parent.glob(f".{path.name}.*.tmp"))


def remove_temporaries(paths, rep) -> None:
    """Delete :func:`temporaries` of every path (file or folder) in ``paths``."""
    for path in paths:
        for tmp in temporaries(path):
            tmp.unlink(missing_ok=True)
            rep.detail(f"removed {tmp} (left by an interrupted write)")


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json_atomic(path: str | Path, obj: object) -> Path:
    """Write ``obj`` as indented, key-sorted JSON to ``path`` atomically."""
    return write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n")


TIME_ENCODING = {"units": "seconds since 1970-01-01 00:00:00", "dtype": "int64"}
"""Every datetime variable of our outputs: the same units whatever the data, so that the same
values give the same bytes (an encoding inherited from a file read back would not)."""


def write_netcdf_atomic(ds, path: str | Path, encoding: dict | None = None, **kwargs) -> Path:
    """Write an xarray Dataset to netCDF-4 at ``path`` atomically (``kwargs`` to to_netcdf);
    datetime variables get :data:`TIME_ENCODING` unless ``encoding`` names them."""
    encoding = dict(encoding or {})
    for name, var in ds.variables.items():
        if var.dtype.kind == "M" and name not in encoding:
            encoding[name] = dict(TIME_ENCODING)
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding, **kwargs)
    return Path(path)


def write_netcdf_arrays_atomic(
    path: str | Path, variables: dict[str, tuple[tuple[str, ...], object, dict]], attrs: dict
) -> Path:
    """Write numpy arrays as netCDF-4 at ``path`` atomically, with netCDF4 and no xarray.

    ``variables``: name -> (dimension names, values, attributes); a variable named like its
    one dimension is that dimension's coordinate. Floats get a NaN _FillValue and strings
    are variable-length, as xarray writes them. For a command whose start-up time matters:
    xarray brings pandas and dask with it (about 0.7 s here).
    """
    import netCDF4

    arrays = {name: (dims, np.asarray(values), a) for name, (dims, values, a) in variables.items()}
    sizes: dict[str, int] = {}
    for name, (dims, values, _a) in arrays.items():
        if len(dims) != values.ndim:
            raise ValueError(f"{name}: {values.ndim}-D values for dimensions {dims}")
        for dim, n in zip(dims, values.shape, strict=True):
            if sizes.setdefault(dim, n) != n:
                raise ValueError(f"{name}: dimension {dim} is {n} long here, {sizes[dim]} before")
    with atomic_path(path) as tmp:
        with netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
            for dim, n in sizes.items():
                nc.createDimension(dim, n)
            for name, (dims, values, var_attrs) in arrays.items():
                if values.dtype.kind in "UO":
                    var = nc.createVariable(name, str, dims)
                    var[:] = values.astype(object)
                else:
                    fill = np.nan if values.dtype.kind == "f" else None
                    var = nc.createVariable(name, values.dtype, dims, fill_value=fill)
                    var[:] = values
                var.setncatts(var_attrs)
            nc.setncatts(attrs)
    return Path(path)


def write_csv_atomic(df, path: str | Path, **kwargs) -> Path:
    """Write a pandas DataFrame to CSV at ``path`` atomically (no index unless asked)."""
    kwargs.setdefault("index", False)
    with atomic_path(path) as tmp:
        df.to_csv(tmp, **kwargs)
    return Path(path)
