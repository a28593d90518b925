"""Which radiosonde format a file is, and :func:`read_soundings`: every sounding it holds."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pipeline.errors import DataError
from pipeline.io.soundings import arm, cf, raob
from pipeline.io.soundings.core import Sounding
from pipeline.io.soundings.igra2 import read_igra2
from pipeline.io.soundings.wyoming import read_wyoming

READERS: dict[str, Callable[[Path], list[Sounding]]] = {
    "arm": lambda path: [arm.read_arm(path)],
    "wyoming": lambda path: [read_wyoming(path)],
    "igra2-raw": read_igra2,
    "igra2-derived": read_igra2,
    "raob": raob.read_raob,
    "cf-trajectory": lambda path: [cf.read_cf_trajectory(path)],
}
"""Format (:data:`~pipeline.io.soundings.core.FORMATS`) -> reader of every sounding in a file."""

KINDS = (
    "ARM sonde netCDF, NOAA/ESRL RAOB netCDF, CF trajectory netCDF (as fetch writes), "
    "University of Wyoming TEXT:LIST, or IGRA2 raw/derived text"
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
    text = head.decode("utf-8", errors="replace")
    if text.startswith("#") and re.match(r"#\S{11} \d{4} \d\d \d\d", text):
        first = text.split("\n", 1)[0]
        return "igra2-derived" if len(first.rstrip()) > 80 else "igra2-raw"
    if re.search(r"^\s*PRES\s+HGHT\s+TEMP", text, re.MULTILINE):
        return "wyoming"
    return None


def read_soundings(path: str | Path) -> list[Sounding]:
    """Every sounding in ``path``, format detected (IGRA2 and RAOB files hold many)."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such sounding file")
    fmt = detect_format(path)
    if fmt is None:
        raise DataError(f"{path}: not a radiosonde file this package reads (expected {KINDS})")
    return READERS[fmt](path)


def open_sounding(path: str | Path, launch=None) -> Sounding:
    """One sounding from ``path``, format detected: the one released nearest ``launch``
    (datetime-like) when the file holds several with launch times, otherwise the first."""
    soundings = read_soundings(path)
    timed = [(s.launch_time, s) for s in soundings if s.launch_time is not None]
    if launch is None or len(soundings) == 1 or not timed:
        return soundings[0]
    when = np.datetime64(launch, "ns")
    gaps = [abs(launch_time - when) for launch_time, _ in timed]
    return timed[int(np.argmin(gaps))][1]
