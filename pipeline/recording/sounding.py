"""Rerun recording of `verify-sounding`: the real and the predicted track, the Eq. (12)
ellipses, and the error along the ascent (map view opened on the tracks over a labelled
lat/lon grid, 3-D view, time series over the whole ascent)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pipeline.recording.common import enu_km, new_recording, save_recording, send_series
from pipeline.recording.geomap import MapFrame, fit_map, grid_labels, log_map_reference
from pipeline.stats.dispersion import ellipse_polygon

OBSERVED_RGB = (220, 60, 40)
PREDICTED_RGB = (40, 110, 220)
ELLIPSE_RGB = (240, 180, 30)
ELLIPSE_EVERY_M = 1000.0
"""Altitude spacing of the ellipses drawn. [m]"""


MAP_VIEW_PX = (780.0, 720.0)
"""Room for the map in the default layout at 1600x1000 px (left column under the note). [px]"""


def _blueprint(frame: MapFrame, t_end_s: float) -> rrb.Blueprint:
    """Note over the map (opened on the tracks) on the left; 3-D over the error along the
    whole ascent on the right; side panels collapsed."""
    whole = rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
            end=rrb.TimeRangeBoundary.absolute(seconds=float(t_end_s)),
        )
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.TextDocumentView(origin="/info", name="sounding"),
                rrb.MapView(origin="/map", name="tracks", zoom=frame.zoom),
                row_shares=[0.14, 0.86],
            ),
            rrb.Vertical(
                rrb.Spatial3DView(origin="/world", name="3-D east/north/up (km)"),
                rrb.TimeSeriesView(
                    origin="/metrics",
                    name="along the ascent [km] against flight time",
                    axis_x=whole,
                    plot_legend=rrb.PlotLegend(corner="LeftTop"),
                ),
            ),
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", play_state="following"),
    )


def record_verification(result, path: str | Path) -> Path:
    """Write OUT/recordings/verify-<stem>.rrd for one
    :class:`pipeline.verification.sounding.Verification`."""
    s = result.sounding
    tr = s.track
    lat0, lon0 = float(tr.lat[0]), float(tr.lon[0])
    ok = np.isfinite(result.lat_pred)
    table = result.table
    rings = []
    if result.ellipses is not None:
        z = table["altitude_m"].to_numpy()
        pick = (
            np.isclose(np.mod(z, ELLIPSE_EVERY_M), 0.0)
            & np.isfinite(result.ellipses.semi_east_m)
            & np.isfinite(result.ellipses.centre_lat_deg)
        )
        lat_e, lon_e = ellipse_polygon(result.ellipses)
        rings = [
            (np.c_[a, b], h) for a, b, h in zip(lat_e[pick], lon_e[pick], z[pick], strict=True)
        ]
    frame = fit_map(
        np.concatenate([tr.lat, result.lat_pred[ok], *[r[:, 0] for r, _ in rings]]),
        np.concatenate([tr.lon, result.lon_pred[ok], *[r[:, 1] for r, _ in rings]]),
        MAP_VIEW_PX,
    )
    error_km = table["error_m"].to_numpy() / 1e3
    top_error = (
        f"{error_km[np.isfinite(error_km)][-1]:.1f} km" if np.isfinite(error_km).any() else "-"
    )

    def log(rec: rr.RecordingStream) -> None:
        rec.log(
            "info",
            rr.TextDocument(
                f"**Sounding {s.path.name}** ({s.format}, station {s.station}), launch "
                f"{np.datetime_as_string(tr.time[0], 'm')} UTC. Prediction: {result.label}, "
                "along the sounding's own altitude-time profile; position error at the last "
                f"verified altitude {top_error}.\n\nObserved track red, predicted blue, "
                f"99.73 % ellipses (Eq. 12) yellow every {ELLIPSE_EVERY_M / 1e3:g} km.",
                media_type="text/markdown",
            ),
            static=True,
        )
        log_map_reference(rec, "map", frame, grid_labels(frame))
        rec.log(
            "map/observed",
            rr.GeoLineStrings(
                lat_lon=[np.c_[tr.lat, tr.lon]],
                colors=[OBSERVED_RGB],
                radii=rr.Radius.ui_points(2.0),
            ),
            static=True,
        )
        rec.log(
            "map/predicted",
            rr.GeoLineStrings(
                lat_lon=[np.c_[result.lat_pred[ok], result.lon_pred[ok]]],
                colors=[PREDICTED_RGB],
                radii=rr.Radius.ui_points(2.0),
            ),
            static=True,
        )
        rec.log(
            "map/launch",
            rr.GeoPoints(lat_lon=[[lat0, lon0]], radii=rr.Radius.ui_points(6.0)),
            static=True,
        )
        rec.log(
            "world/observed",
            rr.LineStrips3D(
                [enu_km(tr.lat, tr.lon, tr.altitude_m, lat0, lon0)], colors=[OBSERVED_RGB]
            ),
            static=True,
        )
        rec.log(
            "world/predicted",
            rr.LineStrips3D(
                [enu_km(result.lat_pred[ok], result.lon_pred[ok], tr.altitude_m[ok], lat0, lon0)],
                colors=[PREDICTED_RGB],
            ),
            static=True,
        )
        if rings:
            rec.log(
                "map/ellipses",
                rr.GeoLineStrings(lat_lon=[r for r, _ in rings], colors=[ELLIPSE_RGB]),
                static=True,
            )
            rec.log(
                "world/ellipses",
                rr.LineStrips3D(
                    [enu_km(r[:, 0], r[:, 1], np.full(len(r), h), lat0, lon0) for r, h in rings],
                    colors=[ELLIPSE_RGB],
                ),
                static=True,
            )
        time = rr.TimeColumn("flight_time", duration=table["t_s"].to_numpy())
        for entity, name, color, column in (
            ("metrics/error_km", "position error [km]", PREDICTED_RGB, "error_m"),
            ("metrics/path_km", "path flown [km]", OBSERVED_RGB, "path_m"),
            ("metrics/altitude_km", "altitude [km]", [120, 120, 120], "altitude_m"),
        ):
            style = rr.SeriesLines(names=name, colors=[color])
            send_series(rec, entity, style, time, table[column].to_numpy() / 1e3)
        balloon = enu_km(tr.lat, tr.lon, tr.altitude_m, lat0, lon0)
        t_s = result.t_s
        rec.send_columns(
            "world/balloon",
            indexes=[rr.TimeColumn("flight_time", duration=t_s)],
            columns=rr.Points3D.columns(positions=balloon),
        )

    t_end_s = float(np.nanmax(table["t_s"].to_numpy()))
    return save_recording(
        new_recording(f"verify-{s.stem}"), path, blueprint=_blueprint(frame, t_end_s), log=log
    )
