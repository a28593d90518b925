"""`nightly`: bring every output up to date for one launch day (DESIGN 2).

Under the output folder's lock (:mod:`pipeline.lock`): the synthetic world if asked for and
absent, build-db (incremental), fit-stats, indices, optimize for day D, decide, D's
recording and the campaign recording; then a summary of D's decisions. D defaults to the
latest campaign day whose forecasts of every lead are present.

Safe to repeat (the same inputs give byte-identical CSV and netCDF files and recordings
with the same content) and to interrupt: every file is replaced atomically, so after a
kill -9 each output is that of the last step that finished, and the next run completes.
Temporary files a killed run left beside the outputs are removed under the lock.
"""

from __future__ import annotations

import datetime as dt
import time
from pathlib import Path

import numpy as np

from pipeline.coverage import forecast_availability
from pipeline.days import campaign_days, next_launch_day, slowest_flight_s
from pipeline.errors import DataError
from pipeline.graph import PLANNING
from pipeline.io import atomic
from pipeline.io.manifest import update_manifest
from pipeline.io.products import outputs_synthetic, read_decisions
from pipeline.io.readers import open_forecast
from pipeline.lock import output_lock
from pipeline.outputs import (
    CAMPAIGN_RECORDING,
    DECISIONS_NAME,
    NO_DATA,
    RECORDINGS_DIR,
    SYNTHETIC_WORLD,
    day_recording_path,
    lead_source,
)
from pipeline.stages.runner import graph_steps, run_steps
from pipeline.timeaxis import step_seconds, to_seconds

"""Names pipeline.io.atomic gives its temporary files (``.NAME.RANDOM.tmp``)."""


def covered_days(cfg, inits: np.ndarray, steps: np.ndarray, flight_s: float = 0.0) -> np.ndarray:
    """Campaign launch datetimes whose run "fc-LL" exists for every lead and covers the
    flight (launch .. launch + flight_s): the rule of :mod:`pipeline.coverage`.

    inits : forecast init times (datetime64); steps : forecast steps (timedelta64).
    """
    launch = campaign_days(cfg)
    axes = (
        to_seconds(np.asarray(inits, dtype="datetime64[ns]")),
        step_seconds(steps),
    )
    leads = list(cfg.schedule.forecast_leads_h)
    reason, _ = forecast_availability(to_seconds(launch), flight_s, axes, leads)
    return launch[(reason == "").all(axis=1)]


def latest_forecast_day(cfg) -> dt.date:
    """The latest campaign day the forecasts cover; DataError when none is."""
    glob = str(cfg.resolve(cfg.data.forecast))
    with open_forecast(glob, check=False) as fc:
        days = covered_days(cfg, fc["init"].values, fc["step"].values, slowest_flight_s(cfg))
    if days.size == 0:
        sc = cfg.schedule
        raise DataError(
            f"{glob}: no campaign day from {sc.campaign_start} to {sc.campaign_end} "
            f"has forecasts at every lead {list(sc.forecast_leads_h)} h"
        )
    return days.max().astype("datetime64[D]").item()


def remove_temporaries(out_dir: Path, rep) -> None:
    """Delete the temporary files of interrupted atomic writes under ``out_dir``."""
    atomic.remove_temporaries((out_dir, out_dir / RECORDINGS_DIR), rep)


def summary_text(cfg, day: dt.date) -> str:
    """The day's decision per forecast update, with f_opt, P_opt, M_gas_opt and margins,
    whether the update was usable in time, the outcome, and the reasons of no-data rows."""
    df = read_decisions(cfg.out_dir / DECISIONS_NAME)
    rows = df[df["date"] == day]
    head = f"{SYNTHETIC_WORLD} - " if outputs_synthetic(cfg) else ""
    lines = [
        f"{head}nightly {day} ({cfg.site.name}): p0 = {cfg.decision.p0:g}",
        f"  {'update':<7}{'decision':<9}{'f_opt':>8}{'P_opt':>7}{'thresh':>8}"
        f"{'M_gas_opt kg':>14}{'dM_up kg':>10}{'dM_low kg':>10}  {'issued (UTC)':<28}outcome",
    ]
    notes = []
    windowed = "launch_hour_utc" in rows
    if windowed:  # the whole window of the day: one block of updates per launch hour
        lines[1] = "    " + lines[1]
    for r in rows.itertuples():
        hour = f"{int(r.launch_hour_utc):02d}h " if windowed else ""
        usable = "" if str(r.usable).lower() == "true" else " (late)"
        optimum = np.nan if r.decision == NO_DATA else 1.0  # no-data: a fallback, no optimum
        lines.append(
            f"  {hour}{lead_source(r.lead_h)}  {r.decision:<9}{_number(r.f_opt * optimum, 8, 4)}"
            f"{_number(r.p_opt, 7, 3)}{r.threshold:>8.3f}"
            f"{_number(r.m_gas_opt_kg * optimum, 14, 1)}{_number(r.dm_upper_kg, 10, 1)}"
            f"{_number(r.dm_lower_kg, 10, 1)}  {r.issued_at + usable:<28}{r.actual_success}"
        )
        if isinstance(r.reason, str) and r.reason:
            notes.append(f"  {lead_source(r.lead_h)} no-data: {r.reason}")
    lines.append(
        "  margins: none where P_opt < p0; dM_low keeps the ballast (the balloon of P_hat); "
        f"late: issued after the decision was due ({cfg.schedule.decision_lead_h:g} h "
        "before launch)"
    )
    return "\n".join(lines + notes)


def _number(value: float, width: int, digits: int) -> str:
    """A number in a column of ``width``; "none" where it is undefined (NaN)."""
    return f"{'none':>{width}}" if np.isnan(value) else f"{value:>{width}.{digits}f}"


def run(cfg, rep, day: dt.date | None = None, fetch: bool = False) -> list[Path]:
    """The nightly job for ``day`` (default: the latest day the forecasts cover); with
    ``fetch``, first the runs and analyses the config and ``day`` (default: the next
    launch) need that exist now."""
    t0 = time.monotonic()
    out = cfg.out_dir
    if fetch:  # the fetch side (pipeline.fetch, DESIGN 4.5)
        from pipeline.fetch.session import fetch_usable

        if day is None:
            day = next_launch_day(cfg.schedule, dt.datetime.now(dt.UTC))
            rep.info(f"nightly --fetch: day {day} (the next launch)")
        fetch_usable(cfg, rep, day)
    with output_lock(out, rep, "nightly"):
        remove_temporaries(out, rep)
        steps = [s for s in graph_steps(day=day) if s.name not in PLANNING]
        n = len(steps)
        # the world first: the default day is read from its forecasts
        timings = run_steps(cfg, rep, steps[:1], "nightly", total=n)
        if day is None:
            day = latest_forecast_day(cfg)
            rep.info(f"nightly: day {day} (the latest the forecasts cover)")
        steps = [s for s in graph_steps(day=day) if s.name not in PLANNING]
        timings |= run_steps(cfg, rep, steps[1:], "nightly", first=2, total=n)
        update_manifest(
            cfg,
            "nightly",
            timing_s=time.monotonic() - t0,
            extra={"day": day.isoformat(), "stage_timings_s": timings},
        )
    rep.result(summary_text(cfg, day))
    campaign = out / RECORDINGS_DIR / CAMPAIGN_RECORDING
    return [out / DECISIONS_NAME, day_recording_path(out, day), campaign]
