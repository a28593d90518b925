"""Rerun recording of the `verify-sounding` season summary (`recordings/verify-season.rrd`).

Per wind source (the analysis, each forecast lead, the sounding's own profile) against
altitude, as profile plots like a day's (2-D views drawn by :mod:`pipeline.recording.plot2d`,
each opening on its whole range with its legend beside the frame): the standard deviation
and the bias of the Eq. (1) velocity errors and of the position error (thick east, thin
north), the share of real positions inside the Eq. (12) ellipses of each level against the
level itself, and the number of ascents verified and cut at the data region's edge.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import xarray as xr

from pipeline.recording.common import new_recording, save_recording
from pipeline.recording.plot2d import PlotFrame, log_axes, log_curves, log_legend, nice_ticks

PLOT_HEIGHT = 50.0
"""Height of every plot frame in plot units (as a day's profiles)."""
NOTE_COLOR = (170, 170, 170)
EAST_NORTH = ([1.8, 0.7], ["thick: east", "thin: north"])
"""Widths and legend notes of an east/north pair of curves."""


@dataclass(frozen=True)
class Panel:
    """One profile plot: per source its curves (x values over the altitude grid, one width
    each), the x range, and vertical reference lines (e.g. a coverage's nominal level)."""

    entity: str
    title: str
    x_label: str
    x_lim: tuple[float, float]
    curves: list[list[np.ndarray]]
    widths: list[float]
    notes: list[str]
    references: tuple[float, ...] = ()


def _colour(source: str, i: int, n: int) -> list[int]:
    """Blue for the analysis, through purple to red for the longer leads, grey for the
    sounding's own profile."""
    if source == "sounding":
        return [150, 150, 150]
    frac = i / max(n - 2, 1)
    return [int(40 + 200 * frac), int(110 - 60 * frac), int(220 - 180 * frac)]


def _upper(values, floor: float) -> float:
    """A round upper limit over the finite ``values`` (at least ``floor``)."""
    top = max(float(np.nanmax(np.abs(np.asarray(values, dtype=np.float64)), initial=0.0)), floor)
    ticks = nice_ticks(0.0, top, target=4)
    step = ticks[1] - ticks[0]
    return float(np.ceil(top / step - 1e-9) * step)


def _pair(ds: xr.Dataset, east: str, north: str, scale: float = 1.0) -> list[list[np.ndarray]]:
    return [
        [ds[east].values[s] * scale, ds[north].values[s] * scale] for s in range(ds.sizes["source"])
    ]


def season_panels(ds: xr.Dataset) -> list[Panel]:
    """The six profile plots of summary.nc's dataset ``ds``."""
    levels = [float(v) for v in ds["level"].values]
    vel_std = _pair(ds, "e_east_std", "e_north_std")
    vel_bias = _pair(ds, "e_east_bias", "e_north_bias")
    pos_std = _pair(ds, "dx_east_std_m", "dx_north_std_m", 1e-3)
    pos_bias = _pair(ds, "dx_east_bias_m", "dx_north_bias_m", 1e-3)
    inside = ds["inside_share"].transpose("source", "altitude", "level").values
    count = [[ds["n"].values[s], ds["n_cut"].values[s]] for s in range(ds.sizes["source"])]

    def sym(curves):
        x = _upper(np.concatenate([np.ravel(c) for c in curves]), 0.1)
        return (-x, x)

    def up(curves, floor=0.1):
        return (0.0, _upper(np.concatenate([np.ravel(c) for c in curves]), floor))

    return [
        Panel("velocity_std", "Eq. (1) velocity-error std(h)", "std [m/s]", up(vel_std),
              vel_std, *EAST_NORTH),
        Panel("position_std", "position-error std(h), actual - predicted", "std [km]",
              up(pos_std), pos_std, *EAST_NORTH),
        Panel("coverage", "share of real positions inside the Eq. (12) ellipse",
              "share inside", (0.0, 1.0), [list(inside[s].T) for s in range(inside.shape[0])],
              list(np.linspace(0.7, 1.8, len(levels))),
              [f"{'thin' if k == 0 else 'thick' if k == len(levels) - 1 else 'mid'}: "
               f"{100 * lv:g} % ellipse" for k, lv in enumerate(levels)],
              tuple(levels)),
        Panel("velocity_bias", "Eq. (1) velocity-error bias(h)", "bias [m/s]", sym(vel_bias),
              vel_bias, *EAST_NORTH, (0.0,)),
        Panel("position_bias", "position-error bias(h), actual - predicted", "bias [km]",
              sym(pos_bias), pos_bias, *EAST_NORTH, (0.0,)),
        Panel("count", "ascents verified (thick) and cut at the region's edge (thin)",
              "ascents", up(count, 1.0), count, [1.8, 0.7], ["thick: verified", "thin: cut"]),
    ]  # fmt: skip


def panel_frame(panel: Panel, top_km: float) -> PlotFrame:
    return PlotFrame(panel.x_lim, (0.0, top_km), 0.8 * PLOT_HEIGHT, PLOT_HEIGHT, 24.0)


def _log_panel(rec, panel: Panel, frame: PlotFrame, alt_km, sources, colours) -> None:
    log_axes(
        rec,
        panel.entity,
        frame,
        nice_ticks(*frame.x_lim, target=5),
        nice_ticks(*frame.y_lim, target=6),
        panel.x_label,
        "altitude [km]",
    )
    if panel.references:
        rec.log(
            f"{panel.entity}/references",
            rr.LineStrips2D(
                [frame.points([x, x], frame.y_lim) for x in panel.references],
                radii=rr.Radius.ui_points(0.8),
                colors=[NOTE_COLOR],
                draw_order=0.8,
            ),
            static=True,
        )
    strips = [[frame.points(x, alt_km) for x in own] for own in panel.curves]
    log_curves(rec, panel.entity, sources, colours, strips, panel.widths)
    log_legend(
        rec,
        f"{panel.entity}/legend",
        frame,
        [*sources, *panel.notes],
        np.vstack([colours, np.tile(NOTE_COLOR, (len(panel.notes), 1))]),
    )


def _blueprint(panels: list[Panel], frames: list[PlotFrame]) -> rrb.Blueprint:
    """The note over two rows of three profile plots, each on its whole range."""
    views = [
        rrb.Spatial2DView(origin=p.entity, name=p.title, visual_bounds=f.bounds())
        for p, f in zip(panels, frames, strict=True)
    ]
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.TextDocumentView(origin="info", name="Season summary of verify-sounding"),
            rrb.Horizontal(*views[:3]),
            rrb.Horizontal(*views[3:]),
            row_shares=[0.12, 1.0, 1.0],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="hidden"),
    )


def record_season(ds: xr.Dataset, path: str | Path) -> Path:
    """Write OUT/recordings/verify-season.rrd from summary.nc's dataset ``ds``."""
    sources = [str(s) for s in ds["source"].values]
    colours = np.array([_colour(s, i, len(sources)) for i, s in enumerate(sources)], np.uint8)
    alt_km = ds["altitude"].values.astype(np.float64) / 1e3
    top_km = float(np.ceil(alt_km[-1]))
    panels = season_panels(ds)
    frames = [panel_frame(p, top_km) for p in panels]

    def log(rec: rr.RecordingStream) -> None:
        rec.log(
            "info",
            rr.TextDocument(
                f"Season summary of verify-sounding over {ds.attrs.get('soundings', '?')} real "
                f"ascents, per wind source ({', '.join(sources)}) against altitude "
                "(grey: the sounding's own wind profile).",
            ),
            static=True,
        )
        for panel, frame in zip(panels, frames, strict=True):
            _log_panel(rec, panel, frame, alt_km, sources, colours)

    return save_recording(
        new_recording("verify-season"), path, blueprint=_blueprint(panels, frames), log=log
    )
