"""The day's plots: P_hat against free lift (Eqs. 14-19), P_good(h) and the error std(h)."""

from __future__ import annotations

import numpy as np
import rerun as rr

from pipeline.recording.day.data import NO_DATA_COLOR, NOTE_COLOR, PLOT_HEIGHT, ZONE_COLOR, DayData
from pipeline.recording.plot2d import PlotFrame, log_axes, log_curves, log_legend, nice_ticks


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


def log_p_hat(rec: rr.RecordingStream, data: DayData, colors: np.ndarray) -> None:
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
    p_good, std = (
        PlotFrame((0.0, x_max), (0.0, top_km), 0.8 * PLOT_HEIGHT, PLOT_HEIGHT, 20.0)
        for x_max in (1.0, float(np.ceil(max(std_max, 1e-3))))
    )
    return p_good, std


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


def log_profiles(rec: rr.RecordingStream, data: DayData, colors: np.ndarray) -> None:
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
