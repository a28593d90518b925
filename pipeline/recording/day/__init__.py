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

from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

from pipeline.outputs import synthetic_label
from pipeline.recording.common import new_recording, save_recording
from pipeline.recording.day.data import DayData, lead_colors
from pipeline.recording.day.flight import ellipse_rings, log_map, log_space, map_frame
from pipeline.recording.day.plots import log_p_hat, log_profiles, p_hat_frame, profile_frames
from pipeline.recording.day.table import log_summary, table_share


def decision_views(data: DayData, day: str, tag: str):
    """The decision table, or with a launch window the window first and the best hour's
    decisions in a second tab."""
    decisions = rrb.TextDocumentView(origin="summary", name=f"Decisions {day}{tag}")
    if data.window is None:
        return decisions
    return rrb.Tabs(rrb.TextDocumentView(origin="window", name=f"Window {day}{tag}"), decisions)


def day_blueprint(data: DayData) -> rrb.Blueprint:
    """Table over map (3-D in a second tab) on the left; P_hat over the profiles on the right;
    side panels collapsed and no time panel (everything in a day's recording is static)."""
    tag = synthetic_label(data.synthetic)
    day = str(data.day.astype("datetime64[D]"))
    if data.window is not None:
        day = str(data.day.astype("datetime64[h]")).replace("T", " ") + " UTC"
    zoom = map_frame(data, ellipse_rings(data)[0]).zoom
    p_good, std = profile_frames(data)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                decision_views(data, day, tag),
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
        log_summary(rec, data)
        log_map(rec, data, colors, rings)
        log_space(rec, data, colors, rings, ring_alt)
        log_p_hat(rec, data, colors)
        log_profiles(rec, data, colors)

    rec = new_recording(f"day/{str(data.day.astype('datetime64[D]'))}", start_time=data.day)
    return save_recording(rec, path, blueprint=day_blueprint(data), log=log)
