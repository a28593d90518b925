"""A campaign day's rerun recording (DESIGN 4.4 `recordings/YYYY-MM-DD.rrd`).

Views (default blueprint): a map (launch base, zone rectangles, the predicted trajectory of
each forecast lead at its f_opt, the actual trajectory, dispersion ellipses of Morani Eq. 12
at h1, h2 and a few altitudes); the same in 3-D (local east/north/up, km) with the zone as a
prism between h1 and h2; P_hat against free lift per lead (Eqs. 14-19) with f_opt, f_bar_min,
f_bar_max and p0 marked; P_good at f_opt and the velocity-error std against altitude; the
decision of each forecast update (Sec. IV) as a log and as a table.

Display choices: P_hat is a time-series plot over a sequence timeline ``free_lift_1e-4``
(the fractional free lift F_L times 10^4: 1200 reads F_L = 0.1200), which gives real y-up
axes, a legend per lead and hover values, and is the only timeline with curves, so it is the
default one. The altitude profiles are 2-D line strips with altitude drawn upwards
(y = -altitude in km, since 2-D views point y down) and the value scaled to a 10-unit-wide
box with labelled ticks: a time-series plot would put altitude on the horizontal axis and
would need its own timeline, hiding the P_hat plot whenever it is shown.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pipeline.recording.common import (
    enu_km,
    new_recording,
    save_recording,
    send_series,
    synthetic_banner,
)
from pipeline.stats.dispersion import dispersion_ellipse, ellipse_polygon

FREE_LIFT_TIMELINE = "free_lift_1e-4"
"""Sequence timeline of the P_hat plot: round(F_L * 10^4)."""
FREE_LIFT_UNITS_PER_1 = 10_000
UPDATE_TIMELINE = "forecast_init"
"""Timestamp timeline of the decision log: the init time of each forecast update."""
EXTRA_ELLIPSE_ALTITUDES_M = (5000.0, 10000.0, 15000.0)
"""Ellipses are drawn at h1, h2 and (the grid altitudes nearest to) these. [m]"""
PROFILE_WIDTH = 10.0
"""Width of the 2-D profile plots in plot units (the value axis is scaled to it)."""
DECISION_LEVEL = {
    "confirm": rr.TextLogLevel.INFO,
    "board": rr.TextLogLevel.WARN,
    "stop": rr.TextLogLevel.ERROR,
}
ACTUAL_COLOR = (230, 40, 40)
ZONE_COLOR = (40, 160, 60)
BASE_COLOR = (20, 20, 20)


@dataclass(frozen=True)
class DayData:
    """Everything one day's recording shows; arrays indexed by lead (L), altitude (A), lift (F).

    leads_h : forecast leads, longest first (L,). [h]
    altitude_m : altitude grid (A,). [m]
    lat_pred_deg, lon_pred_deg, t_h_s : predicted trajectory of each lead at its f_opt and
        the time to reach each altitude (L, A). [deg, s]
    lat_actual_deg, lon_actual_deg : the actual trajectory (A,). [deg]
    free_lift : free-lift grid (F,); p_hat : (L, F); p_good : P_good(h) at f_opt (L, A).
    f_opt, p_opt, f_bar_min, f_bar_max, m_gas_opt_kg, dm_upper_kg, dm_lower_kg, threshold,
    decision, actual_success : the decisions.csv row of each lead (L,).
    stats_altitude_m (S,), std_east_m_s, std_north_m_s : the fitted error std of each lead's
        source (L, S). [m, m s-1]
    mean_east_m_s, mean_north_m_s : the fitted mean errors (L, S), used as the ellipse centre
        when ``bias_corrected`` ([stats] centre). [m s-1]
    zones : (lat_min, lat_max, lon_min, lon_max) rectangles [deg]; h1_m, h2_m [m]; p0.
    """

    day: np.datetime64
    site_name: str
    site_lat_deg: float
    site_lon_deg: float
    zones: tuple[tuple[float, float, float, float], ...]
    h1_m: float
    h2_m: float
    p0: float
    leads_h: np.ndarray
    altitude_m: np.ndarray
    lat_pred_deg: np.ndarray
    lon_pred_deg: np.ndarray
    t_h_s: np.ndarray
    lat_actual_deg: np.ndarray
    lon_actual_deg: np.ndarray
    free_lift: np.ndarray
    p_hat: np.ndarray
    p_good: np.ndarray
    f_opt: np.ndarray
    p_opt: np.ndarray
    f_bar_min: np.ndarray
    f_bar_max: np.ndarray
    m_gas_opt_kg: np.ndarray
    dm_upper_kg: np.ndarray
    dm_lower_kg: np.ndarray
    threshold: np.ndarray
    decision: np.ndarray
    actual_success: np.ndarray
    stats_altitude_m: np.ndarray
    std_east_m_s: np.ndarray
    std_north_m_s: np.ndarray
    synthetic: bool = False
    mean_east_m_s: np.ndarray | None = None
    mean_north_m_s: np.ndarray | None = None
    bias_corrected: bool = False

    @property
    def lead_names(self) -> list[str]:
        return [f"fc-{int(lead):02d}" for lead in self.leads_h]


def lead_colors(n: int) -> np.ndarray:
    """RGB colours from blue (longest lead) to orange (shortest), (n, 3) uint8."""
    frac = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
    blue, orange = np.array([40, 90, 220]), np.array([250, 150, 20])
    return np.round(blue + (orange - blue) * frac[:, None]).astype(np.uint8)


def free_lift_index(free_lift) -> np.ndarray:
    """Sequence values of the ``free_lift_1e-4`` timeline: round(F_L * 10^4)."""
    return np.round(np.asarray(free_lift, dtype=np.float64) * FREE_LIFT_UNITS_PER_1).astype(
        np.int64
    )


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


def _format(value: float, fmt: str) -> str:
    return "n/a" if not np.isfinite(value) else format(value, fmt)


def decision_lines(data: DayData) -> list[str]:
    """One line per forecast update: lead, decision, P_opt vs threshold, f_opt, gas mass."""
    lines = []
    for i, name in enumerate(data.lead_names):
        lines.append(
            f"{name}: {data.decision[i]}  P_opt={_format(data.p_opt[i], '.3f')} "
            f"threshold={_format(data.threshold[i], '.3f')}  f_opt={_format(data.f_opt[i], '.4f')} "
            f"M_gas_opt={_format(data.m_gas_opt_kg[i], '.1f')} kg "
            f"(dM {_format(data.dm_lower_kg[i], '+.1f')} .. "
            f"{_format(data.dm_upper_kg[i], '+.1f')} kg)"
        )
    return lines


def summary_markdown(data: DayData) -> str:
    """The decision table of the day (markdown), with the SYNTHETIC label when it applies."""
    day = str(data.day.astype("datetime64[m]")).replace("T", " ")
    head = "# SYNTHETIC WORLD - not real data\n\n" if data.synthetic else ""
    rows = [
        f"| {name} | {data.decision[i]} | {_format(data.p_opt[i], '.3f')} | "
        f"{_format(data.threshold[i], '.3f')} | {_format(data.f_opt[i], '.4f')} | "
        f"{_format(data.f_bar_min[i], '.4f')} | {_format(data.f_bar_max[i], '.4f')} | "
        f"{_format(data.m_gas_opt_kg[i], '.1f')} | {_format(data.dm_upper_kg[i], '.1f')} | "
        f"{_format(data.dm_lower_kg[i], '.1f')} | {data.actual_success[i]} |"
        for i, name in enumerate(data.lead_names)
    ]
    return (
        f"{head}## Launch {day} UTC, {data.site_name}\n\n"
        f"Zone between {data.h1_m / 1e3:g} and {data.h2_m / 1e3:g} km; p0 = {data.p0:g}.\n\n"
        "| update | decision | P_opt | threshold | f_opt | f_bar_min | f_bar_max | "
        "M_gas_opt kg | dM_upper kg | dM_lower kg | actual success |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n"
    )


def _log_map(rec: rr.RecordingStream, data: DayData, colors: np.ndarray, rings) -> None:
    rec.log(
        "map/base",
        rr.GeoPoints(
            lat_lon=[[data.site_lat_deg, data.site_lon_deg]],
            radii=rr.Radius.ui_points(7),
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
        rec.log(
            f"map/predicted/{name}",
            rr.GeoLineStrings(lat_lon=[track], radii=rr.Radius.ui_points(2), colors=[colors[i]]),
            static=True,
        )
        rec.log(
            f"map/ellipses/{name}",
            rr.GeoLineStrings(lat_lon=rings[i], radii=rr.Radius.ui_points(1), colors=[colors[i]]),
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


def _log_space(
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
        rec.log(
            f"space/predicted/{name}",
            rr.LineStrips3D([track], radii=rr.Radius.ui_points(2), colors=[colors[i]]),
            static=True,
        )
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
    std_e = np.stack([np.interp(alt_m, data.stats_altitude_m, s) for s in data.std_east_m_s])
    std_n = np.stack([np.interp(alt_m, data.stats_altitude_m, s) for s in data.std_north_m_s])
    means = {}
    if data.bias_corrected:  # the centre of P_good and f_opt ([stats] centre)
        means = {
            f"mean_{c}_m_s": np.stack([np.interp(alt_m, data.stats_altitude_m, m) for m in ms])
            for c, ms in (("east", data.mean_east_m_s), ("north", data.mean_north_m_s))
        }
    ell = dispersion_ellipse(
        data.lat_pred_deg[:, idx],
        data.lon_pred_deg[:, idx],
        data.t_h_s[:, idx],
        std_e,
        std_n,
        bias_corrected=data.bias_corrected,
        **means,
    )
    lat, lon = ellipse_polygon(ell)  # (L, S, n)
    outline = np.stack([lat, lon], axis=-1)
    ok = np.all(np.isfinite(outline), axis=(-1, -2))
    rings = [list(outline[i][ok[i]]) for i in range(len(data.leads_h))]
    ring_alt = [alt_m[ok[i]] for i in range(len(data.leads_h))]
    return rings, ring_alt


def _log_p_hat(rec: rr.RecordingStream, data: DayData, colors: np.ndarray) -> None:
    index = free_lift_index(data.free_lift)
    for i, name in enumerate(data.lead_names):
        send_series(
            rec,
            f"p_hat/{name}",
            rr.SeriesLines(names=f"P_hat {name}", colors=[colors[i]]),
            rr.TimeColumn(FREE_LIFT_TIMELINE, sequence=index),
            data.p_hat[i],
        )
        marks_f = np.array([data.f_bar_min[i], data.f_opt[i], data.f_bar_max[i]])
        marks_p = np.array([data.p0, data.p_opt[i], data.p0])
        keep = np.isfinite(marks_f) & np.isfinite(marks_p)
        send_series(
            rec,
            f"p_hat/marks/{name}",
            rr.SeriesPoints(
                names=f"f_bar_min, f_opt, f_bar_max {name}",
                colors=[colors[i]],
                markers="diamond",
                marker_sizes=6.0,
            ),
            rr.TimeColumn(FREE_LIFT_TIMELINE, sequence=free_lift_index(marks_f[keep])),
            marks_p[keep],
        )
    send_series(
        rec,
        "p_hat/p0",
        rr.SeriesLines(names=f"p0 = {data.p0:g}", colors=[[120, 120, 120]]),
        rr.TimeColumn(FREE_LIFT_TIMELINE, sequence=index[[0, -1]]),
        np.full(2, data.p0),
    )


def _profile_axes(
    rec: rr.RecordingStream, entity: str, top_km: float, x_max: float, x_label: str
) -> None:
    """Frame and labelled ticks of a 2-D profile plot: value 0..x_max across, altitude up."""
    frame = np.array([[0, 0], [PROFILE_WIDTH, 0], [PROFILE_WIDTH, -top_km], [0, -top_km], [0, 0]])
    rec.log(
        f"{entity}/axes",
        rr.LineStrips2D(
            [frame], radii=rr.Radius.ui_points(0.5), colors=[[150, 150, 150]], draw_order=0.0
        ),
        static=True,
    )
    alt_ticks = np.arange(0.0, top_km + 1e-9, 5.0)
    x_ticks = np.linspace(0.0, PROFILE_WIDTH, 3)
    positions = np.concatenate(
        [
            np.stack([np.zeros_like(alt_ticks), -alt_ticks], axis=-1),
            np.stack([x_ticks, np.full(3, 0.6)], axis=-1),
        ]
    )
    labels = [f"{a:g} km" for a in alt_ticks] + [
        f"{x_max * t / PROFILE_WIDTH:.3g}" + (f" {x_label}" if t == PROFILE_WIDTH else "")
        for t in x_ticks
    ]
    rec.log(
        f"{entity}/ticks",
        rr.Points2D(
            positions,
            labels=labels,
            show_labels=True,
            radii=rr.Radius.ui_points(2),
            colors=[[150, 150, 150]],
        ),
        static=True,
    )


def _profile_strip(values, altitude_m, x_max: float) -> np.ndarray:
    """(n, 2) plot points of a profile: value scaled to the plot width, y = -altitude in km."""
    points = np.stack(
        [np.asarray(values) * PROFILE_WIDTH / x_max, -np.asarray(altitude_m) / 1e3], axis=-1
    )
    return _finite_rows(points)


def _log_profiles(rec: rr.RecordingStream, data: DayData, colors: np.ndarray) -> None:
    top_km = float(max(data.altitude_m[-1], data.stats_altitude_m[-1])) / 1e3
    _profile_axes(rec, "profiles/p_good", top_km, 1.0, "P_good")
    std_max = float(np.nanmax([np.nanmax(data.std_east_m_s), np.nanmax(data.std_north_m_s), 1e-3]))
    std_max = float(np.ceil(std_max))
    _profile_axes(rec, "profiles/std", top_km, std_max, "m/s std (solid east, thin north)")
    for i, name in enumerate(data.lead_names):
        rec.log(
            f"profiles/p_good/{name}",
            rr.LineStrips2D(
                [_profile_strip(data.p_good[i], data.altitude_m, 1.0)],
                colors=[colors[i]],
                radii=rr.Radius.ui_points(2),
                labels=[name],
                draw_order=1.0,
            ),
            static=True,
        )
        rec.log(
            f"profiles/std/{name}",
            rr.LineStrips2D(
                [
                    _profile_strip(data.std_east_m_s[i], data.stats_altitude_m, std_max),
                    _profile_strip(data.std_north_m_s[i], data.stats_altitude_m, std_max),
                ],
                colors=[colors[i]],
                radii=[rr.Radius.ui_points(2.0), rr.Radius.ui_points(0.8)],
                labels=[f"{name} east", f"{name} north"],
                draw_order=1.0,
            ),
            static=True,
        )
    band = np.array(
        [
            [0, -data.h1_m / 1e3],
            [PROFILE_WIDTH, -data.h1_m / 1e3],
            [PROFILE_WIDTH, -data.h2_m / 1e3],
            [0, -data.h2_m / 1e3],
            [0, -data.h1_m / 1e3],
        ]
    )
    rec.log(
        "profiles/p_good/zone",
        rr.LineStrips2D(
            [band], colors=[ZONE_COLOR], radii=rr.Radius.ui_points(1), labels=["h1..h2"]
        ),
        static=True,
    )


def _log_decisions(rec: rr.RecordingStream, data: DayData) -> None:
    init = data.day - (np.asarray(data.leads_h, dtype=np.int64) * 3600).astype("timedelta64[s]")
    rec.send_columns(
        "decisions",
        indexes=[rr.TimeColumn(UPDATE_TIMELINE, timestamp=init.astype("datetime64[ns]"))],
        columns=rr.TextLog.columns(
            text=decision_lines(data),
            level=[DECISION_LEVEL.get(str(d), rr.TextLogLevel.WARN) for d in data.decision],
        ),
    )
    rec.log(
        "summary", rr.TextDocument(summary_markdown(data), media_type="text/markdown"), static=True
    )


def day_blueprint(data: DayData) -> rrb.Blueprint:
    """Map and 3-D on the left; P_hat, the profiles and the decisions on the right."""
    tag = " - SYNTHETIC" if data.synthetic else ""
    day = str(data.day.astype("datetime64[D]"))
    lat = [z[0] for z in data.zones] + [z[1] for z in data.zones] + [data.site_lat_deg]
    lon = [z[2] for z in data.zones] + [z[3] for z in data.zones] + [data.site_lon_deg]
    span_deg = max(np.ptp(lat), np.ptp(lon) * np.cos(np.radians(data.site_lat_deg)), 0.1)
    zoom = float(np.clip(np.floor(np.log2(360.0 / span_deg)) - 2.0, 3.0, 12.0))
    texts = [
        rrb.TextDocumentView(origin="summary", name=f"Decisions {day}{tag}"),
        rrb.TextLogView(origin="decisions", name="Decision log"),
    ]
    if data.synthetic:
        texts.append(rrb.TextDocumentView(origin="info", name="SYNTHETIC DATA"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.MapView(origin="map", name=f"Map {day}{tag}", zoom=zoom),
                rrb.Spatial3DView(origin="space", name=f"3-D east/north/up km{tag}"),
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(
                    origin="p_hat",
                    name=f"P_hat vs free lift x 1e4{tag}",
                    axis_y=rrb.ScalarAxis(range=(0.0, 1.0)),
                ),
                rrb.Horizontal(
                    rrb.Spatial2DView(origin="profiles/p_good", name="P_good(h) at f_opt"),
                    rrb.Spatial2DView(origin="profiles/std", name="std of velocity error (h)"),
                ),
                rrb.Tabs(*texts),
                row_shares=[2, 2, 1],
            ),
        ),
        rrb.TimePanel(timeline=FREE_LIFT_TIMELINE, state="collapsed"),
        collapse_panels=False,
    )


def write_day_recording(data: DayData, path: str | Path) -> Path:
    """Write the day's recording with its default blueprint, atomically; same data, same content."""
    colors = lead_colors(len(data.leads_h))
    rings, ring_alt = ellipse_rings(data)

    def log(rec: rr.RecordingStream) -> None:
        synthetic_banner(rec, data.synthetic)
        _log_map(rec, data, colors, rings)
        _log_space(rec, data, colors, rings, ring_alt)
        _log_p_hat(rec, data, colors)
        _log_profiles(rec, data, colors)
        _log_decisions(rec, data)

    rec = new_recording(f"day/{str(data.day.astype('datetime64[D]'))}", start_time=data.day)
    return save_recording(rec, path, blueprint=day_blueprint(data), log=log)
