"""The day's flight: the map (base, zones, trajectories, Eq. 12 ellipses) and the 3-D view."""

from __future__ import annotations

import numpy as np
import rerun as rr

from pipeline.recording.common import (
    enu_km,
)
from pipeline.recording.day.data import (
    ACTUAL_COLOR,
    BASE_COLOR,
    EXTRA_ELLIPSE_ALTITUDES_M,
    LEFT_COLUMN_PX,
    ZONE_COLOR,
    DayData,
)
from pipeline.recording.day.table import table_share
from pipeline.recording.geomap import (
    TEXT_PX,
    MapFrame,
    fit_map,
    grid_labels,
    log_map_reference,
    text_strokes,
)
from pipeline.stats.dispersion import dispersion_ellipse, ellipse_polygon


def ellipse_altitude_indices(altitude_m: np.ndarray, h1_m: float, h2_m: float) -> np.ndarray:
    """Grid indices of the ellipse altitudes: nearest to the extras, h1 and h2, unique, sorted."""
    wanted = np.array([*EXTRA_ELLIPSE_ALTITUDES_M, h1_m, h2_m])
    wanted = wanted[wanted <= altitude_m[-1]]
    return np.unique(np.abs(altitude_m[None, :] - wanted[:, None]).argmin(axis=1))


def zone_corners(zone) -> np.ndarray:
    """Closed outline (5, 2) of a (lat_min, lat_max, lon_min, lon_max) rectangle as lat, lon."""
    lat_min, lat_max, lon_min, lon_max = zone
    return np.array(
        [
            [lat_min, lon_min],
            [lat_min, lon_max],
            [lat_max, lon_max],
            [lat_max, lon_min],
            [lat_min, lon_min],
        ],
        dtype=np.float64,
    )


def _finite_rows(points: np.ndarray) -> np.ndarray:
    """The rows of an (n, k) array without NaN (a trajectory ends where it left the data)."""
    return points[np.all(np.isfinite(points), axis=-1)]


def map_view_px(data: DayData) -> tuple[float, float]:
    """The map view's size in the default layout (what the zoom must fit). [px]"""
    width, height = LEFT_COLUMN_PX
    return width, height * (1.0 - table_share(data)) - 40.0


def map_frame(data: DayData, rings) -> MapFrame:
    """The map's opening frame: base, zones, every trajectory and ellipse, padded."""
    lat: list = [data.site_lat_deg, data.lat_pred_deg.ravel(), data.lat_actual_deg]
    lon: list = [data.site_lon_deg, data.lon_pred_deg.ravel(), data.lon_actual_deg]
    for z in data.zones:
        lat += [z[0], z[1]]
        lon += [z[2], z[3]]
    for lead_rings in rings:
        for r in lead_rings:
            lat.append(r[:, 0])
            lon.append(r[:, 1])
    return fit_map(np.hstack(lat), np.hstack(lon), map_view_px(data))


def map_text(frame: MapFrame, data: DayData) -> list[np.ndarray]:
    """The base's name beside it and the grid's labels, as strokes inside the frame."""
    lo1 = frame.lon_lim[1]
    gap = 6 * frame.deg_per_px()  # 6 px
    inside = grid_labels(frame)
    # the name goes below the base when the flight heads north, above it otherwise
    track_lat = data.lat_pred_deg[np.isfinite(data.lat_pred_deg)]
    north = track_lat.size == 0 or track_lat.mean() >= data.site_lat_deg
    cap = TEXT_PX * frame.deg_per_px() * np.cos(np.radians(data.site_lat_deg))
    lat = data.site_lat_deg - 2 * gap - cap if north else data.site_lat_deg + 2 * gap
    name = text_strokes(data.site_name, lat, data.site_lon_deg, frame)
    if name and max(s[:, 1].max() for s in name) > lo1:
        name = text_strokes(data.site_name, lat, data.site_lon_deg, frame, "right")
    return inside + name


def log_map(rec: rr.RecordingStream, data: DayData, colors: np.ndarray, rings) -> None:
    frame = map_frame(data, rings)
    log_map_reference(rec, "map", frame, map_text(frame, data))
    rec.log(
        "map/base",
        rr.GeoPoints(
            lat_lon=[[data.site_lat_deg, data.site_lon_deg]],
            radii=rr.Radius.ui_points(6),
            colors=[BASE_COLOR],
        ),
        static=True,
    )
    rec.log(
        "map/zones",
        rr.GeoLineStrings(
            lat_lon=[zone_corners(z) for z in data.zones],
            radii=rr.Radius.ui_points(2.5),
            colors=[ZONE_COLOR],
        ),
        static=True,
    )
    for i, name in enumerate(data.lead_names):
        track = _finite_rows(np.stack([data.lat_pred_deg[i], data.lon_pred_deg[i]], axis=-1))
        if len(track):
            rec.log(
                f"map/predicted/{name}",
                rr.GeoLineStrings(
                    lat_lon=[track], radii=rr.Radius.ui_points(2), colors=[colors[i]]
                ),
                static=True,
            )
        if rings[i]:
            rec.log(
                f"map/ellipses/{name}",
                rr.GeoLineStrings(
                    lat_lon=rings[i], radii=rr.Radius.ui_points(1), colors=[colors[i]]
                ),
                static=True,
            )
    actual = _finite_rows(np.stack([data.lat_actual_deg, data.lon_actual_deg], axis=-1))
    rec.log(
        "map/actual",
        rr.GeoLineStrings(lat_lon=[actual], radii=rr.Radius.ui_points(2.5), colors=[ACTUAL_COLOR]),
        static=True,
    )


def _enu(data: DayData, lat, lon, alt_m) -> np.ndarray:
    return enu_km(lat, lon, alt_m, data.site_lat_deg, data.site_lon_deg)


def log_space(
    rec: rr.RecordingStream, data: DayData, colors: np.ndarray, rings, ring_alt_m
) -> None:
    rec.log("space", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(
        "space/base",
        rr.Points3D([[0.0, 0.0, 0.0]], radii=rr.Radius.ui_points(7), colors=[BASE_COLOR]),
        static=True,
    )
    edges = []
    for z in data.zones:
        c = zone_corners(z)
        bottom = _enu(data, c[:, 0], c[:, 1], data.h1_m)
        top = _enu(data, c[:, 0], c[:, 1], data.h2_m)
        edges += [bottom, top, *np.stack([bottom[:4], top[:4]], axis=1)]
    rec.log(
        "space/zone",
        rr.LineStrips3D(edges, radii=rr.Radius.ui_points(2), colors=[ZONE_COLOR]),
        static=True,
    )
    for i, name in enumerate(data.lead_names):
        track = _finite_rows(
            _enu(data, data.lat_pred_deg[i], data.lon_pred_deg[i], data.altitude_m)
        )
        if len(track):
            rec.log(
                f"space/predicted/{name}",
                rr.LineStrips3D([track], radii=rr.Radius.ui_points(2), colors=[colors[i]]),
                static=True,
            )
        if rings[i]:
            rings_3d = [
                _enu(data, r[:, 0], r[:, 1], alt)
                for r, alt in zip(rings[i], ring_alt_m[i], strict=True)
            ]
            rec.log(
                f"space/ellipses/{name}",
                rr.LineStrips3D(rings_3d, radii=rr.Radius.ui_points(1), colors=[colors[i]]),
                static=True,
            )
    actual = _finite_rows(_enu(data, data.lat_actual_deg, data.lon_actual_deg, data.altitude_m))
    rec.log(
        "space/actual",
        rr.LineStrips3D([actual], radii=rr.Radius.ui_points(2.5), colors=[ACTUAL_COLOR]),
        static=True,
    )


def ellipse_rings(data: DayData):
    """Eq. (12) ellipse outlines of each lead at the ellipse altitudes.

    Returns (rings, ring_altitudes_m): per lead a list of (n, 2) lat/lon outlines and their
    altitudes, leaving out altitudes the prediction did not reach or without statistics.
    """
    idx = ellipse_altitude_indices(data.altitude_m, data.h1_m, data.h2_m)
    alt_m = data.altitude_m[idx]

    def at_ellipse_altitudes(per_lead: np.ndarray | None) -> np.ndarray | None:
        """(L, S) statistics at the ellipse altitudes (L, E); None stays None."""
        if per_lead is None:
            return None
        return np.stack([np.interp(alt_m, data.stats_altitude_m, s) for s in per_lead])

    ell = dispersion_ellipse(
        data.lat_pred_deg[:, idx],
        data.lon_pred_deg[:, idx],
        data.t_h_s[:, idx],
        at_ellipse_altitudes(data.std_east_m_s),
        at_ellipse_altitudes(data.std_north_m_s),
        bias_corrected=data.bias_corrected,  # the centre of P_good and f_opt ([stats] centre)
        mean_east_m_s=at_ellipse_altitudes(data.mean_east_m_s),
        mean_north_m_s=at_ellipse_altitudes(data.mean_north_m_s),
    )
    lat, lon = ellipse_polygon(ell)  # (L, S, n)
    outline = np.stack([lat, lon], axis=-1)
    ok = np.all(np.isfinite(outline), axis=(-1, -2))
    rings = [list(outline[i][ok[i]]) for i in range(len(data.leads_h))]
    ring_alt = [alt_m[ok[i]] for i in range(len(data.leads_h))]
    return rings, ring_alt
