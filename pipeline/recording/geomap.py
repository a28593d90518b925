"""Framing of rerun's map view: the extent to show, the zoom that fits it, and a reference
drawn on the map (lat/lon grid with labels, place names) for when no tiles load.

rerun's map view takes a zoom level from the blueprint and centres itself on the bounding
box of what it shows; the grid spans exactly the framed extent, so that box, and with it
the centre, is the extent's. Map tiles are 256 px wide and zoom z shows the world 256 2^z
px wide (Web Mercator, as OpenStreetMap). GeoPoints carry no labels in rerun 0.41, so text
is drawn as strokes of a Hershey vector font (the Hershey-Fonts package).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import rerun as rr

TILE_PX = 256
MAP_GRID_COLOR = (75, 75, 75)
MAP_TEXT_COLOR = (200, 200, 200)
PAD_FRACTION = 0.06
"""Room around the data on each side, as a fraction of the extent."""
TEXT_PX = 13.0
"""Cap height of the map's text on screen. [px]"""
MIN_SPAN_DEG = 0.05


def _mercator_y(lat_deg) -> np.ndarray:
    return np.log(np.tan(np.pi / 4 + np.radians(np.asarray(lat_deg, dtype=np.float64)) / 2))


@dataclass(frozen=True)
class MapFrame:
    """What the map view opens on: [lat_min, lat_max] x [lon_min, lon_max] and the zoom that
    shows it whole in a view of ``view_px`` (width, height) pixels."""

    lat_lim: tuple[float, float]
    lon_lim: tuple[float, float]
    zoom: float
    view_px: tuple[float, float]

    @property
    def centre(self) -> tuple[float, float]:
        """Centre of the bounding box (what the viewer centres on). [deg lat, deg lon]"""
        return (sum(self.lat_lim) / 2, sum(self.lon_lim) / 2)

    def deg_per_px(self) -> float:
        """Degrees of longitude per screen pixel at the zoom."""
        return 360.0 / (TILE_PX * 2.0**self.zoom)

    def visible(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The lat and lon ranges on screen when the view is centred on ``centre``."""
        lat_c, lon_c = self.centre
        half_lon = self.view_px[0] / 2 * self.deg_per_px()
        y_c = float(_mercator_y(lat_c))
        half_y = self.view_px[1] / 2 * 2 * np.pi / (TILE_PX * 2.0**self.zoom)
        lat = np.degrees(2 * np.arctan(np.exp([y_c - half_y, y_c + half_y])) - np.pi / 2)
        return (float(lat[0]), float(lat[1])), (lon_c - half_lon, lon_c + half_lon)


def fit_map(lat_deg, lon_deg, view_px: tuple[float, float]) -> MapFrame:
    """The frame enclosing every finite (lat, lon) given, padded, and the largest zoom at
    which it fits a view of ``view_px`` pixels."""
    lat = np.asarray(lat_deg, dtype=np.float64).ravel()
    lon = np.asarray(lon_deg, dtype=np.float64).ravel()
    ok = np.isfinite(lat) & np.isfinite(lon)
    lat, lon = lat[ok], lon[ok]
    lat_c, lon_c = (lat.min() + lat.max()) / 2, (lon.min() + lon.max()) / 2
    half_lat = max(np.ptp(lat), MIN_SPAN_DEG) * (0.5 + PAD_FRACTION)
    half_lon = max(np.ptp(lon), MIN_SPAN_DEG) * (0.5 + PAD_FRACTION)
    lat_lim = (float(lat_c - half_lat), float(lat_c + half_lat))
    lon_lim = (float(lon_c - half_lon), float(lon_c + half_lon))
    w, h = view_px
    zoom_lon = np.log2(w * 360.0 / (TILE_PX * (lon_lim[1] - lon_lim[0])))
    dy = float(np.diff(_mercator_y(lat_lim))[0])
    zoom_lat = np.log2(h * 2 * np.pi / (TILE_PX * dy))
    return MapFrame(lat_lim, lon_lim, float(min(zoom_lon, zoom_lat)), (float(w), float(h)))


def grid_step(span_deg: float, target: int = 5) -> float:
    """A round grid spacing giving about ``target`` lines over ``span_deg``. [deg]"""
    for step in (0.05, 0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0):
        if span_deg / step <= target:
            return step
    return 20.0


def grid_lines(frame: MapFrame, n: int = 40) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """Parallels and meridians at a round spacing inside the frame, plus the frame's outline.

    Returns (lines as (n, 2) lat/lon, the parallels' latitudes, the meridians' longitudes).
    """
    (la0, la1), (lo0, lo1) = frame.lat_lim, frame.lon_lim
    step = grid_step(max(la1 - la0, lo1 - lo0))
    lats = np.arange(np.ceil(la0 / step), np.floor(la1 / step) + 1) * step
    lons = np.arange(np.ceil(lo0 / step), np.floor(lo1 / step) + 1) * step
    along_lon, along_lat = np.linspace(lo0, lo1, n), np.linspace(la0, la1, n)
    lines = [np.stack([np.full(n, la), along_lon], axis=-1) for la in lats]
    lines += [np.stack([along_lat, np.full(n, lo)], axis=-1) for lo in lons]
    outline = np.array([[la0, lo0], [la0, lo1], [la1, lo1], [la1, lo0], [la0, lo0]])
    return [*lines, outline], lats, lons


def degree_label(value: float, positive: str, negative: str) -> str:
    """'40.5N', '9.7E', '3W' (the vector font has no degree sign)."""
    return f"{abs(value):g}{positive if value >= 0 else negative}"


def grid_labels(frame: MapFrame) -> list[np.ndarray]:
    """The grid's labels as strokes: each parallel's at the frame's west edge, each
    meridian's at its south edge, 6 px inside; labels that would leave the frame are left
    out."""
    _, lats, lons = grid_lines(frame)
    (la0, la1), (lo0, lo1) = frame.lat_lim, frame.lon_lim
    gap = 6 * frame.deg_per_px()
    labels = [
        text_strokes(degree_label(lat, "N", "S"), lat + gap, lo0 + gap, frame) for lat in lats
    ] + [text_strokes(degree_label(lon, "E", "W"), la0 + gap, lon + gap, frame) for lon in lons]
    return [
        stroke
        for label in labels
        if label
        and min(s[:, 0].min() for s in label) >= la0
        and max(s[:, 0].max() for s in label) <= la1
        and max(s[:, 1].max() for s in label) <= lo1
        for stroke in label
    ]


@lru_cache(maxsize=1)
def _font():
    from HersheyFonts import HersheyFonts

    font = HersheyFonts()
    font.load_default_font("futural")
    font.normalize_rendering(1.0)
    return font


CAP_HEIGHT = 0.75
"""Cap height of the normalised font, from its base line at y = 0.25. [font units]"""


def text_strokes(
    text: str, lat_deg: float, lon_deg: float, frame: MapFrame, align: str = "left"
) -> list[np.ndarray]:
    """``text`` as (n, 2) lat/lon strokes, its base line starting (``align="left"``), centred
    or ending ("right") at (lat, lon), TEXT_PX high on screen at the frame's zoom."""
    strokes = [np.asarray(s, dtype=np.float64) for s in _font().strokes_for_text(text)]
    if not strokes:
        return []
    width = max(s[:, 0].max() for s in strokes)
    shift = {"left": 0.0, "centre": width / 2, "right": width}[align]
    deg_per_unit = TEXT_PX / CAP_HEIGHT * frame.deg_per_px()
    cos_lat = np.cos(np.radians(lat_deg))
    return [
        np.stack(
            [
                lat_deg + (s[:, 1] - 0.25) * deg_per_unit * cos_lat,
                lon_deg + (s[:, 0] - shift) * deg_per_unit,
            ],
            axis=-1,
        )
        for s in strokes
    ]


def log_map_reference(
    rec: rr.RecordingStream, root: str, frame: MapFrame, text: list[np.ndarray]
) -> None:
    """The map's reference for when no tiles load: the grid of ``frame`` at ``root/grid``
    and ``text`` (strokes, e.g. :func:`grid_labels`) at ``root/labels``."""
    grid, _, _ = grid_lines(frame)
    rec.log(
        f"{root}/grid",
        rr.GeoLineStrings(lat_lon=grid, radii=rr.Radius.ui_points(0.6), colors=[MAP_GRID_COLOR]),
        static=True,
    )
    rec.log(
        f"{root}/labels",
        rr.GeoLineStrings(lat_lon=text, radii=rr.Radius.ui_points(0.7), colors=[MAP_TEXT_COLOR]),
        static=True,
    )
