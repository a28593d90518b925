"""BUFR TEMP radiosonde reports (WMO templates 309052, 309056, 309057: TEMP and
high-resolution ascents), read with ecCodes, many per file (messages and their subsets).

Per subset: station (WMO block and station number, or the ship/mobile or WIGOS identifier),
launch time (year ... second), station latitude/longitude, and per level of the first
replication (the wind-shear levels are left out): ``pressure``, ``nonCoordinateGeopotentialHeight``,
``airTemperature``, ``windDirection``, ``windSpeed``, and where reported ``timePeriod`` (since
launch) and ``latitudeDisplacement``/``longitudeDisplacement`` (from the station). Units are the
keys' own (``key->units``). Levels with displacements give a measured track; with elapsed times
only, a track rebuilt from the winds; without either, none. Heights missing on significant
levels are filled log-linearly in pressure from the levels that have them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.atmosphere.standard import geometric_altitude_m
from pipeline.errors import DataError
from pipeline.io.conventions import to_si
from pipeline.io.soundings.core import (
    Sounding,
    build,
    heights_from_pressure,
    read_records,
    wind_components,
    with_wind_track,
)

SOUNDING_CATEGORY = 2
"""BUFR data category of vertical soundings other than satellite (Common Code Table C-13)."""

ELAPSED = "reconstructed from the reported winds over the elapsed times (BUFR timePeriod)"
"""How the positions of a report with elapsed times but no displacements are obtained."""

_LEVEL_KEYS = {
    "pressure": "pressure",
    "nonCoordinateGeopotentialHeight": "height",
    "airTemperature": "temperature",
    "windDirection": None,
    "windSpeed": "wind",
    "timePeriod": "time",
    "latitudeDisplacement": None,
    "longitudeDisplacement": None,
}
"""Level key -> quantity its units convert by (None: degrees, kept as they are)."""

_MISSING_AT_LEAST = 1e99
"""ecCodes' missing double is -1e100; missing integers are 2**31 - 1."""


def is_bufr(head: bytes) -> bool:
    """Whether the first bytes of a file start a BUFR message of edition 2-4 (a GTS
    bulletin header may precede it)."""
    at = head.find(b"BUFR", 0, 512)
    return at >= 0 and len(head) > at + 7 and head[at + 7] in (2, 3, 4)


def _floats(values) -> np.ndarray:
    out = np.atleast_1d(np.asarray(values, dtype=np.float64)).copy()
    out[(np.abs(out) >= _MISSING_AT_LEAST) | (out == 2147483647)] = np.nan
    return out


def _get(h, key: str):
    """A key's value(s) as float64 with missing as NaN; None when the message lacks the key."""
    import eccodes

    if not eccodes.codes_is_defined(h, key):
        return None
    return _floats(eccodes.codes_get_array(h, key, float))


def _units(h, key: str) -> str:
    import eccodes

    return str(eccodes.codes_get(h, f"{key}->units"))


def _subset(path: Path, h, prefix: str) -> Sounding:
    """The ascent of one subset (``prefix``: "" or "/subsetNumber=k/")."""
    n_levels = _get(h, f"{prefix}extendedDelayedDescriptorReplicationFactor")
    if n_levels is None or not np.isfinite(n_levels[0]) or n_levels[0] < 2:
        raise DataError("fewer than 2 levels")
    n = int(n_levels[0])
    levels: dict[str, np.ndarray] = {}
    for key, quantity in _LEVEL_KEYS.items():
        values = _get(h, f"{prefix}{key}")
        if values is None or values.size < n:
            levels[key] = np.full(n, np.nan)
            continue
        values = values[:n]
        if quantity is not None:
            values = to_si(values, quantity, _units(h, key), f"{path}: key {key!r}")
        levels[key] = values
    head = {
        k: _get(h, f"{prefix}#1#{k}")
        for k in ("year", "month", "day", "hour", "minute", "second", "latitude", "longitude")
    }
    if any(head[k] is None or not np.isfinite(head[k][0]) for k in ("year", "month", "day")):
        raise DataError("no launch date (year, month, day)")
    y, mo, d = (int(head[k][0]) for k in ("year", "month", "day"))
    hms = [
        0 if head[k] is None or not np.isfinite(head[k][0]) else int(head[k][0])
        for k in ("hour", "minute", "second")
    ]
    launch = np.datetime64(f"{y:04d}-{mo:02d}-{d:02d}", "ns") + np.timedelta64(
        hms[0] * 3600 + hms[1] * 60 + hms[2], "s"
    )
    lat, lon = (
        float(head[k][0]) if head[k] is not None and np.isfinite(head[k][0]) else None
        for k in ("latitude", "longitude")
    )
    station = _station(h, prefix) or path.stem
    pressure = levels["pressure"]
    height = heights_from_pressure(levels["nonCoordinateGeopotentialHeight"], pressure)
    u, v = wind_components(levels["windDirection"], levels["windSpeed"])
    order = np.argsort(-np.where(np.isfinite(pressure), pressure, -np.inf), kind="stable")
    columns = {
        "altitude_m": geometric_altitude_m(height),
        "pressure_pa": pressure,
        "temperature_k": levels["airTemperature"],
        "u": u,
        "v": v,
    }
    elapsed = levels["timePeriod"]
    dlat, dlon = levels["latitudeDisplacement"], levels["longitudeDisplacement"]
    tracked = np.isfinite(elapsed) & np.isfinite(dlat) & np.isfinite(dlon)
    has_track = lat is not None and lon is not None and tracked.sum() >= 2
    if has_track:
        columns |= {"time_s": elapsed, "lat": lat + dlat, "lon": lon + dlon}
    columns = {k: c[order] for k, c in columns.items()}
    sounding = build(
        path,
        "bufr-temp",
        columns,
        station=station,
        launch_time=launch,
        station_lat=lat,
        station_lon=lon,
        time0=launch,
    )
    if has_track:
        return sounding
    return with_wind_track(sounding, columns["altitude_m"], elapsed[order], ELAPSED)


def _station(h, prefix: str) -> str:
    """WMO block and station number (5 digits), else the ship/mobile or WIGOS identifier."""
    import eccodes

    block, number = _get(h, f"{prefix}#1#blockNumber"), _get(h, f"{prefix}#1#stationNumber")
    if block is not None and number is not None and np.isfinite(block[0] + number[0]):
        return f"{int(block[0]):02d}{int(number[0]):03d}"
    for key in ("shipOrMobileLandStationIdentifier", "wigosLocalIdentifierCharacter"):
        if eccodes.codes_is_defined(h, f"{prefix}#1#{key}"):
            text = str(eccodes.codes_get(h, f"{prefix}#1#{key}")).strip()
            if text:
                return text
    return ""


def _messages(path: Path, other_categories: set[int]):
    """(label, subset reader) of every subset of every sounding message; a message that
    cannot be read or unpacked yields a reader that raises DataError with why. The data
    categories of other messages go into ``other_categories``."""
    import eccodes

    with open(path, "rb") as fh:
        number = 0
        while True:
            number += 1
            try:
                h = eccodes.codes_bufr_new_from_file(fh)
            except eccodes.GribInternalError as err:
                yield f"message {number}", _fails(f"{type(err).__name__}: {err}")
                return
            if h is None:
                break
            try:
                category = int(eccodes.codes_get(h, "dataCategory"))
                if category != SOUNDING_CATEGORY:
                    other_categories.add(category)
                    continue
                try:
                    eccodes.codes_set(h, "unpack", 1)
                except eccodes.GribInternalError as err:
                    yield f"message {number}", _fails(f"cannot unpack: {err}")
                    continue
                subsets = int(eccodes.codes_get(h, "numberOfSubsets"))
                compressed = bool(eccodes.codes_get(h, "compressedData"))
                if subsets > 1 and compressed:
                    yield (
                        f"message {number}",
                        _fails(
                            f"{subsets} compressed subsets (read: one subset, or uncompressed ones)"
                        ),
                    )
                    continue
                for k in range(1, subsets + 1):
                    prefix = f"/subsetNumber={k}/" if subsets > 1 else ""
                    label = f"message {number}" + (f" subset {k}" if subsets > 1 else "")
                    yield label, _reader(path, h, prefix)
            finally:
                eccodes.codes_release(h)


def _fails(reason: str):
    def fail() -> Sounding:
        raise DataError(reason)

    return fail


def _reader(path: Path, h, prefix: str):
    """The subset read now (the handle is released after the message)."""
    try:
        sounding = _subset(path, h, prefix)
    except DataError as err:
        return _fails(str(err))
    return lambda: sounding


def read_bufr(path: str | Path, skipped: list[str] | None = None) -> list[Sounding]:
    """Every radiosonde ascent of a BUFR file (see the module docstring); a bad message or
    subset is left out and named in ``skipped``; DataError if none is good."""
    try:
        import eccodes  # noqa: F401
    except ImportError:
        raise DataError(
            f"{path}: BUFR files need eccodes: install the `grib` extra "
            "(pip install 'balloon-pipeline[grib]')"
        ) from None
    path = Path(path)
    others: set[int] = set()
    records = list(_messages(path, others))
    if not records:
        categories = ", ".join(str(c) for c in sorted(others)) or "none"
        raise DataError(
            f"{path}: a well-formed BUFR file of a kind not read here: no radiosonde reports "
            f"(data category {SOUNDING_CATEGORY}); its messages are of data categories "
            f"{categories}"
        )
    return read_records(path, records, lambda read: read(), skipped)
