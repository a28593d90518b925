"""x-y plots drawn in a rerun 2-D view: a frame, a grid, labelled ticks, captions, a legend.

rerun's plots (TimeSeriesView) take a timeline as their x axis, whose ticks read "#1200"
or "+12s"; a free-lift or altitude axis therefore is drawn here with line strips and
labelled points. Data map to plot units by ``PlotFrame`` (2-D views point y down, so y is
negated); ``PlotFrame.bounds`` is the view's visual bounds, margins for the labels and the
legend included, so the view opens on the whole plot.

rerun centres a point's label on the point, so the tick labels sit at a margin outside
the frame and the legend is a column of coloured labels right of it, over no curve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

AXIS_COLOR = (170, 170, 170)
GRID_COLOR = (60, 60, 60)
LABEL_MARGIN = 0.09
"""Distance of the tick labels from the frame, as a fraction of the frame's height."""
LABEL_DROP = 0.45
"""rerun draws a label below its point: labels beside a line are raised by this many margins."""


@dataclass(frozen=True)
class PlotFrame:
    """Data ranges ``x_lim``, ``y_lim`` drawn in a ``width`` x ``height`` box (plot units)."""

    x_lim: tuple[float, float]
    y_lim: tuple[float, float]
    width: float
    height: float
    legend_width: float = 0.0
    """Room right of the frame for the legend column. [plot units]"""

    def points(self, x, y) -> np.ndarray:
        """(n, 2) plot points of data ``x``, ``y``; rows with NaN left out."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        px = (x - self.x_lim[0]) / (self.x_lim[1] - self.x_lim[0]) * self.width
        py = -(y - self.y_lim[0]) / (self.y_lim[1] - self.y_lim[0]) * self.height
        pts = np.stack(np.broadcast_arrays(px, py), axis=-1)
        return pts[np.all(np.isfinite(pts), axis=-1)]

    @property
    def margin(self) -> float:
        return LABEL_MARGIN * self.height

    def bounds(self) -> rrb.VisualBounds2D:
        """Visual bounds showing the frame, its tick labels, captions and legend."""
        m = self.margin
        return rrb.VisualBounds2D(
            x_range=(-3.2 * m, self.width + m + self.legend_width),
            y_range=(-self.height - 2.4 * m, 2.4 * m),
        )


def nice_ticks(lo: float, hi: float, target: int = 6) -> np.ndarray:
    """Round tick values (1, 2, 2.5 or 5 x 10^k apart) within [lo, hi], about ``target``."""
    raw = (hi - lo) / max(target - 1, 1)
    mag = 10.0 ** np.floor(np.log10(raw))
    step = mag * min((s for s in (1.0, 2.0, 2.5, 5.0, 10.0) if s * mag >= raw), default=10.0)
    first = np.ceil(lo / step - 1e-9) * step
    return np.round(np.arange(first, hi + step * 1e-9, step), 10) + 0.0  # no "-0"


def log_axes(
    rec: rr.RecordingStream,
    entity: str,
    frame: PlotFrame,
    x_ticks,
    y_ticks,
    x_label: str,
    y_label: str,
    x_fmt: str = "{:g}",
    y_fmt: str = "{:g}",
    x_labels: list[str] | None = None,
    y_labels: list[str] | None = None,
) -> None:
    """Frame, grid lines at the ticks, tick labels outside the frame, and both captions;
    ``x_labels``/``y_labels`` replace the formatted tick values (one per tick)."""
    x_ticks = np.asarray(x_ticks, dtype=np.float64)
    y_ticks = np.asarray(y_ticks, dtype=np.float64)
    x0, x1 = frame.x_lim
    y0, y1 = frame.y_lim
    box = frame.points([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0])
    grid = [frame.points([x, x], [y0, y1]) for x in x_ticks] + [
        frame.points([x0, x1], [y, y]) for y in y_ticks
    ]
    rec.log(
        f"{entity}/grid",
        rr.LineStrips2D(grid, radii=rr.Radius.ui_points(0.5), colors=[GRID_COLOR], draw_order=0.0),
        static=True,
    )
    rec.log(
        f"{entity}/frame",
        rr.LineStrips2D([box], radii=rr.Radius.ui_points(0.8), colors=[AXIS_COLOR], draw_order=0.5),
        static=True,
    )
    m = frame.margin
    xs = frame.points(x_ticks, np.full(x_ticks.size, y0))[:, 0]
    ys = frame.points(np.full(y_ticks.size, x0), y_ticks)[:, 1]
    positions = np.concatenate(
        [
            np.stack([xs, np.full(xs.size, 0.6 * m)], axis=-1),
            np.stack([np.full(ys.size, -1.4 * m), ys - LABEL_DROP * m], axis=-1),
            [[frame.width / 2, 1.7 * m], [-1.4 * m, -frame.height - 1.7 * m]],
        ]
    )
    labels = (
        (x_labels if x_labels is not None else [x_fmt.format(v) for v in x_ticks])
        + (y_labels if y_labels is not None else [y_fmt.format(v) for v in y_ticks])
        + [x_label, y_label]
    )
    rec.log(
        f"{entity}/ticks",
        rr.Points2D(
            positions,
            labels=labels,
            show_labels=True,
            radii=rr.Radius.ui_points(0.01),
            colors=[AXIS_COLOR],
            draw_order=0.5,
        ),
        static=True,
    )


def log_legend(
    rec: rr.RecordingStream, entity: str, frame: PlotFrame, names: list[str], colors
) -> None:
    """A column of coloured labels right of the frame, from its top down."""
    n = len(names)
    if n == 0:
        return
    step = min(frame.height / max(n, 1), 1.3 * frame.margin)
    x = frame.width + 0.5 * frame.legend_width
    positions = np.stack([np.full(n, x), -frame.height + step * (np.arange(n) + 0.5)], axis=-1)
    rec.log(
        entity,
        rr.Points2D(
            positions,
            labels=names,
            show_labels=True,
            radii=rr.Radius.ui_points(0.01),
            colors=np.asarray(colors, dtype=np.uint8)[:n],
            draw_order=2.0,
        ),
        static=True,
    )


def log_curves(
    rec: rr.RecordingStream,
    entity: str,
    names: list[str],
    colors,
    strips: list[list[np.ndarray]],
    widths: list[float],
) -> None:
    """Per name its ``strips`` (plot points, one ``widths`` entry each, e.g. thick east and
    thin north) in its colour at ``entity/curves/NAME``; strips of fewer than 2 points and
    names without any are left out."""
    for name, color, own in zip(names, colors, strips, strict=True):
        keep = [(s, w) for s, w in zip(own, widths, strict=True) if len(s) > 1]
        if keep:
            rec.log(
                f"{entity}/curves/{name}",
                rr.LineStrips2D(
                    [s for s, _ in keep],
                    radii=rr.Radius.ui_points([w for _, w in keep]),
                    colors=[color],
                    draw_order=1.0,
                ),
                static=True,
            )
