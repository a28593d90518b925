"""Which radiosonde format a file is, and :func:`read_soundings`: every sounding it holds."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pipeline.errors import DataError
from pipeline.io.soundings import arm, cf, raob
from pipeline.io.soundings.bufr import is_bufr, read_bufr
from pipeline.io.soundings.core import Sounding
from pipeline.io.soundings.igra2 import read_igra2
from pipeline.io.soundings.wyoming import is_csv, read_wyoming, read_wyoming_csv

READERS: dict[str, Callable[[Path, list[str] | None], list[Sounding]]] = {
    "arm": lambda path, skipped: [arm.read_arm(path)],
    "wyoming": read_wyoming,
    "wyoming-csv": lambda path, skipped: [read_wyoming_csv(path)],
    "igra2-raw": lambda path, skipped: read_igra2(path, skipped=skipped),
    "igra2-derived": lambda path, skipped: read_igra2(path, skipped=skipped),
    "raob": raob.read_raob,
    "cf-trajectory": lambda path, skipped: [cf.read_cf_trajectory(path)],
    "bufr-temp": read_bufr,
}
"""Format (:data:`~pipeline.io.soundings.core.FORMATS`) -> reader of every sounding in a file
(``skipped``: where multi-record readers name the records they leave out)."""

KINDS = (
    "ARM sonde netCDF, NOAA/ESRL RAOB netCDF, CF trajectory netCDF (as fetch writes), "
    "University of Wyoming TEXT:LIST or TEXT:CSV, IGRA2 raw/derived text, or BUFR TEMP "
    "(309052, 309056, 309057)"
)
"""The radiosonde kinds read, for messages."""


def netcdf_variables(path: Path) -> set[str] | None:
    """Variable names of a netCDF-3/4 file (and ``featureType=<value>`` of a CF
    discrete-sampling-geometry file), or None if it cannot be opened as netCDF."""
    import netCDF4

    try:
        with netCDF4.Dataset(path) as nc:
            feature = getattr(nc, "featureType", None)
            return set(nc.variables) | ({f"featureType={feature}"} if feature else set())
    except OSError:
        return None


def detect_format(path: str | Path) -> str | None:
    """The sounding format of ``path`` (one of :data:`FORMATS`), or None if it is not one."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            head = fh.read(4096)
    except OSError as err:
        raise DataError(f"{path}: cannot read ({err.strerror or err})") from None
    if head[:3] == b"CDF" or head[:8] == b"\x89HDF\r\n\x1a\n":
        names = netcdf_variables(path)
        if names is None:
            return None
        if set(arm.NEEDED) <= names:
            return "arm"
        if f"featureType={cf.FEATURE_TYPE}" in names and {"ua", "va"} <= names:
            return "cf-trajectory"
        return "raob" if set(raob.IDENTIFYING) <= names else None
    if is_bufr(head):
        return "bufr-temp"
    text = head.decode("utf-8", errors="replace")
    if is_csv(text):
        return "wyoming-csv"
    if text.startswith("#") and re.match(r"#\S{11} \d{4} \d\d \d\d", text):
        first = text.split("\n", 1)[0]
        return "igra2-derived" if len(first.rstrip()) > 80 else "igra2-raw"
    if re.search(r"^\s*PRES\s+HGHT\s+TEMP", text, re.MULTILINE):
        return "wyoming"
    return None


def read_soundings(path: str | Path, skipped: list[str] | None = None) -> list[Sounding]:
    """Every sounding in ``path``, format detected (IGRA2, RAOB, BUFR and Wyoming TEXT:LIST
    files hold many); bad records are left out and named in ``skipped``."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such sounding file")
    fmt = detect_format(path)
    if fmt is None:
        raise DataError(f"{path}: not a radiosonde file this package reads (expected {KINDS})")
    return READERS[fmt](path, skipped)


def open_sounding(path: str | Path, launch=None, skipped: list[str] | None = None) -> Sounding:
    """One sounding from ``path``, format detected: the one released nearest ``launch``
    (datetime-like) when the file holds several with launch times, otherwise the first; the
    bad records of the file are named in ``skipped``."""
    soundings = read_soundings(path, skipped)
    timed = [(s.launch_time, s) for s in soundings if s.launch_time is not None]
    if launch is None or len(soundings) == 1 or not timed:
        return soundings[0]
    when = np.datetime64(launch, "ns")
    gaps = [abs(launch_time - when) for launch_time, _ in timed]
    return timed[int(np.argmin(gaps))][1]
