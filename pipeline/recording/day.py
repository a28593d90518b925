"""A campaign day's rerun recording (DESIGN 4.4 `recordings/YYYY-MM-DD.rrd`).

The default blueprint is laid out for a mission board at 1600x1000 px, nothing to scroll:
top left the decision table of the day (per forecast update: usable in time, P_opt,
threshold, decision, f_opt, gas mass and both margins, Sec. IV and Eqs. 20-24; the
synthetic/real label; why an update gave no data); below it a map opened on the flight (the
launch base, zone rectangles, the predicted trajectory of each lead at its f_opt, the actual
trajectory, dispersion ellipses of Eq. 12 at h1, h2 and a few altitudes, over a lat/lon grid
that stays readable without map tiles) with the same in 3-D (local east/north/up, km) in a
second tab; right, P_hat against free lift in percent per lead (Eqs. 14-19) with f_opt,
f_bar_min, f_bar_max and p0 marked; below it P_good(h) at f_opt and the velocity-error std
against altitude.

The three plots are 2-D views drawn by :mod:`pipeline.recording.plot2d` (a time-series
plot would need a timeline as its x axis and label it "#1200"); each opens on its whole
range with its legend beside the frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import rerun as rr
import rerun.blueprint as rrb

from pipeline.outputs import NO_DATA, data_label, lead_source, synthetic_label
from pipeline.recording.common import (
    enu_km,
    new_recording,
    save_recording,
)
from pipeline.recording.geomap import (
    TEXT_PX,
    MapFrame,
    fit_map,
    grid_labels,
    log_map_reference,
    text_strokes,
)
from pipeline.recording.plot2d import PlotFrame, log_axes, log_curves, log_legend, nice_ticks
from pipeline.stats.dispersion import dispersion_ellipse, ellipse_polygon

EXTRA_ELLIPSE_ALTITUDES_M = (5000.0, 10000.0, 15000.0)
"""Ellipses are drawn at h1, h2 and (the grid altitudes nearest to) these. [m]"""
ACTUAL_COLOR = (230, 40, 40)
ZONE_COLOR = (40, 160, 60)
BASE_COLOR = (235, 235, 235)
NO_DATA_COLOR = (110, 110, 110)
NOTE_COLOR = (170, 170, 170)
TABLE_SHARE = 0.41
"""Height share of the decision table in the left column (the map takes the rest), plus
NOTE_SHARE per line of notes (updates without data) below the table."""
NOTE_SHARE = 0.026
LEFT_COLUMN_PX = (770.0, 890.0)
"""Room for the left column's views in the default layout at 1600x1000 px (window less
the viewer's top bar, borders and tab bars), measured on rendered screenshots."""
PLOT_HEIGHT = 50.0
"""Height of every plot frame in plot units (2-D views keep the aspect ratio)."""


@dataclass(frozen=True)
class DayData:
    """Everything one day's recording shows; arrays indexed by lead (L), altitude (A), lift (F).

    leads_h : forecast leads, longest first (L,). [h]
    altitude_m : altitude grid (A,). [m]
    lat_pred_deg, lon_pred_deg, t_h_s : predicted trajectory of each lead at its f_opt and
        the time to reach each altitude (L, A); NaN where there is none. [deg, s]
    lat_actual_deg, lon_actual_deg : the actual trajectory (A,). [deg]
    free_lift : free-lift grid (F,) [-]; p_hat : (L, F); p_good : P_good(h) at f_opt (L, A).
    f_opt, p_opt, f_bar_min, f_bar_max, m_gas_opt_kg, dm_upper_kg, dm_lower_kg, threshold :
        the decisions.csv row of each lead (L,), NaN where empty. [-, kg]
    decision : confirm | board | stop | no-data (L,); reason : why, "" if nothing to say (L,).
    usable : 1.0 / 0.0 / NaN (not told): the run was usable before the decision was due (L,).
    acting : index of the update the board acts on, the last one usable in time
        (:func:`pipeline.decision.last_usable`), -1 when none was; the actual
        trajectory is the one flown at its f_opt (the shortest lead's when none was usable).
    run_init, issued_at : each update's run init and init + dissemination delay (L,)
        datetime64[ns], NaT where not told; decision_due : launch - decision_lead_h.
    actual_success : success | failure | unknown | pending (L,).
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
    reason: np.ndarray
    usable: np.ndarray
    actual_success: np.ndarray
    stats_altitude_m: np.ndarray
    std_east_m_s: np.ndarray
    std_north_m_s: np.ndarray
    synthetic: bool = False
    mean_east_m_s: np.ndarray | None = None
    mean_north_m_s: np.ndarray | None = None
    bias_corrected: bool = False
    acting: int = -1
    run_init: np.ndarray | None = None
    issued_at: np.ndarray | None = None
    decision_due: np.datetime64 | None = None

    @property
    def lead_names(self) -> list[str]:
        return [lead_source(lead) for lead in self.leads_h]


def lead_colors(n: int) -> np.ndarray:
    """RGB colours from blue (longest lead) to orange (shortest), (n, 3) uint8."""
    frac = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
    blue, orange = np.array([40, 90, 220]), np.array([250, 150, 20])
    return np.round(blue + (orange - blue) * frac[:, None]).astype(np.uint8)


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
    return "-" if not np.isfinite(value) else format(value, fmt)


def usable_text(value: float) -> str:
    return "n/a" if not np.isfinite(value) else ("yes" if value else "**NO**")


DECISION_TEXT = {"confirm": "**CONFIRM**", "board": "board", "stop": "**STOP**"}
ACTING_MARK = "▶"
"""Marks the row of the update the board acts on in the day's table."""


def decision_text(decision: str) -> str:
    return DECISION_TEXT.get(decision, f"**{decision.upper()}**")


def utc_text(time, fmt: str = "%m-%d %H:%M") -> str:
    """A datetime64 as UTC text ("01-19 18:00"), "-" for NaT or None."""
    if time is None or np.isnat(np.datetime64(time)):
        return "-"
    return pd.Timestamp(time).strftime(fmt)


def _times(data: DayData, times) -> np.ndarray:
    n = len(data.leads_h)
    return np.full(n, np.datetime64("NaT"), "datetime64[ns]") if times is None else times


def acting_markdown(data: DayData) -> str:
    """Which update the board acts on: the last one usable before the decision was due, its
    run and issue time and its decision; or that no update was usable in time."""
    due = f"the decision due {utc_text(data.decision_due, '%Y-%m-%d %H:%M')} UTC"
    names = data.lead_names
    if data.acting < 0:
        return (
            f"**No update was usable before {due}**; the actual flight shown is "
            f"{names[-1]}'s f_opt."
        )
    i = data.acting
    run = utc_text(_times(data, data.run_init)[i], "%Y-%m-%d %H UTC")
    issued = utc_text(_times(data, data.issued_at)[i], "%Y-%m-%d %H:%M UTC")
    return (
        f"{ACTING_MARK} **The board acts on {names[i]}: {decision_text(str(data.decision[i]))}**"
        f" (run {run}, issued {issued}; the last update usable before {due}); "
        f"the actual flight (red) is at its f_opt."
    )


def summary_markdown(data: DayData) -> str:
    """The decision table of the day (markdown): the data label, which update the board acts
    on, one row per forecast update, then why each update without data has none."""
    day = str(data.day.astype("datetime64[m]")).replace("T", " ")
    label = f"**{data_label(data.synthetic)}**"
    issued = _times(data, data.issued_at)
    # a no-data update has no optimum: its f_opt is a fallback, its gas mass not a proposal
    optimum = np.where(np.asarray(data.decision) == NO_DATA, np.nan, 1.0)
    f_opt, m_gas = data.f_opt * optimum, data.m_gas_opt_kg * optimum
    rows = [
        f"| {f'**{ACTING_MARK} {name}**' if i == data.acting else name} | "
        f"{utc_text(issued[i])} | {usable_text(data.usable[i])} | "
        f"{_format(data.p_opt[i], '.3f')} | {_format(data.threshold[i], '.3f')} | "
        f"{decision_text(str(data.decision[i]))} | {_format(100 * f_opt[i], '.2f')} | "
        f"{_format(m_gas[i], '.1f')} | "
        f"{_format(data.dm_lower_kg[i], '+.1f')} | {_format(data.dm_upper_kg[i], '+.1f')} | "
        f"{data.actual_success[i]} |"
        for i, name in enumerate(data.lead_names)
    ]
    notes = [
        f"- {name} {data.decision[i]}: {data.reason[i]}"
        for i, name in enumerate(data.lead_names)
        if str(data.reason[i]).strip()
    ]
    return (
        f"### Launch {day} UTC, {data.site_name}\n\n"
        f"{label}. Zone {data.h1_m / 1e3:g}-{data.h2_m / 1e3:g} km, p0 = {data.p0:g}; "
        "gas margins keep P_hat >= p0 (Eq. 24).\n\n"
        f"{acting_markdown(data)}\n\n"
        "| update | issued UTC | usable | P_opt | threshold | decision | f_opt % | M_gas kg | "
        "dM lower kg | dM upper kg | outcome |\n"
        "|---|---|---|--:|--:|---|--:|--:|--:|--:|---|\n"
        + "\n".join(rows)
        + "\n"
        + ("\n" + "\n".join(notes) + "\n" if notes else "")
    )


def table_share(data: DayData) -> float:
    """The table's height share: room for its rows and a line per note below it."""
    notes = sum(bool(str(r).strip()) for r in data.reason)
    return min(TABLE_SHARE + NOTE_SHARE * notes, 0.55)


def map_view_px(data: DayData) -> tuple[float, float]:
    """The map view's size in the default layout (what the zoom must fit). [px]"""
    width, height = LEFT_COLUMN_PX
    return width, height * (1.0 - table_share(data)) - 40.0


def map_frame(data: DayData, rings) -> MapFrame:
    """The map's opening frame: base, zones, every trajectory and ellipse, padded."""
    lat: list[float | np.ndarray] = [
        data.site_lat_deg,
        data.lat_pred_deg.ravel(),
        data.lat_actual_deg,
    ]
    lon: list[float | np.ndarray] = [
        data.site_lon_deg,
        data.lon_pred_deg.ravel(),
        data.lon_actual_deg,
    ]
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


def _log_map(rec: rr.RecordingStream, data: DayData, colors: np.ndarray, rings) -> None:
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


def _has_data(data: DayData) -> np.ndarray:
    """Leads with a P_hat curve to draw (a no-data update has none)."""
    return np.isfinite(data.p_hat).any(axis=-1)


def _legend_names(data: DayData) -> list[str]:
    return [
        name if ok else f"{name} no data"
        for name, ok in zip(data.lead_names, _has_data(data), strict=True)
    ]


def _legend_colors(data: DayData, colors: np.ndarray) -> np.ndarray:
    return np.where(_has_data(data)[:, None], colors, np.array(NO_DATA_COLOR, dtype=np.uint8))


def p_hat_frame(free_lift) -> PlotFrame:
    """P_hat 0..1 over the free-lift grid [-], in percent."""
    f = 100 * np.asarray(free_lift, dtype=np.float64)
    return PlotFrame((float(f[0]), float(f[-1])), (0.0, 1.0), 2.0 * PLOT_HEIGHT, PLOT_HEIGHT, 26.0)


def _log_p_hat(rec: rr.RecordingStream, data: DayData, colors: np.ndarray) -> None:
    frame = p_hat_frame(data.free_lift)
    x_ticks = nice_ticks(*frame.x_lim, target=8)
    log_axes(
        rec,
        "p_hat",
        frame,
        x_ticks,
        np.linspace(0.0, 1.0, 6),
        "free lift F_L [%]",
        "P_hat",
        x_fmt="{:g} %",
    )
    pct = 100 * data.free_lift
    for i, name in enumerate(data.lead_names):
        curve = frame.points(pct, data.p_hat[i])
        if len(curve) < 2:
            continue
        rec.log(
            f"p_hat/curves/{name}",
            rr.LineStrips2D(
                [curve], radii=rr.Radius.ui_points(1.5), colors=[colors[i]], draw_order=1.0
            ),
            static=True,
        )
        opt = frame.points([100 * data.f_opt[i]], [data.p_opt[i]])
        if len(opt):
            rec.log(
                f"p_hat/f_opt/{name}",
                rr.Points2D(opt, radii=rr.Radius.ui_points(5), colors=[colors[i]], draw_order=2.0),
                static=True,
            )
        bars = [
            frame.points([100 * f, 100 * f], [data.p0 - 0.05, data.p0 + 0.05])
            for f in (data.f_bar_min[i], data.f_bar_max[i])
            if np.isfinite(f)
        ]
        if bars:
            rec.log(
                f"p_hat/f_bar/{name}",
                rr.LineStrips2D(
                    bars, radii=rr.Radius.ui_points(1.5), colors=[colors[i]], draw_order=2.0
                ),
                static=True,
            )
    rec.log(
        "p_hat/p0",
        rr.LineStrips2D(
            [frame.points(frame.x_lim, [data.p0, data.p0])],
            radii=rr.Radius.ui_points(0.8),
            colors=[NOTE_COLOR],
            draw_order=0.8,
        ),
        static=True,
    )
    notes = [f"p0 = {data.p0:g}", "dot: f_opt, P_opt", "bars: f_bar min, max"]
    log_legend(
        rec,
        "p_hat/legend",
        frame,
        _legend_names(data) + notes,
        np.vstack([_legend_colors(data, colors), np.tile(NOTE_COLOR, (len(notes), 1))]),
    )


def profile_frames(data: DayData) -> tuple[PlotFrame, PlotFrame]:
    """Frames of P_good(h) (0..1) and std(h) (0 to the largest std, rounded up), both from
    the ground to the top of the altitude grids [km]."""
    top_km = float(max(data.altitude_m[-1], data.stats_altitude_m[-1])) / 1e3
    std_max = np.nanmax([np.nanmax(data.std_east_m_s), np.nanmax(data.std_north_m_s)])
    p_good_frame, std_frame = (
        PlotFrame((0.0, x_max), (0.0, top_km), 0.8 * PLOT_HEIGHT, PLOT_HEIGHT, 20.0)
        for x_max in (1.0, float(np.ceil(max(std_max, 1e-3))))
    )
    return p_good_frame, std_frame


def _zone_lines(frame: PlotFrame, data: DayData) -> list[np.ndarray]:
    return [frame.points(frame.x_lim, [h / 1e3, h / 1e3]) for h in (data.h1_m, data.h2_m)]


def _log_profile(
    rec: rr.RecordingStream,
    entity: str,
    data: DayData,
    colors: np.ndarray,
    frame: PlotFrame,
    x_label: str,
    strips: list[list[np.ndarray]],
    widths: list[float],
    notes: list[str],
) -> None:
    """A profile plot: axes, the zone's h1 and h2, per lead ``strips`` (one radius each)."""
    log_axes(
        rec,
        entity,
        frame,
        nice_ticks(*frame.x_lim, target=5),
        nice_ticks(*frame.y_lim, target=6),
        x_label,
        "altitude [km]",
    )
    rec.log(
        f"{entity}/zone",
        rr.LineStrips2D(
            _zone_lines(frame, data),
            radii=rr.Radius.ui_points(1.0),
            colors=[ZONE_COLOR],
            draw_order=0.8,
        ),
        static=True,
    )
    log_curves(rec, entity, data.lead_names, colors, strips, widths)
    zone = f"zone {data.h1_m / 1e3:g}-{data.h2_m / 1e3:g} km"
    log_legend(
        rec,
        f"{entity}/legend",
        frame,
        [*_legend_names(data), zone, *notes],
        np.vstack(
            [_legend_colors(data, colors), [ZONE_COLOR], np.tile(NOTE_COLOR, (len(notes), 1))]
        ),
    )


def _log_profiles(rec: rr.RecordingStream, data: DayData, colors: np.ndarray) -> None:
    p_good, std = profile_frames(data)
    alt_km = data.altitude_m / 1e3
    _log_profile(
        rec,
        "profiles/p_good",
        data,
        colors,
        p_good,
        "P_good at f_opt",
        [[p_good.points(data.p_good[i], alt_km)] for i in range(len(data.leads_h))],
        [1.5],
        [],
    )
    s_km = data.stats_altitude_m / 1e3
    _log_profile(
        rec,
        "profiles/std",
        data,
        colors,
        std,
        "std of velocity error [m/s]",
        [
            [std.points(data.std_east_m_s[i], s_km), std.points(data.std_north_m_s[i], s_km)]
            for i in range(len(data.leads_h))
        ],
        [1.8, 0.7],
        ["thick: east", "thin: north"],
    )


def _log_summary(rec: rr.RecordingStream, data: DayData) -> None:
    rec.log(
        "summary", rr.TextDocument(summary_markdown(data), media_type="text/markdown"), static=True
    )


def day_blueprint(data: DayData) -> rrb.Blueprint:
    """Table over map (3-D in a second tab) on the left; P_hat over the profiles on the right;
    side panels collapsed and no time panel (everything in a day's recording is static)."""
    tag = synthetic_label(data.synthetic)
    day = str(data.day.astype("datetime64[D]"))
    zoom = map_frame(data, ellipse_rings(data)[0]).zoom
    p_good, std = profile_frames(data)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.TextDocumentView(origin="summary", name=f"Decisions {day}{tag}"),
                rrb.Tabs(
                    rrb.MapView(origin="map", name=f"Map {day}{tag}", zoom=zoom),
                    rrb.Spatial3DView(origin="space", name=f"3-D east/north/up km{tag}"),
                ),
                row_shares=[table_share(data), 1.0 - table_share(data)],
            ),
            rrb.Vertical(
                rrb.Spatial2DView(
                    origin="p_hat",
                    name=f"P_hat against free lift, per forecast update{tag}",
                    visual_bounds=p_hat_frame(data.free_lift).bounds(),
                ),
                rrb.Horizontal(
                    rrb.Spatial2DView(
                        origin="profiles/p_good",
                        name="P_good(h) at f_opt",
                        visual_bounds=p_good.bounds(),
                    ),
                    rrb.Spatial2DView(
                        origin="profiles/std",
                        name="velocity-error std(h)",
                        visual_bounds=std.bounds(),
                    ),
                ),
            ),
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="hidden"),
    )


def write_day_recording(data: DayData, path: str | Path) -> Path:
    """Write the day's recording with its default blueprint, atomically; same data, same content."""
    colors = lead_colors(len(data.leads_h))
    rings, ring_alt = ellipse_rings(data)

    def log(rec: rr.RecordingStream) -> None:
        _log_summary(rec, data)
        _log_map(rec, data, colors, rings)
        _log_space(rec, data, colors, rings, ring_alt)
        _log_p_hat(rec, data, colors)
        _log_profiles(rec, data, colors)

    rec = new_recording(f"day/{str(data.day.astype('datetime64[D]'))}", start_time=data.day)
    return save_recording(rec, path, blueprint=day_blueprint(data), log=log)
