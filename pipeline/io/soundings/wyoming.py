"""University of Wyoming soundings: TEXT:LIST (fixed-width PRES, HGHT, TEMP, DRCT, SKNT, ...
under a units line, bare or in the service's HTML page, one or many ascents) and TEXT:CSV
(a time, longitude and latitude on every level; header names with units after an underscore).
Units are read from the file, not assumed."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from pipeline.atmosphere.standard import geometric_altitude_m
from pipeline.errors import DataError
from pipeline.io.conventions import to_si
from pipeline.io.soundings.core import (
    Sounding,
    build,
    read_records,
    read_text,
    wind_components,
    with_wind_track,
)

NOMINAL_ASCENT_M_S = 5.0
"""Ascent rate assumed where a source gives no elapsed times (a radiosonde's usual). [m s-1]"""

NOMINAL = (
    f"reconstructed from the reported winds over a nominal {NOMINAL_ASCENT_M_S:g} m/s ascent "
    "(the source gives no elapsed times)"
)
"""How the positions of a Wyoming ascent without its own positions are obtained."""

_LIST_NEEDED = ("PRES", "HGHT", "TEMP", "DRCT", "SKNT")
_LIST_QUANTITY = {"PRES": "pressure", "HGHT": "height", "TEMP": "temperature", "SKNT": "wind"}
_LIST_DEFAULT_UNITS = {"PRES": "hPa", "HGHT": "m", "TEMP": "degC", "SKNT": "knot"}
_TITLE = re.compile(
    r"(?:^|<h2>)\s*(\d{5})?\s*([A-Z0-9]{3,4})?\b.*?Observations at\s+(\d{2})Z\s+"
    r"(\d{1,2})\s+(\w{3})\s+(\d{4})",
    re.IGNORECASE,
)
_MONTHS = {
    m: i
    for i, m in enumerate(
        ["jan", "feb", "mar", "apr", "may", "jun", "jul", "aug", "sep", "oct", "nov", "dec"], 1
    )
}
_CSV_COLUMNS = {
    "time": "time",
    "longitude": "longitude",
    "latitude": "latitude",
    "pressure": "pressure",
    "geopotential height": "height",
    "temperature": "temperature",
    "wind direction": "direction",
    "wind speed": "speed",
}
"""TEXT:CSV header name (before the ``_units``) -> column."""

_CSV_QUANTITY = {"pressure": "pressure", "height": "height", "temperature": "temperature"}


def is_csv(text: str) -> bool:
    """Whether ``text`` starts like a Wyoming TEXT:CSV answer."""
    first = text.lstrip().split("\n", 1)[0].lower()
    return first.startswith("time,") and "pressure_" in first and "geopotential height_" in first


def sounding_from_levels(
    path: Path, station: str, levels: dict[str, np.ndarray], fmt: str = "wyoming-csv"
) -> Sounding:
    """One ascent from per-level ``time`` (datetime64), ``latitude``, ``longitude`` [deg],
    ``pressure`` [Pa], ``height`` (geopotential) [m], ``temperature`` [K], ``direction``
    [deg], ``speed`` [m s-1]. Positions that move with time are the track; otherwise the track
    is rebuilt from the winds over a :data:`NOMINAL_ASCENT_M_S` ascent."""
    times, lat, lon = levels["time"], levels["latitude"], levels["longitude"]
    u, v = wind_components(levels["direction"], levels["speed"])
    columns = {
        "altitude_m": geometric_altitude_m(levels["height"]),
        "pressure_pa": levels["pressure"],
        "temperature_k": levels["temperature"],
        "u": u,
        "v": v,
    }
    moved = bool(np.any(np.diff(lat) != 0) or np.any(np.diff(lon) != 0))
    measured = moved and bool(np.any(np.diff(times)))
    if measured:
        columns |= {"time_s": (times - times[0]) / np.timedelta64(1, "s"), "lat": lat, "lon": lon}
    s = build(
        path,
        fmt,
        columns,
        station=station,
        launch_time=times[0],
        station_lat=float(lat[0]),
        station_lon=float(lon[0]),
        time0=times[0],
    )
    if measured:
        return s
    nominal = (columns["altitude_m"] - np.nanmin(columns["altitude_m"])) / NOMINAL_ASCENT_M_S
    return with_wind_track(s, columns["altitude_m"], nominal, NOMINAL)


def read_wyoming_csv(path: str | Path) -> Sounding:
    """A Wyoming TEXT:CSV ascent as downloaded (header ``name_units`` columns, blank values
    missing); station: the file's stem (the answer names none)."""
    from io import StringIO

    import pandas as pd

    path = Path(path)
    text = read_text(path)
    if not is_csv(text):
        raise DataError(f"{path}: not a Wyoming TEXT:CSV answer (header 'time,...,pressure_hPa')")
    header = text.lstrip().split("\n", 1)[0].strip().split(",")
    names, units = {}, {}
    for raw in header:
        name, _, unit = raw.strip().rpartition("_") if "_" in raw else (raw.strip(), "", "")
        if name in _CSV_COLUMNS:
            names[raw] = _CSV_COLUMNS[name]
            units[_CSV_COLUMNS[name]] = unit
    absent = sorted(set(_CSV_COLUMNS.values()) - set(names.values()))
    if absent:
        raise DataError(f"{path}: Wyoming TEXT:CSV without columns {absent} (header {header})")
    try:
        frame = pd.read_csv(StringIO(text.lstrip()), skipinitialspace=True, na_values=[""])
    except (ValueError, pd.errors.ParserError) as err:
        raise DataError(f"{path}: unreadable TEXT:CSV ({err})") from None
    frame = frame.rename(columns={k.strip(): v for k, v in names.items()})
    levels: dict[str, np.ndarray] = {}
    for column in _CSV_COLUMNS.values():
        values = frame[column]
        if column == "time":
            levels[column] = pd.to_datetime(values, errors="coerce").to_numpy("datetime64[ns]")
            continue
        numbers = pd.to_numeric(values, errors="coerce").to_numpy(np.float64)
        bad = values.notna() & np.isnan(numbers)
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0]) + 2
            raise DataError(f"{path}: row {row}, column {column}: {values[bad].iloc[0]!r}")
        quantity = _CSV_QUANTITY.get(column, "wind" if column == "speed" else None)
        where = f"{path}: column {column!r}"
        levels[column] = (
            numbers if quantity is None else to_si(numbers, quantity, units[column], where)
        )
    if np.isnat(levels["time"]).any():
        raise DataError(f"{path}: column 'time' holds values that are not times")
    return sounding_from_levels(path, path.stem, levels)


def _table(path: Path, lines: list[str]) -> tuple[list[str], list[str], list[tuple[int, int]], int]:
    """Column names, their units, their character spans and the index of the first data line."""
    for i, line in enumerate(lines):
        names = line.split()
        if "PRES" in names and "HGHT" in names:
            ends = [m.end() for m in re.finditer(r"\S+", line)]
            starts = [0, *ends[:-1]]
            missing = [n for n in _LIST_NEEDED if n not in names]
            if missing:
                raise DataError(f"table lacks columns {missing} (found {names})")
            first = i + 1
            units_line = lines[first].split() if first < len(lines) else []
            units = units_line if len(units_line) == len(names) else []
            while first < len(lines) and not re.match(r"^\s*-?\d", lines[first]):
                first += 1  # the units line and the dashed rule
            return names, units, list(zip(starts, ends, strict=True)), first
    raise DataError("no TEXT:LIST table (a header line with PRES and HGHT)")


def _list_sounding(path: Path, lines: list[str], offset: int) -> Sounding:
    """One TEXT:LIST ascent from its lines (``offset``: index of its first line in the file)."""
    names, units, spans, first = _table(path, lines)
    rows = []
    for line in lines[first:]:
        if not re.match(r"^\s*-?\d", line):
            break  # end of the table (</PRE>, the station block or a second sounding)
        rows.append([line[a:b].strip() for a, b in spans])
    if not rows:
        raise DataError("table has no data rows")
    table = {}
    for j, name in enumerate(names):
        col = np.full(len(rows), np.nan)
        for i, row in enumerate(rows):
            if row[j]:
                try:
                    col[i] = float(row[j])
                except ValueError:
                    raise DataError(
                        f"row {offset + first + i + 1}, column {name}: "
                        f"expected a number, got {row[j]!r}"
                    ) from None
        if name in _LIST_QUANTITY:
            unit = units[j] if units else _LIST_DEFAULT_UNITS[name]
            col = to_si(col, _LIST_QUANTITY[name], unit, f"{path}: column {name}")
        table[name] = col
    u, v = wind_components(table["DRCT"], table["SKNT"])
    columns = {
        "altitude_m": geometric_altitude_m(table["HGHT"]),
        "pressure_pa": table["PRES"],
        "temperature_k": table["TEMP"],
        "u": u,
        "v": v,
    }
    station, launch, lat, lon = "", None, None, None
    for line in lines:
        hit = _TITLE.search(line)
        if hit and launch is None:
            station = " ".join(x for x in hit.group(1, 2) if x)
            month = _MONTHS.get(hit.group(5).lower())
            if month:
                launch = np.datetime64(
                    f"{hit.group(6)}-{month:02d}-{int(hit.group(4)):02d}T{hit.group(3)}:00", "ns"
                )
        key, _, value = line.partition(":")
        if key.strip() == "Station latitude":
            lat = float(value)
        elif key.strip() == "Station longitude":
            lon = float(value)
    return build(
        path,
        "wyoming",
        columns,
        station=station or path.stem,
        launch_time=launch,
        station_lat=lat,
        station_lon=lon,
    )


def read_wyoming(path: str | Path, skipped: list[str] | None = None) -> list[Sounding]:
    """Every ascent of a University of Wyoming TEXT:LIST file (one per "Observations at"
    title; the HTML wrapper and station blocks optional). A bad ascent is left out and named
    in ``skipped``."""
    path = Path(path)
    lines = read_text(path).replace("\r", "").split("\n")
    starts = [i for i, line in enumerate(lines) if _TITLE.search(line)] or [0]
    starts[0] = 0
    sections = [lines[a:b] for a, b in zip(starts, [*starts[1:], len(lines)], strict=True)]
    if len(sections) == 1:
        try:
            return [_list_sounding(path, lines, 0)]
        except DataError as err:
            reason = str(err).removeprefix(f"{path}: ")
            raise DataError(f"{path}: Wyoming TEXT:LIST sounding: {reason}") from None
    records = [
        (f"ascent {i + 1} (line {a + 1})", (section, a))
        for i, (section, a) in enumerate(zip(sections, starts, strict=True))
    ]
    return read_records(path, records, lambda rec: _list_sounding(path, *rec), skipped)
