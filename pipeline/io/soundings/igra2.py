"""IGRA v2 station files of NCEI (raw ``-data.txt`` and derived ``-drvd.txt``): many
soundings per file, each a ``#`` header line followed by its levels."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.atmosphere.standard import geometric_altitude_m
from pipeline.errors import DataError
from pipeline.io.conventions import ZERO_CELSIUS_K
from pipeline.io.soundings.core import (
    Sounding,
    build,
    read_records,
    read_text,
    wind_components,
    with_wind_track,
)

ELAPSED = "reconstructed from the reported winds over the elapsed times (IGRA2 ETIME)"
"""How the positions of an IGRA2 raw sounding are obtained (it reports none)."""

# IGRA v2 format descriptions (NCEI, igra2-data-format.txt and igra2-derived-format.txt),
# 1-based inclusive columns converted to Python slices.
_IGRA_RAW_HEADER = {
    "id": (1, 12),
    "year": (13, 17),
    "month": (18, 20),
    "day": (21, 23),
    "hour": (24, 26),
    "reltime": (27, 31),
    "numlev": (32, 36),
    "lat": (55, 62),
    "lon": (63, 71),
}
_IGRA_RAW_DATA = {
    "etime": (3, 8),
    "press": (9, 15),
    "gph": (16, 21),
    "temp": (22, 27),
    "wdir": (40, 45),
    "wspd": (46, 51),
}
_IGRA_DERIVED_DATA = {
    "press": (0, 7),
    "repgph": (8, 15),
    "calcgph": (16, 23),
    "temp": (24, 31),
    "uwnd": (112, 119),
    "vwnd": (128, 135),
}
_IGRA_MISSING = -9999
_IGRA_REMOVED_BY_QC = -8888


def _igra_int(line: str, span: tuple[int, int]) -> int | None:
    text = line[span[0] : span[1]].strip()
    return int(text) if text and text.lstrip("-").isdigit() else None


def _igra_block(path: Path, lines: list[str]) -> list[tuple[str, list[str]]]:
    """(header line, data lines) of every sounding in an IGRA2 station file."""
    blocks: list[tuple[str, list[str]]] = []
    for line in lines:
        if line.startswith("#"):
            blocks.append((line, []))
        elif line.strip():
            if not blocks:
                raise DataError(f"{path}: IGRA2 data line before the first '#' header line")
            blocks[-1][1].append(line)
    return blocks


def _igra_values(path: Path, data: list[str], spec: dict[str, tuple[int, int]], scale: dict):
    """Columns of an IGRA2 block as floats, NaN for -9999/-99999 (missing) and -8888 (removed
    by IGRA's QC); returns (columns, {column: removed-by-QC mask})."""
    out, qc = {}, {}
    for name, span in spec.items():
        col = np.full(len(data), np.nan)
        qc[name] = np.zeros(len(data), dtype=bool)
        for i, line in enumerate(data):
            value = _igra_int(line, span)
            if value is None:
                text = line[span[0] : span[1]].strip()
                if text:
                    raise DataError(
                        f"{path}: IGRA2 level {line.rstrip()!r}: column {name} "
                        f"{text!r} is not an integer"
                    )
            elif value == _IGRA_REMOVED_BY_QC:
                qc[name][i] = True
            elif value not in (_IGRA_MISSING, -99999):
                col[i] = value * scale.get(name, 1.0)
        out[name] = col
    return out, qc


def read_igra2(
    path: str | Path, text: str | None = None, skipped: list[str] | None = None
) -> list[Sounding]:
    """Every sounding of an IGRA2 station file, raw (``-data.txt``) or derived (``-drvd.txt``)
    (``text``: its content, already read, e.g. from NCEI's zip; ``path`` then names it).

    Raw: PRESS [Pa], GPH [m], TEMP [C x 10], WDIR [deg], WSPD [m s-1 x 10]; derived: PRESS
    [Pa], reported/calculated GPH [m], TEMP [K x 10], UWND, VWND [m s-1 x 10]. -9999 is
    missing; -8888 (raw) marks a value removed by IGRA's quality control. A raw sounding with
    elapsed times (ETIME) and a station position gets a track reconstructed from its winds.
    A bad sounding (cut, unreadable, no usable level) is left out and named in ``skipped``.
    """
    path = Path(path)
    text = read_text(path) if text is None else text
    blocks = _igra_block(path, text.replace("\r", "").split("\n"))
    if not blocks:
        raise DataError(f"{path}: no IGRA2 header line (starting with '#')")
    records = [(f"sounding {h[1:26].strip()}", (h, data)) for h, data in blocks]
    return read_records(path, records, lambda block: _sounding(path, *block), skipped)


def _sounding(path: Path, header: str, data: list[str]) -> Sounding:
    """One IGRA2 sounding from its header line and level lines."""
    derived = len(header.rstrip()) > 80  # the derived header carries indices to col 157
    head = {k: _igra_int(header, s) for k, s in _IGRA_RAW_HEADER.items() if k != "id"}
    station = header[1:12].strip()
    if None in (head["year"], head["month"], head["day"]):
        raise DataError(f"{path}: IGRA2 header {header.rstrip()!r}: no date in columns 14-23")
    hour = head["hour"] if head["hour"] not in (None, 99) else 0
    nominal = np.datetime64(
        f"{head['year']:04d}-{head['month']:02d}-{head['day']:02d}", "ns"
    ) + np.timedelta64(hour, "h")
    launch = nominal
    rel = head["reltime"]
    if rel is not None and rel != 9999 and rel // 100 != 99:
        minute = rel % 100 if rel % 100 != 99 else 0
        launch = nominal.astype("datetime64[D]").astype("datetime64[ns]") + np.timedelta64(
            rel // 100 * 60 + minute, "m"
        )
        if launch - nominal > np.timedelta64(12, "h"):  # released the evening before
            launch -= np.timedelta64(1, "D")
    if head["numlev"] is not None and head["numlev"] != len(data):
        raise DataError(
            f"{path}: header says {head['numlev']} levels, found {len(data)} (cut short)"
        )
    if derived:
        cols, qc = _igra_values(
            path, data, _IGRA_DERIVED_DATA, {"temp": 0.1, "uwnd": 0.1, "vwnd": 0.1}
        )
        height = np.where(np.isfinite(cols["repgph"]), cols["repgph"], cols["calcgph"])
        columns = {
            "altitude_m": geometric_altitude_m(height),
            "pressure_pa": cols["press"],
            "temperature_k": cols["temp"],
            "u": cols["uwnd"],
            "v": cols["vwnd"],
        }
        flagged = qc["uwnd"] | qc["vwnd"] | (qc["repgph"] & ~np.isfinite(height))
        lat = lon = None
    else:
        cols, qc = _igra_values(path, data, _IGRA_RAW_DATA, {"temp": 0.1, "wspd": 0.1})
        u, v = wind_components(cols["wdir"], cols["wspd"])
        columns = {
            "altitude_m": geometric_altitude_m(cols["gph"]),
            "pressure_pa": cols["press"],
            "temperature_k": cols["temp"] + ZERO_CELSIUS_K,
            "u": u,
            "v": v,
        }
        flagged = qc["gph"] | qc["wdir"] | qc["wspd"]
        lat = head["lat"] / 1e4 if head["lat"] is not None else None
        lon = head["lon"] / 1e4 if head["lon"] is not None else None
    fmt = "igra2-derived" if derived else "igra2-raw"
    sounding = build(
        path,
        fmt,
        columns,
        station=station,
        launch_time=launch,
        station_lat=lat,
        station_lon=lon,
        flagged=flagged,
    )
    if not derived:  # ETIME is MMMSS: minutes and seconds since release
        etime = cols["etime"]
        elapsed = etime // 100 * 60 + etime % 100
        sounding = with_wind_track(sounding, columns["altitude_m"], elapsed, ELAPSED)
    return sounding
