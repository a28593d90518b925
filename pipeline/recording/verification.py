"""Rerun recording of `verify-decisions` (`recordings/verification.rrd`, DESIGN 4.7).

A text table of the scores (in sample against out of sample, campaign) over four x-y
plots drawn by :mod:`pipeline.recording.plot2d`: the CORP reliability curves with the
consistency band of the out-of-sample history, the ROC curves, the relative economic value
of acting on P_opt against the cost/loss ratio (the thresholds' operating points marked),
and the ellipse coverage against nominal in [h1, h2] per lead.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import rerun as rr
import rerun.blueprint as rrb

from pipeline.outputs import synthetic_label
from pipeline.recording.common import new_recording, save_recording
from pipeline.recording.plot2d import PlotFrame, log_axes, log_curves, log_legend, nice_ticks

PLOT = 50.0
SAMPLES = ("history_cv", "history_in_sample", "campaign")
COLOURS = np.array([[60, 140, 230], [170, 170, 170], [230, 70, 60]], np.uint8)
BAND_COLOUR = (240, 190, 110)
MARK_COLOUR = (250, 230, 120)
NO_POINTS = np.empty((0, 2))
"""The strip of a curve without data (log_curves leaves it out)."""


@dataclass(frozen=True)
class VerificationData:
    """The tables of `verify-decisions` (OUT/verify/*.csv) and labels."""

    report: pd.DataFrame
    reliability: pd.DataFrame
    roc: pd.DataFrame
    value: pd.DataFrame
    indices: pd.DataFrame
    ellipses: pd.DataFrame
    energy: pd.DataFrame
    synthetic: bool
    site: str


def _pooled(df: pd.DataFrame, sample: str) -> pd.DataFrame:
    if df.empty:
        return df
    return df[(df["sample"] == sample) & (df["lead_h"].astype(str) == "all")]


def _step(x, y) -> tuple[np.ndarray, np.ndarray]:
    """A right-continuous step curve through (x, y) up to x = 1."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    xs = np.concatenate([np.repeat(x, 2)[1:], [1.0]])
    return xs, np.repeat(y, 2)


def summary_markdown(data: VerificationData) -> str:
    """The pooled scores as a markdown table, and the counts of the decision table."""
    tag = synthetic_label(data.synthetic and "synthetic" not in data.site.lower())
    lines = [
        f"### Decision verification: {data.site}{tag}",
        "95 % week-block bootstrap intervals, all leads pooled; history_cv: leave one winter out",
        "",
        "| sample | n | Brier | BSS | MCB | DSC | UNC | AUC | confirm (ok) | stop (failed) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in SAMPLES:
        r = _pooled(data.report, s)
        if not len(r) or not r["n"].iloc[0]:
            lines.append(f"| {s} | 0 | | | | | | | | |")
            continue
        r = r.iloc[0]
        lines.append(
            f"| {s} | {int(r['n'])} | {r['brier']:.3f} [{r['brier_lo']:.3f}, "
            f"{r['brier_hi']:.3f}] | {r['bss']:.2f} [{r['bss_lo']:.2f}, {r['bss_hi']:.2f}] | "
            f"{r['mcb']:.3f} | {r['dsc']:.3f} | {r['unc']:.3f} | {r['auc']:.3f} "
            f"[{r['auc_lo']:.3f}, {r['auc_hi']:.3f}] | {int(r['n_confirm'])} "
            f"({int(r['n_confirm_success'])}) | {int(r['n_stop'])} ({int(r['n_stop_failure'])}) |"
        )
    return "\n".join(lines)


def _unit_frame() -> PlotFrame:
    return PlotFrame((0.0, 1.0), (0.0, 1.0), PLOT, PLOT, 30.0)


def _value_frame() -> PlotFrame:
    """Relative value from -0.2 (worse than climatology, clipped) to 1 (perfect)."""
    return PlotFrame((0.0, 1.0), (-0.2, 1.0), PLOT, PLOT, 30.0)


def _log_reliability(rec, data: VerificationData, frame: PlotFrame) -> None:
    e = "reliability"
    ticks = nice_ticks(0.0, 1.0, 6)
    log_axes(rec, e, frame, ticks, ticks, "P_opt", "recalibrated (CEP)")
    rec.log(f"{e}/diagonal", rr.LineStrips2D([frame.points([0, 1], [0, 1])],
            radii=rr.Radius.ui_points(0.6), colors=[(120, 120, 120)]), static=True)  # fmt: skip
    cv = _pooled(data.reliability, "history_cv")
    if len(cv):
        for name in ("band_lo", "band_hi"):
            rec.log(f"{e}/band/{name}", rr.LineStrips2D([frame.points(*_step(cv["p"], cv[name]))],
                    radii=rr.Radius.ui_points(0.7), colors=[BAND_COLOUR], draw_order=0.9),
                    static=True)  # fmt: skip
    strips = []
    for s in SAMPLES:
        r = _pooled(data.reliability, s)
        strips.append([frame.points(*_step(r["p"], r["cep"]))] if len(r) else [NO_POINTS])
    log_curves(rec, e, list(SAMPLES), COLOURS, strips, [1.6])
    log_legend(rec, f"{e}/legend", frame, [*SAMPLES, "band: 90 % if calibrated (cv)"],
               np.vstack([COLOURS, [BAND_COLOUR]]))  # fmt: skip


def _log_roc(rec, data: VerificationData, frame: PlotFrame) -> None:
    e = "roc"
    ticks = nice_ticks(0.0, 1.0, 6)
    log_axes(rec, e, frame, ticks, ticks, "false-alarm rate", "hit rate")
    rec.log(f"{e}/diagonal", rr.LineStrips2D([frame.points([0, 1], [0, 1])],
            radii=rr.Radius.ui_points(0.6), colors=[(120, 120, 120)]), static=True)  # fmt: skip
    strips, names = [], []
    for s in SAMPLES:
        r = _pooled(data.roc, s)
        auc = _pooled(data.report, s)
        strips.append([frame.points(r["pofd"], r["pod"])] if len(r) else [NO_POINTS])
        names.append(f"{s} AUC {auc['auc'].iloc[0]:.3f}" if len(auc) and auc["n"].iloc[0] else s)
    log_curves(rec, e, list(SAMPLES), COLOURS, strips, [1.6])
    log_legend(rec, f"{e}/legend", frame, names, COLOURS)


def _log_value(rec, data: VerificationData, frame: PlotFrame) -> None:
    e = "value"
    log_axes(rec, e, frame, nice_ticks(0.0, 1.0, 6), nice_ticks(-0.2, 1.0, 7),
             "cost/loss alpha (scrubbed day / failed launch)", "relative value")  # fmt: skip
    strips = []
    for s in SAMPLES:
        v = _pooled(data.value, s)
        strips.append(
            [frame.points(v["cost_loss"], v["value_p_opt"].clip(-0.2))] if len(v) else [NO_POINTS]
        )
    log_curves(rec, e, list(SAMPLES), COLOURS, strips, [1.6])
    marks, labels = [], []
    cv = data.value[data.value["sample"] == "history_cv"] if len(data.value) else data.value
    for lead, v in cv.groupby(cv["lead_h"].astype(str), sort=False) if len(cv) else []:
        a = v["threshold_cost_loss"].iloc[0]
        if lead == "all" or not np.isfinite(a):
            continue
        k = int(np.argmin(np.abs(v["cost_loss"].to_numpy() - a)))
        marks.append(frame.points([a], [max(v["value_confirm"].iloc[k], -0.2)])[0])
        labels.append(f"-{lead} h")
    if marks:
        rec.log(f"{e}/thresholds", rr.Points2D(np.array(marks), labels=labels, show_labels=True,
                radii=rr.Radius.ui_points(4.0), colors=[MARK_COLOUR], draw_order=2.0),
                static=True)  # fmt: skip
    log_legend(rec, f"{e}/legend", frame,
               [*SAMPLES, "dots: confirm at each lead's threshold (cv)"],
               np.vstack([COLOURS, [MARK_COLOUR]]))  # fmt: skip


def _log_coverage(rec, data: VerificationData, frame: PlotFrame) -> None:
    e = "coverage"
    ticks = nice_ticks(0.0, 1.0, 6)
    log_axes(rec, e, frame, ticks, ticks, "nominal level", "observed share inside")
    rec.log(f"{e}/diagonal", rr.LineStrips2D([frame.points([0, 1], [0, 1])],
            radii=rr.Radius.ui_points(0.6), colors=[(120, 120, 120)]), static=True)  # fmt: skip
    el = data.ellipses
    if el.empty:
        return
    band = el[el["band"].str.contains("h1-h2") & (el["sample"] == "history_cv")]
    leads = sorted(band["lead_h"].unique(), reverse=True)
    colours = np.array(
        [[int(40 + 200 * f), int(110 - 60 * f), int(220 - 180 * f)]
         for f in np.linspace(1, 0, max(len(leads), 1))], np.uint8,
    )[: len(leads)]  # fmt: skip
    strips = []
    for lead in leads:
        r = band[band["lead_h"] == lead].sort_values("level")
        bars = [frame.points([lv, lv], [lo, hi])
                for lv, lo, hi in zip(r["level"], r["ci_lo"], r["ci_hi"], strict=True)]  # fmt: skip
        strips.append([frame.points(r["level"], r["coverage"]), *bars])
    names = [f"fc-{int(lead):02d}" for lead in leads]
    widths = [1.4] + [0.8] * (max((len(s) for s in strips), default=1) - 1)
    log_curves(rec, e, names, colours, [s + [s[-1]] * (len(widths) - len(s)) for s in strips],
               widths)  # fmt: skip
    log_legend(rec, f"{e}/legend", frame, [*names, "h1-h2, history cv, CP 95 %"],
               np.vstack([colours, [(170, 170, 170)]]))  # fmt: skip


def _blueprint(frame: PlotFrame, value_frame: PlotFrame) -> rrb.Blueprint:
    views = [
        rrb.Spatial2DView(origin=o, name=n, visual_bounds=f.bounds())
        for o, n, f in (
            ("reliability", "Reliability: CORP curves, all leads", frame),
            ("roc", "Discrimination: ROC of P_opt, all leads", frame),
            ("value", "Value of acting on P_opt", value_frame),
            ("coverage", "Ellipse coverage in [h1, h2] (Eq. 12)", frame),
        )
    ]
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.TextDocumentView(origin="summary", name="Scores in and out of sample"),
            rrb.Horizontal(*views[:2]),
            rrb.Horizontal(*views[2:]),
            row_shares=[0.62, 1.0, 1.0],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="hidden"),
    )


def write_verification_recording(data: VerificationData, path: str | Path) -> Path:
    """Write OUT/recordings/verification.rrd atomically (the same data, the same content)."""
    frame, value_frame = _unit_frame(), _value_frame()

    def log(rec: rr.RecordingStream) -> None:
        rec.log(
            "summary",
            rr.TextDocument(summary_markdown(data), media_type=rr.MediaType.MARKDOWN),
            static=True,
        )
        _log_reliability(rec, data, frame)
        _log_roc(rec, data, frame)
        _log_value(rec, data, value_frame)
        _log_coverage(rec, data, frame)

    return save_recording(
        new_recording("verification"), path, blueprint=_blueprint(frame, value_frame), log=log
    )
