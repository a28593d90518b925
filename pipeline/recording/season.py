"""Rerun recording of the `verify-sounding` season summary: per wind source, the bias and
standard deviation of the Eq. (1) velocity errors and of the position error, and the share of
real positions inside the Eq. (12) ellipses, all against altitude (the timeline)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import xarray as xr

from pipeline.recording.common import new_recording, save_recording, send_series

ALTITUDE_TIMELINE = "altitude_m"
"""The timeline of the season recording: the altitude grid [m] as a sequence."""

PANELS = (
    ("velocity_error", "Eq. (1) velocity error [m/s]: bias and std"),
    ("position_error", "position error, actual - predicted [km]: bias and std"),
    ("coverage", "share of real positions inside the Eq. (12) ellipse"),
    ("count", "ascents: verified n, cut at the data region's edge"),
)


def _colour(source: str, i: int, n: int) -> list[int]:
    """Blue for the analysis, through purple to red for the longer leads, grey for the
    sounding's own profile."""
    if source == "sounding":
        return [150, 150, 150]
    frac = i / max(n - 2, 1)
    return [int(40 + 200 * frac), int(110 - 60 * frac), int(220 - 180 * frac)]


def _blueprint(altitude_m: np.ndarray) -> rrb.Blueprint:
    """Four time-series panels over the whole altitude range."""
    whole = rrb.TimeAxis(
        view_range=rrb.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seq=int(altitude_m[0])),
            end=rrb.TimeRangeBoundary.absolute(seq=int(altitude_m[-1])),
        )
    )
    views = (rrb.TimeSeriesView(origin=o, name=n, axis_x=whole) for o, n in PANELS)
    return rrb.Blueprint(
        rrb.Grid(*views),
        rrb.TimePanel(timeline=ALTITUDE_TIMELINE, play_state="following"),
        collapse_panels=True,
    )


def record_season(ds: xr.Dataset, path: str | Path) -> Path:
    """Write OUT/recordings/verify-season.rrd from summary.nc's dataset ``ds``."""
    altitude = ds["altitude"].values.astype(np.int64)
    index = rr.TimeColumn(ALTITUDE_TIMELINE, sequence=altitude)
    sources = [str(s) for s in ds["source"].values]

    def log(rec: rr.RecordingStream) -> None:
        rec.log(
            "info/season",
            rr.TextDocument(
                f"Season summary of verify-sounding over {ds.attrs.get('soundings', '?')} real "
                f"ascents; sources {', '.join(sources)}. Timeline: altitude [m]."
            ),
            static=True,
        )
        for i, source in enumerate(sources):
            sel = ds.sel(source=source)
            colour = [_colour(source, i, len(sources))]
            series = [
                ("velocity_error/east_bias", sel["e_east_bias"], 1.0),
                ("velocity_error/east_std", sel["e_east_std"], 1.0),
                ("velocity_error/north_bias", sel["e_north_bias"], 1.0),
                ("velocity_error/north_std", sel["e_north_std"], 1.0),
                ("position_error/east_bias", sel["dx_east_bias_m"], 1e-3),
                ("position_error/east_std", sel["dx_east_std_m"], 1e-3),
                ("position_error/north_bias", sel["dx_north_bias_m"], 1e-3),
                ("position_error/north_std", sel["dx_north_std_m"], 1e-3),
                ("count/n", sel["n"], 1.0),
                ("count/cut", sel["n_cut"], 1.0),
            ]
            for level in ds["level"].values:
                series.append(
                    (f"coverage/{100 * level:g}", sel["inside_share"].sel(level=level), 1.0)
                )
            for entity, values, scale in series:
                values = np.asarray(values.values, dtype=np.float64) * scale
                style = rr.SeriesLines(names=f"{source} {entity.split('/')[1]}", colors=colour)
                send_series(rec, f"{entity}/{source}", style, index, values)

    return save_recording(
        new_recording("verify-season"), path, blueprint=_blueprint(altitude), log=log
    )
