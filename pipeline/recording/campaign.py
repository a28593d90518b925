"""The campaign's rerun recording (DESIGN 4.4 `recordings/campaign.rrd`).

On a ``day`` timeline (launch datetimes), per forecast update (lead): the decision (Sec. IV:
confirm, board, stop, or no-data when the update had none) and the outcome of the actual
trajectory at f_opt (success, failure, unknown, pending) as coloured lanes, one block a day,
with a lane ``last_usable`` for the update the board acts on (Table 3's "last" row);
P_opt against its threshold; the running Brier score of P_opt as a forecast of the outcome.
Beside them a summary (the synthetic/real label, decision and outcome counts per update,
why updates had no data, the post-flight table campaign.csv of Table 3) and the decisions
as a text log. Every view opens on the whole campaign (its visible range is set in the
blueprint; rerun's default is 30 s either side of the time cursor).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import rerun as rr
import rerun.blueprint as rrb

from pipeline.io.products import outcome_value
from pipeline.outputs import data_label, lead_source, synthetic_label
from pipeline.recording.common import new_recording, save_recording, send_series
from pipeline.recording.day.data import NO_DATA_COLOR, lead_colors

DAY_TIMELINE = "day"
DECISIONS = ("confirm", "board", "stop", "no-data")
DECISION_COLORS = ((40, 170, 70), (225, 165, 30), (215, 45, 45), NO_DATA_COLOR)
DECISION_LABELS = ("C", "B", "S", "N")
OUTCOMES = ("success", "failure", "unknown", "pending")
OUTCOME_COLORS = ((40, 170, 70), (215, 45, 45), NO_DATA_COLOR, (150, 110, 200))
OUTCOME_LABELS = ("ok", "x", "?", "...")
BLOCK = np.timedelta64(18, "h")
"""Length of a day's block in the lanes (the rest of the day is a gap between blocks)."""
DECISION_LEVEL = {
    "confirm": rr.TextLogLevel.INFO,
    "board": rr.TextLogLevel.WARN,
    "stop": rr.TextLogLevel.ERROR,
    "no-data": rr.TextLogLevel.ERROR,
}
LEGEND_ROOM = 0.2
"""Room right of the last day for the plots' legends, as a fraction of the campaign."""


@dataclass(frozen=True)
class CampaignData:
    """The decisions of the campaign on a (day, lead) grid; NaN / "" where a pair is missing.

    days : launch datetimes (D,) datetime64[ns]; leads_h : (L,), longest first. [h]
    p_opt, threshold : (D, L), NaN where empty (no-data).
    decision : (D, L) confirm | board | stop | no-data; reason : (D, L) text.
    actual_success : (D, L) success | failure | unknown | pending.
    post_flight : campaign.csv (the post-flight table, Table 3).
    acting : (D,) lead index of the update the board acts on each day, the last one usable
        before the decision was due (:func:`pipeline.decision.last_usable`); -1 when none.
    """

    days: np.ndarray
    leads_h: np.ndarray
    p_opt: np.ndarray
    threshold: np.ndarray
    decision: np.ndarray
    reason: np.ndarray
    actual_success: np.ndarray
    post_flight: pd.DataFrame
    synthetic: bool = False
    acting: np.ndarray | None = None

    @property
    def lead_names(self) -> list[str]:
        return [lead_source(lead) for lead in self.leads_h]

    def acted_on(self, values: np.ndarray) -> np.ndarray:
        """Per day the value of the update the board acts on ("" when none was usable)."""
        acting = np.full(self.days.size, -1) if self.acting is None else np.asarray(self.acting)
        picked = values[np.arange(self.days.size), np.maximum(acting, 0)]
        return np.where(acting >= 0, picked, "")


def running_brier_score(p, outcome) -> np.ndarray:
    """Brier score of forecasts ``p`` of binary ``outcome`` over the days so far, along axis 0.

    BS_t = mean over days <= t with both values known of (p - o)^2; NaN before the first one.
    """
    p = np.asarray(p, dtype=np.float64)
    o = np.asarray(outcome, dtype=np.float64)
    known = np.isfinite(p) & np.isfinite(o)
    sq = np.where(known, (p - o) ** 2, 0.0)
    n = np.cumsum(known, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, np.cumsum(sq, axis=0) / np.maximum(n, 1), np.nan)


def campaign_range(days: np.ndarray, legend_room: float = LEGEND_ROOM) -> tuple:
    """(start, end) of the views' time axis [datetime64[ns]]: the first launch less half a
    day to the last block's end plus ``legend_room`` of the campaign's length."""
    days = np.asarray(days, dtype="datetime64[ns]")
    span = days[-1] - days[0] + np.timedelta64(1, "D")
    start = days[0] - np.timedelta64(12, "h")
    end = days[-1] + np.timedelta64(1, "D") + (span * legend_room).astype("timedelta64[ns]")
    return start, end


def _time_axis(days: np.ndarray) -> rrb.TimeAxis:
    start, end = campaign_range(days)
    return rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(nanos=int(start.astype(np.int64))),
            end=rrb.TimeRangeBoundary.absolute(nanos=int(end.astype(np.int64))),
        )
    )


ACTED_LANE = "last_usable"
"""The lane of the update the board acts on each day (sorted below the fc-LL lanes)."""


def _log_lanes(
    rec: rr.RecordingStream,
    root: str,
    data: CampaignData,
    days: np.ndarray,
    states: np.ndarray,
    config: rr.StateConfiguration,
) -> None:
    """One lane per lead, and one of the update the board acts on: the day's state from
    launch for BLOCK, then a gap."""
    lanes = np.column_stack([states, data.acted_on(states)])
    for j, name in enumerate([*data.lead_names, ACTED_LANE]):
        entity = f"{root}/{name}"
        rec.log(entity, config, static=True)
        for i in np.flatnonzero(lanes[:, j] != ""):
            rec.set_time(DAY_TIMELINE, timestamp=days[i])
            rec.log(entity, rr.StateChange(state=str(lanes[i, j])))
            rec.set_time(DAY_TIMELINE, timestamp=days[i] + BLOCK)
            rec.log(entity, rr.StateChange.from_fields(clear_unset=True))
    rec.reset_time()


def _series(rec, entity: str, days: np.ndarray, values: np.ndarray, style) -> None:
    """One scalar a day; NaN (an update without data) breaks the line."""
    send_series(rec, entity, style, rr.TimeColumn(DAY_TIMELINE, timestamp=days), values)


def decision_text(data: CampaignData) -> tuple[np.ndarray, list[str], list[rr.TextLogLevel]]:
    """Day, text and level of each (day, lead) decision, day-major, missing pairs left out."""
    d_idx, l_idx = np.nonzero(data.decision != "")
    names = data.lead_names
    text = []
    for i, j in zip(d_idx, l_idx, strict=True):
        p = "-" if not np.isfinite(data.p_opt[i, j]) else f"{data.p_opt[i, j]:.3f}"
        why = f"  ({data.reason[i, j]})" if str(data.reason[i, j]).strip() else ""
        text.append(
            f"{names[j]}: {data.decision[i, j]}  P_opt={p} threshold={data.threshold[i, j]:.3f}"
            f"  outcome={data.actual_success[i, j]}{why}"
        )
    level = [
        DECISION_LEVEL.get(str(data.decision[i, j]), rr.TextLogLevel.WARN)
        for i, j in zip(d_idx, l_idx, strict=True)
    ]
    return data.days[d_idx], text, level


def counts_table(data: CampaignData) -> str:
    """Markdown: per update its threshold and the number of days of each decision and
    outcome (headers as the lanes' labels), last the update the board acts on each day."""
    head = "| update | threshold | " + " | ".join((*DECISION_LABELS, *OUTCOME_LABELS)) + " |\n"
    head += "|---|--:|" + "--:|" * (len(DECISIONS) + len(OUTCOMES)) + "\n"
    lanes: list[tuple[str, np.ndarray, np.ndarray, int | None]] = [
        (data.lead_names[j], data.decision[:, j], data.actual_success[:, j], j)
        for j in range(len(data.leads_h))
    ]
    lanes.append(
        (ACTED_LANE, data.acted_on(data.decision), data.acted_on(data.actual_success), None)
    )
    rows = []
    for name, decision, outcome, j in lanes:
        thr = data.threshold[:, j] if j is not None else np.array([np.nan])
        thr_text = f"{np.nanmedian(thr):.3f}" if np.isfinite(thr).any() else "-"
        counts = [int(np.sum(decision == d)) for d in DECISIONS]
        counts += [int(np.sum(outcome == o)) for o in OUTCOMES]
        rows.append(f"| {name} | {thr_text} | " + " | ".join(map(str, counts)) + " |")
    return head + "\n".join(rows) + "\n"


def _cell(value) -> str:
    if isinstance(value, float | np.floating):
        return "-" if not np.isfinite(value) else f"{value:.3g}"
    return str(value)


def markdown_table(table: pd.DataFrame) -> str:
    """A DataFrame as a markdown table, floats to 3 significant digits, NaN as '-'."""
    head = "| " + " | ".join(map(str, table.columns)) + " |\n|" + "---|" * table.shape[1] + "\n"
    body = ["| " + " | ".join(_cell(v) for v in row) + " |" for row in table.itertuples(False)]
    return head + "\n".join(body) + "\n"


def summary_markdown(data: CampaignData) -> str:
    """The campaign's label, dates, the lanes' key, counts and why updates had no data."""
    days = np.asarray(data.days, dtype="datetime64[D]")
    label = f"**{data_label(data.synthetic)}**"
    span = f"{days[0]} to {days[-1]}, {days.size} launch days" if days.size else "no days"
    d_idx, l_idx = np.nonzero(data.decision == "no-data")
    no_data = [
        f"- {days[i]} {data.lead_names[j]}: {data.reason[i, j] or 'no reason given'}"
        for i, j in zip(d_idx, l_idx, strict=True)
    ]
    key = ", ".join(
        f"{a} {b}"
        for a, b in zip((*DECISION_LABELS, *OUTCOME_LABELS), (*DECISIONS, *OUTCOMES), strict=True)
    )
    return (
        f"### Campaign {span}\n\n{label}\n\nDays per update ({key}); {ACTED_LANE} is "
        "the update the board acts on each day, the last one usable before the decision "
        "was due:\n\n"
        + counts_table(data)
        + ("\n**Updates without data**\n\n" + "\n".join(no_data) + "\n" if no_data else "")
    )


def post_flight_markdown(data: CampaignData) -> str:
    """The post-flight table (campaign.csv, Table 3) with the data label."""
    label = data_label(data.synthetic)
    shown = data.post_flight.drop(columns=["synthetic"], errors="ignore")
    return f"### Post-flight table ({label})\n\n" + markdown_table(shown)


def campaign_blueprint(data: CampaignData) -> rrb.Blueprint:
    """Decision and outcome lanes over P_opt and Brier plots (tabs), all on the campaign's
    range; the summary and log right; side panels collapsed."""
    tag = synthetic_label(data.synthetic)
    axis = _time_axis(data.days)
    brier_max = np.nanmax(
        running_brier_score(data.p_opt, outcome_value(data.actual_success)), initial=0.0
    )
    brier_top = float(max(0.1, np.ceil(np.nan_to_num(brier_max) * 10) / 10))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.StateTimelineView(
                    origin="decision",
                    name="Decision per forecast update (last_usable: the one the board acts "
                    "on): C confirm, B board, S stop, N no data" + tag,
                    time_view=axis,
                ),
                rrb.StateTimelineView(
                    origin="outcome",
                    name="Outcome at f_opt: ok success, x failure, ? unknown, ... pending",
                    time_view=axis,
                ),
                rrb.Tabs(
                    rrb.TimeSeriesView(
                        origin="/",
                        contents=["/p_opt/**", "/threshold/**"],
                        name="P_opt (thick) and threshold (thin) per update",
                        axis_x=axis,
                        axis_y=rrb.ScalarAxis(range=(0.0, 1.03)),
                        plot_legend=rrb.PlotLegend(corner="RightTop"),
                    ),
                    rrb.TimeSeriesView(
                        origin="brier",
                        name="Running Brier score of P_opt",
                        axis_x=axis,
                        axis_y=rrb.ScalarAxis(range=(0.0, brier_top)),
                        plot_legend=rrb.PlotLegend(corner="RightTop"),
                    ),
                ),
                row_shares=[1.3, 1.3, 1.0],
            ),
            rrb.Tabs(
                rrb.TextDocumentView(origin="summary", name=f"Summary{tag}"),
                rrb.TextDocumentView(origin="post_flight", name="Post-flight"),
                rrb.TextLogView(origin="decisions", name="Log"),
            ),
            column_shares=[2.0, 1.0],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=DAY_TIMELINE, state="hidden", play_state="following"),
    )


def write_campaign_recording(data: CampaignData, path: str | Path) -> Path:
    """Write the campaign recording (``day`` timeline) atomically; same data, same content."""
    colors = lead_colors(len(data.leads_h))
    days = np.asarray(data.days, dtype="datetime64[ns]")
    brier = running_brier_score(data.p_opt, outcome_value(data.actual_success))
    decisions = rr.StateConfiguration(
        values=DECISIONS, labels=DECISION_LABELS, colors=DECISION_COLORS
    )
    outcomes = rr.StateConfiguration(values=OUTCOMES, labels=OUTCOME_LABELS, colors=OUTCOME_COLORS)

    def log(rec: rr.RecordingStream) -> None:
        rec.log(
            "summary",
            rr.TextDocument(summary_markdown(data), media_type="text/markdown"),
            static=True,
        )
        rec.log(
            "post_flight",
            rr.TextDocument(post_flight_markdown(data), media_type="text/markdown"),
            static=True,
        )
        _log_lanes(rec, "decision", data, days, data.decision, decisions)
        _log_lanes(rec, "outcome", data, days, data.actual_success, outcomes)
        for j, name in enumerate(data.lead_names):
            c = [colors[j]]
            _series(
                rec,
                f"p_opt/{name}",
                days,
                data.p_opt[:, j],
                rr.SeriesLines(names=f"P_opt {name}", colors=c, widths=2.0),
            )
            _series(
                rec,
                f"threshold/{name}",
                days,
                data.threshold[:, j],
                # one name for all: the plot's legend groups them in one entry
                rr.SeriesLines(names="thresholds (thin)", colors=c, widths=0.75),
            )
            _series(
                rec,
                f"brier/{name}",
                days,
                brier[:, j],
                rr.SeriesLines(names=f"Brier {name}", colors=c, widths=1.5),
            )
        log_days, text, level = decision_text(data)
        rec.send_columns(
            "decisions",
            indexes=[rr.TimeColumn(DAY_TIMELINE, timestamp=log_days)],
            columns=rr.TextLog.columns(text=text, level=level),
        )

    return save_recording(
        new_recording("campaign", start_time=days[0] if days.size else None),
        path,
        blueprint=campaign_blueprint(data),
        log=log,
    )
