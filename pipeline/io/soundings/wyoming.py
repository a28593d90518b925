"""University of Wyoming TEXT:LIST soundings: the fixed-width table of the weather.uwyo.edu
service (PRES [hPa], HGHT [m], TEMP [C], DRCT [deg], SKNT [knot], ...), bare or in its HTML page."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from pipeline.atmosphere.standard import geometric_altitude_m
from pipeline.errors import DataError
from pipeline.io.conventions import KNOT_M_S, ZERO_CELSIUS_K
from pipeline.io.soundings.core import Sounding, build, read_text, wind_components

_WYOMING_NEEDED = ("PRES", "HGHT", "TEMP", "DRCT", "SKNT")
_WYOMING_TITLE = re.compile(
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


def _wyoming_table(path: Path, lines: list[str]) -> tuple[list[str], list[tuple[int, int]], int]:
    """Column names, their character spans and the index of the first data line."""
    for i, line in enumerate(lines):
        names = line.split()
        if "PRES" in names and "HGHT" in names:
            ends = [m.end() for m in re.finditer(r"\S+", line)]
            starts = [0, *ends[:-1]]
            missing = [n for n in _WYOMING_NEEDED if n not in names]
            if missing:
                raise DataError(
                    f"{path}: Wyoming sounding table lacks columns {missing} (found {names})"
                )
            first = i + 1
            while first < len(lines) and not re.match(r"^\s*-?\d", lines[first]):
                first += 1  # the units line and the dashed rule
            return names, list(zip(starts, ends, strict=True)), first
    raise DataError(f"{path}: no Wyoming TEXT:LIST table (a header line with PRES and HGHT)")


def read_wyoming(path: str | Path) -> Sounding:
    """A University of Wyoming TEXT:LIST sounding: fixed-width PRES [hPa], HGHT [m], TEMP [C],
    DRCT [deg], SKNT [knot] (and more); the HTML wrapper and station block are optional."""
    path = Path(path)
    text = read_text(path)
    lines = text.replace("\r", "").split("\n")
    names, spans, first = _wyoming_table(path, lines)
    rows = []
    for line in lines[first:]:
        if not re.match(r"^\s*-?\d", line):
            break  # end of the table (</PRE>, the station block or a second sounding)
        rows.append([line[a:b].strip() for a, b in spans])
    if not rows:
        raise DataError(f"{path}: Wyoming sounding table has no data rows")
    table = {}
    for j, name in enumerate(names):
        col = np.full(len(rows), np.nan)
        for i, row in enumerate(rows):
            if row[j]:
                try:
                    col[i] = float(row[j])
                except ValueError:
                    raise DataError(
                        f"{path}: row {first + i + 1}, column {name}: "
                        f"expected a number, got {row[j]!r}"
                    ) from None
        table[name] = col
    u, v = wind_components(table["DRCT"], table["SKNT"] * KNOT_M_S)
    columns = {
        "altitude_m": geometric_altitude_m(table["HGHT"]),
        "pressure_pa": table["PRES"] * 100.0,
        "temperature_k": table["TEMP"] + ZERO_CELSIUS_K,
        "u": u,
        "v": v,
    }
    station, launch, lat, lon = "", None, None, None
    for line in lines:
        hit = _WYOMING_TITLE.search(line)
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
