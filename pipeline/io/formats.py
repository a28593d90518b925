"""What a file is, from its first bytes: netCDF-3, netCDF-4, GRIB, BUFR or something else."""

from __future__ import annotations

from pathlib import Path

from pipeline.errors import DataError
from pipeline.io.soundings.detect import KINDS as SOUNDING_KINDS

FORMAT_NAMES = {
    b"CDF\x01": "netCDF-3 (classic)",
    b"CDF\x02": "netCDF-3 (64-bit offset)",
    b"CDF\x05": "netCDF-3 (64-bit data)",
    b"\x89HDF": "netCDF-4 (HDF5)",
}

KINDS_READ = (
    "the readers read gridded analyses and forecasts (u, v, t and z or gh on pressure levels, "
    f"in netCDF or GRIB) and radiosonde files ({SOUNDING_KINDS})"
)
"""Every kind of file the package reads, for messages about files of other kinds."""


def _head(path: Path) -> bytes:
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    with open(path, "rb") as fh:
        return fh.read(1024)


def file_format(path: Path) -> str:
    """'netcdf' or 'grib' from the file's first bytes; DataError for anything else."""
    head = _head(path)
    if head[:4] in (b"CDF\x01", b"CDF\x02", b"CDF\x05") or head[:8] == b"\x89HDF\r\n\x1a\n":
        return "netcdf"
    if b"GRIB" in head:
        return "grib"
    what = "an empty file" if not head else "neither netCDF (CDF/HDF5 header) nor GRIB"
    raise DataError(f"{path}: not a file of a kind read here ({what}); {KINDS_READ}")


def format_name(path: Path) -> str:
    """What the file is, from its first bytes: 'netCDF-3 (classic)', 'netCDF-4 (HDF5)',
    'GRIB2', 'BUFR4', ...; 'unknown' for anything else."""
    head = _head(path)
    if head[:4] in FORMAT_NAMES:
        return FORMAT_NAMES[head[:4]]
    for magic in ("GRIB", "BUFR"):
        at = head.find(magic.encode())
        if at >= 0 and len(head) > at + 7:
            return f"{magic}{head[at + 7]}"
    return "unknown"
