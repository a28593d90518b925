"""Opening one netCDF file lazily: size check of classic files, a small chunk cache."""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from pipeline.errors import DataError


def check_netcdf3_size(path: Path) -> None:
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


NETCDF_CHUNK_CACHE_BYTES = 0
"""Chunk cache of each variable of the netCDF files we read [bytes] (netCDF-C: 64 MiB):
none, since every read covers whole stored chunks (pipeline.io.canonical) and decoded
chunks are kept by pipeline.atmosphere.snapshots; 256 KiB held 110 MB over 18 winters, and
a file xarray reopened with netCDF-C's default 64 MiB took window build-db 0.78 -> 1.2 GB."""


def use_small_chunk_cache() -> None:
    """Files opened from now on in this process keep at most :data:`NETCDF_CHUNK_CACHE_BYTES`
    of decompressed chunks per variable (netCDF-C keeps 64 MiB, and the files stay open, so
    memory would grow with the files read). Process-wide, not around each open: xarray
    reopens a file it closed (:data:`pipeline.io.readers.OPEN_FILES`) with the library's
    setting of the moment. Writes are not slowed: the products are written whole."""
    import netCDF4

    _, nelems, preemption = netCDF4.get_chunk_cache()
    netCDF4.set_chunk_cache(NETCDF_CHUNK_CACHE_BYTES, nelems, preemption)


def open_netcdf(path: Path) -> xr.Dataset:
    """One netCDF file, lazily (no dask yet), times decoded where they can be, timedeltas
    left numeric."""
    check_netcdf3_size(path)
    kwargs: dict = {"engine": "netcdf4", "decode_timedelta": False, "cache": False}
    use_small_chunk_cache()
    try:
        return xr.open_dataset(path, **kwargs)
    except ValueError:  # times it cannot decode: open undecoded to say what it is
        return xr.open_dataset(path, decode_times=False, **kwargs)
