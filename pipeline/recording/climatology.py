"""The planning climatology's recording: success rate over season week x launch hour (a heat
map), the best free lift per hour, and a calendar of the history (one row per season).

Heat map and calendar are RGB images placed on a :class:`pipeline.recording.plot2d.PlotFrame`
(one pixel a cell, scaled into plot units), with the frame's ticks and captions around them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pipeline.outputs import data_label, synthetic_label
from pipeline.recording.common import new_recording, save_recording
from pipeline.recording.plot2d import PlotFrame, log_axes, log_legend, nice_ticks

NO_DATA_RGB = (45, 45, 45)
RATE_COLOR_STOPS = np.array(
    [(72, 35, 116), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)], dtype=float
)
"""Colour of a success rate 0, 0.25, 0.5, 0.75, 1 (viridis from 0.1), linear in between."""
BEST_MARK = "◀"
SUMMARY_ROWS = 8
"""Rows of the summary table; more hours go side by side."""
FRAME_W, FRAME_H = 100.0, 60.0
"""Plot units of every frame (the views' bounds fit them)."""


@dataclass(frozen=True)
class ClimatologyData:
    """What the recording shows: dates (D,) and the start of each one's season (D,)
    datetime64[D], hours (H,), success (D, H) 1/0/NaN, f_best (D, H) [-], free_lift_range
    (min, max) [-]."""

    site_name: str
    dates: np.ndarray
    season_start: np.ndarray
    hours: np.ndarray
    success: np.ndarray
    f_best: np.ndarray
    free_lift_range: tuple[float, float]
    synthetic: bool

    @property
    def season_day(self) -> np.ndarray:
        """Days since the season's start (D,)."""
        return (self.dates - self.season_start).astype(np.int64)

    @property
    def season_week(self) -> np.ndarray:
        return self.season_day // 7

    def rate_by_hour(self) -> np.ndarray:
        """Success rate per hour over every known day (H,)."""
        return nan_mean(self.success, axis=0)

    @property
    def best_hour_index(self) -> int:
        rate = self.rate_by_hour()
        return int(np.nanargmax(rate)) if np.isfinite(rate).any() else 0


def nan_mean(values: np.ndarray, axis: int) -> np.ndarray:
    """Mean of the finite values along ``axis``; NaN where there is none."""
    ok = np.isfinite(values)
    n = ok.sum(axis=axis)
    total = np.where(ok, values, 0.0).sum(axis=axis)
    return np.where(n > 0, total / np.maximum(n, 1), np.nan)


def rate_rgb(rate) -> np.ndarray:
    """RGB uint8 (..., 3) of success rates in [0, 1]; NaN -> NO_DATA_RGB."""
    r = np.asarray(rate, dtype=float)
    x = np.clip(np.nan_to_num(r, nan=0.0), 0.0, 1.0) * (len(RATE_COLOR_STOPS) - 1)
    i = np.minimum(x.astype(int), len(RATE_COLOR_STOPS) - 2)
    w = (x - i)[..., None]
    rgb = RATE_COLOR_STOPS[i] * (1 - w) + RATE_COLOR_STOPS[i + 1] * w
    rgb[~np.isfinite(r)] = NO_DATA_RGB
    return np.round(rgb).astype(np.uint8)


def week_hour_rates(data: ClimatologyData) -> tuple[np.ndarray, np.ndarray]:
    """(season weeks (W,), success rate (H, W)) over the days of each week and hour."""
    weeks = np.unique(data.season_week)
    rate = np.full((data.hours.size, weeks.size), np.nan)
    for k, w in enumerate(weeks):
        rate[:, k] = nan_mean(data.success[data.season_week == w], axis=0)
    return weeks, rate


def calendar(data: ClimatologyData) -> tuple[list[str], int, np.ndarray]:
    """(season labels (S,), days per row, share of the hours that succeed (S, days)): one row
    per history season from its first day; NaN where no date or no known outcome."""
    seasons, row = np.unique(data.season_start, return_inverse=True)
    width = int(data.season_day.max()) + 1 if data.dates.size else 1
    share = nan_mean(data.success, axis=1)
    grid = np.full((seasons.size, width), np.nan)
    grid[row, data.season_day] = share
    return [str(s)[:7] for s in seasons], width, grid


def _log_cells(rec, entity: str, frame: PlotFrame, rgb: np.ndarray) -> None:
    """An image (rows top to bottom) filling the frame, 2 x 2 pixels a cell (rerun would
    squeeze a single row or column away)."""
    pixels = np.repeat(np.repeat(rgb, 2, axis=0), 2, axis=1)
    rows, cols = pixels.shape[:2]
    rec.log(
        entity,
        rr.Transform3D(
            translation=[0.0, -frame.height, 0.0],
            scale=[frame.width / cols, frame.height / rows, 1.0],
        ),
        static=True,
    )
    rec.log(entity, rr.Image(np.ascontiguousarray(pixels), color_model="RGB"), static=True)


def _rate_legend(rec, entity: str, frame: PlotFrame) -> None:
    levels = [1.0, 0.75, 0.5, 0.25, 0.0]
    log_legend(
        rec,
        entity,
        frame,
        [f"{v:.0%}" for v in levels] + ["no data"],
        np.vstack([rate_rgb(levels), [NO_DATA_RGB]]),
    )


def heat_frame(data: ClimatologyData) -> PlotFrame:
    """One cell per (season week, hour)."""
    n_w = np.unique(data.season_week).size
    return PlotFrame((0.0, float(n_w)), (0.0, float(data.hours.size)), FRAME_W, FRAME_H, 14.0)


def _heat_map(rec, data: ClimatologyData) -> None:
    weeks, rate = week_hour_rates(data)
    n_w, n_h = weeks.size, data.hours.size
    frame = heat_frame(data)
    _log_cells(rec, "heat_map/cells", frame, rate_rgb(rate[::-1]))
    week_ticks = index_ticks(n_w)
    rows = index_ticks(n_h)
    log_axes(
        rec,
        "heat_map",
        frame,
        week_ticks + 0.5,
        rows + 0.5,
        "week of the season",
        "launch hour UTC",
        x_labels=[f"{int(weeks[t])}" for t in week_ticks],
        y_labels=[f"{int(data.hours[i]):02d}" for i in rows],
    )
    best = data.best_hour_index
    mark = frame.points([0.0, float(n_w)], [best + 0.5, best + 0.5])
    rec.log(
        "heat_map/best_hour",
        rr.LineStrips2D(
            [mark],
            radii=rr.Radius.ui_points(1.5),
            colors=[(255, 80, 80)],
            labels=[f"best hour {int(data.hours[best]):02d} UTC"],
            draw_order=3.0,
        ),
        static=True,
    )
    _rate_legend(rec, "heat_map/legend", frame)


def index_ticks(n: int, most: int = 8) -> np.ndarray:
    """At most ``most`` evenly spaced indices of 0..n-1."""
    return np.arange(0, n, max(1, int(np.ceil(n / most))))


def hour_ticks(hours: np.ndarray) -> np.ndarray:
    """At most 8 of the window's hours, evenly spaced."""
    return hours[index_ticks(hours.size)]


def best_frame(data: ClimatologyData) -> PlotFrame:
    """Launch hour against free lift [%] over the grid's range."""
    lo, hi = data.free_lift_range
    h0, h1 = float(data.hours.min()) - 0.5, float(data.hours.max()) + 0.5
    return PlotFrame((h0, h1), (100 * lo, 100 * hi), FRAME_W, FRAME_H, 22.0)


def _best_free_lift(rec, data: ClimatologyData) -> None:
    frame = best_frame(data)
    h0, h1 = frame.x_lim
    pct = frame.y_lim
    q25, f_med, q75 = (
        np.array(
            [
                np.percentile(c[np.isfinite(c)], q) if np.isfinite(c).any() else np.nan
                for c in 100 * data.f_best.T
            ]
        )
        for q in (25, 50, 75)
    )
    rate = data.rate_by_hour()
    bars = [frame.points([h, h], [a, b]) for h, a, b in zip(data.hours, q25, q75, strict=True)]
    rec.log(
        "best_free_lift/quartiles",
        rr.LineStrips2D(
            [b for b in bars if len(b) == 2],
            radii=rr.Radius.ui_points(1.0),
            colors=[(120, 170, 230)],
            draw_order=1.0,
        ),
        static=True,
    )
    for name, values, color, width in (
        ("median", f_med, (230, 230, 90), 2.0),
        ("success_rate", pct[0] + rate * (pct[1] - pct[0]), (240, 120, 60), 1.2),
    ):
        pts = frame.points(data.hours, values)
        rec.log(
            f"best_free_lift/{name}",
            rr.LineStrips2D([pts], radii=rr.Radius.ui_points(width), colors=[color]),
            static=True,
        )
        rec.log(
            f"best_free_lift/{name}_points",
            rr.Points2D(pts, radii=rr.Radius.ui_points(2.5 * width), colors=[color]),
            static=True,
        )
    log_axes(
        rec,
        "best_free_lift",
        frame,
        hour_ticks(data.hours),
        nice_ticks(*pct, 6),
        "launch hour UTC",
        "free lift [%]",
        x_fmt="{:.0f}",
        y_fmt="{:g}",
    )
    log_legend(
        rec,
        "best_free_lift/legend",
        frame,
        ["best F_L median", "quartiles", "success rate", "(0-100 % of", "the axis)"],
        [(230, 230, 90), (120, 170, 230), (240, 120, 60), (170, 170, 170), (170, 170, 170)],
    )


def calendar_frame(data: ClimatologyData) -> PlotFrame:
    """One cell per (day of the season, season)."""
    labels, width, _ = calendar(data)
    return PlotFrame((0.0, float(width)), (0.0, float(len(labels))), FRAME_W, FRAME_H, 14.0)


def _calendar(rec, data: ClimatologyData) -> None:
    labels, width, grid = calendar(data)
    frame = calendar_frame(data)
    _log_cells(rec, "calendar/cells", frame, rate_rgb(grid[::-1]))
    log_axes(
        rec,
        "calendar",
        frame,
        index_ticks(width) + 0.5,
        np.arange(len(labels)) + 0.5,
        "day of the season (colour: share of the hours that succeed)",
        "season",
        x_labels=[f"{t}" for t in index_ticks(width)],
        y_labels=labels,
    )
    _rate_legend(rec, "calendar/legend", frame)


def summary_markdown(data: ClimatologyData) -> str:
    """Success rate and best free lift per hour, as a markdown table."""
    label = data_label(data.synthetic)
    rate = data.rate_by_hour()
    n = np.isfinite(data.success).sum(axis=0)
    best = data.best_hour_index
    cells = []
    for j, h in enumerate(data.hours):
        f = data.f_best[:, j]
        fm = f"{100 * np.median(f[np.isfinite(f)]):.1f} %" if np.isfinite(f).any() else "-"
        hour = f"**{int(h):02d} {BEST_MARK}**" if j == best else f"{int(h):02d}"
        rate_text = f"{rate[j]:.0%}" if np.isfinite(rate[j]) else "-"
        cells.append(f"{hour} | {n[j]} | {rate_text} | {fm}")
    groups = -(-len(cells) // SUMMARY_ROWS)  # hours side by side: nothing to scroll
    rows = -(-len(cells) // groups)
    lines = [
        f"### Planning climatology, {data.site_name} ({label})",
        "",
        f"{data.dates.size} history days; best hour **{int(data.hours[best]):02d} UTC** "
        f"({rate[best]:.0%} of days reach the zone with some free lift); best F_L: the "
        "median over the successful days of the middle of the free lifts that succeed.",
        "",
        "| " + " | ".join(["hour UTC | days | success | best F_L"] * groups) + " |",
        "|" + "---|" * (4 * groups),
    ]
    for r in range(rows):
        row = [
            cells[g * rows + r] if g * rows + r < len(cells) else " | | | " for g in range(groups)
        ]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def climatology_blueprint(data: ClimatologyData) -> rrb.Blueprint:
    """Heat map over the calendar left, best free lift over the summary right."""
    tag = synthetic_label(data.synthetic)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(
                    origin="heat_map",
                    name=f"Success rate: season week x launch hour{tag}",
                    visual_bounds=heat_frame(data).bounds(),
                ),
                rrb.Spatial2DView(
                    origin="calendar",
                    name="History calendar: share of the window's hours that succeed",
                    visual_bounds=calendar_frame(data).bounds(),
                ),
            ),
            rrb.Vertical(
                rrb.Spatial2DView(
                    origin="best_free_lift",
                    name="Best free lift per hour (median, quartiles) and success rate",
                    visual_bounds=best_frame(data).bounds(),
                ),
                rrb.TextDocumentView(origin="summary", name=f"Summary{tag}"),
            ),
            column_shares=[1.2, 1.0],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="hidden"),
    )


def write_climatology_recording(data: ClimatologyData, path: str | Path) -> Path:
    """Write the climatology recording atomically; same data, same content."""

    def log(rec: rr.RecordingStream) -> None:
        rec.log(
            "summary",
            rr.TextDocument(summary_markdown(data), media_type="text/markdown"),
            static=True,
        )
        _heat_map(rec, data)
        _best_free_lift(rec, data)
        _calendar(rec, data)

    return save_recording(
        new_recording("climatology"), path, blueprint=climatology_blueprint(data), log=log
    )
