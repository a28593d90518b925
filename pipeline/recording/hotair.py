"""Recording of the hot-air planner: 3-D trajectories, z, lambda_6 and input histories per run.

Nonlinear and linear model side by side for every run of the refinement loop (Das et al.
2003 Figs. 5-9), written with rerun-sdk 0.41 (see RERUN.md), bulk series by send_columns.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pipeline.recording.common import new_recording, save_recording, send_series

TIMELINE = "flight_time"
NONLINEAR_RGB = (230, 120, 30)
LINEAR_RGB = (40, 120, 220)


def _series(rec, entity: str, t_s, values, name: str, color) -> None:
    index = rr.TimeColumn(TIMELINE, duration=np.asarray(t_s))
    send_series(rec, entity, rr.SeriesLines(names=name, colors=[color]), index, values)


def _log_plan(rec, plan) -> None:
    tgt = plan.runs[0].problem.target_xyz_m
    rec.log(
        "world/target",
        rr.Points3D([tgt / 1e3], radii=[0.05], colors=[(20, 160, 60)], labels=["target"]),
        static=True,
    )
    lam_sw = plan.runs[-1].problem.lambda6_switch
    t = plan.runs[0].problem.t_s
    _series(
        rec,
        "lambda6/switching_value",
        t,
        np.full(len(t), lam_sw),
        "switching value",
        (120, 120, 120),
    )
    for k, r in enumerate(plan.runs, 1):
        nl = r.flight.states[:, :3]
        lin = r.solution.states[:, :3] + r.problem.target_xyz_m
        rec.log(
            f"world/run_{k}/nonlinear",
            rr.LineStrips3D([nl / 1e3], colors=[NONLINEAR_RGB]),
            static=True,
        )
        rec.log(
            f"world/run_{k}/linear", rr.LineStrips3D([lin / 1e3], colors=[LINEAR_RGB]), static=True
        )
        _series(rec, f"z/run_{k}/nonlinear", t, nl[:, 2], f"run {k} nonlinear z [m]", NONLINEAR_RGB)
        _series(rec, f"z/run_{k}/linear", t, lin[:, 2], f"run {k} linear z [m]", LINEAR_RGB)
        _series(
            rec, f"lambda6/run_{k}", t, r.solution.costates[:, 5], f"run {k} lambda_6", LINEAR_RGB
        )
        _series(
            rec,
            f"input/run_{k}",
            t,
            r.flight.burner_on * r.problem.burner_power_w,
            f"run {k} heat input [W]",
            NONLINEAR_RGB,
        )
    rec.log("runs", rr.TextDocument(runs_markdown(plan), media_type="text/markdown"), static=True)


def runs_markdown(plan) -> str:
    """One row per run of the refinement loop: its burner switch times and z mismatch."""
    rows = [
        f"| {k} | {', '.join(f'{t:.1f}' for t in r.solution.switch_times_s) or '-'} | "
        f"{r.z_mismatch_m:.0f} |"
        for k, r in enumerate(plan.runs, 1)
    ]
    return "| run | switches [s] | z mismatch [m] |\n|--:|---|--:|\n" + "\n".join(rows) + "\n"


def _trajectories_km(plan) -> np.ndarray:
    """Every point of every run's nonlinear and linear trajectory and the target. [km]"""
    parts = [plan.runs[0].problem.target_xyz_m[None, :]]
    for r in plan.runs:
        parts += [r.flight.states[:, :3], r.solution.states[:, :3] + r.problem.target_xyz_m]
    pts = np.vstack(parts) / 1e3
    return pts[np.all(np.isfinite(pts), axis=-1)]


def eye_controls(plan) -> rrb.EyeControls3D:
    """A 3-D eye framing every trajectory: looking at their centre from the south-west,
    above, at twice their extent."""
    pts = _trajectories_km(plan)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = (lo + hi) / 2
    extent = max(float(np.linalg.norm(hi - lo)), 1e-3)
    direction = np.array([-1.0, -1.0, 0.8]) / np.linalg.norm([-1.0, -1.0, 0.8])
    return rrb.EyeControls3D(
        position=centre + 1.1 * extent * direction, look_target=centre, eye_up=(0.0, 0.0, 1.0)
    )


def write_hotair_recording(path: str | Path, plan) -> Path:
    """Write OUT/recordings/hotair.rrd for a refinement-loop Plan (pipeline.hotair.refine)."""
    t_s = np.asarray(plan.runs[0].problem.t_s, dtype=np.float64)
    whole = rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=float(t_s[0])),
            end=rrb.TimeRangeBoundary.absolute(seconds=float(t_s[-1])),
        )
    )
    key = "orange nonlinear, blue linear model, one curve per run"

    def series(origin: str, name: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(
            origin=origin, name=name, axis_x=whole, plot_legend=rrb.PlotLegend(visible=False)
        )

    blueprint = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                origin="world", name=f"trajectory [km]: {key}", eye_controls=eye_controls(plan)
            ),
            rrb.Vertical(
                series("z", "altitude z [m]: orange nonlinear, blue linear"),
                series("lambda6", "costate lambda_6 per run (grey: switching value)"),
                series("input", "burner heat input [W] per run"),
                rrb.TextDocumentView(origin="runs", name="runs of the refinement loop"),
                row_shares=[1.0, 1.0, 1.0, 0.9],
            ),
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="hidden"),
    )
    rec = new_recording("hotair")
    return save_recording(rec, path, blueprint=blueprint, log=lambda r: _log_plan(r, plan))
