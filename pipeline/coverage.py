"""Which data a flight needs and whether the data hold it (DESIGN 4.3): one rule for build-db,
optimize, nightly, fetch, verify-sounding and the synthetic world.

"fc-LL" is the latest run on the data's init hours at or before launch - LL; the analyses
must bracket the flight without a gap longer than MAX_GAP_STEPS analysis steps; a forecast
run's steps must bracket the flight. Pure functions of times in seconds since 1970 UTC
(:mod:`pipeline.timeaxis`) and of datasets' time coordinates.
"""

from __future__ import annotations

import numpy as np

from pipeline.outputs import lead_source
from pipeline.timeaxis import iso, step_seconds, to_datetime64, to_seconds

DAY_S = 86_400.0
MAX_GAP_STEPS = 1.5
"""Longest gap between two analyses inside a flight, in analysis steps."""


def forecast_inits_s(init_all_s: np.ndarray, target_s: np.ndarray) -> np.ndarray:
    """Latest init on the data's init hours at or before each target time [s]."""
    hours = np.unique(np.mod(init_all_s, DAY_S))
    day0 = np.floor(target_s / DAY_S) * DAY_S
    cand = day0[:, None] + np.concatenate([hours - DAY_S, hours])[None, :]
    return np.where(cand <= target_s[:, None], cand, -np.inf).max(axis=1)


def brackets(axis_s: np.ndarray, lo_s: np.ndarray, hi_s: np.ndarray, max_gap_s=None):
    """Whether data times bracket [lo, hi] (and, with max_gap_s, without a gap inside)."""
    i0 = np.searchsorted(axis_s, lo_s, side="right") - 1
    i1 = np.searchsorted(axis_s, hi_s, side="left")
    ok = (i0 >= 0) & (i1 < axis_s.size)
    if max_gap_s is not None and axis_s.size > 1:
        gaps = np.concatenate([[0], np.cumsum(np.diff(axis_s) > max_gap_s)])
        ok &= gaps[np.clip(i1, 0, axis_s.size - 1)] == gaps[np.clip(i0, 0, axis_s.size - 1)]
    return ok


def analysis_step_s(times_s: np.ndarray) -> float:
    """The analyses' native step: the median spacing of their times (inf for one). [s]"""
    return float(np.median(np.diff(times_s))) if times_s.size > 1 else np.inf


def analyses_cover(times_s: np.ndarray, lo_s, hi_s) -> np.ndarray:
    """Whether analyses at ``times_s`` bracket each [lo, hi] without a gap longer than
    MAX_GAP_STEPS analysis steps. [s]"""
    return brackets(times_s, lo_s, hi_s, MAX_GAP_STEPS * analysis_step_s(times_s))


def run_covers(steps_s: np.ndarray, init_s, lo_s, hi_s) -> np.ndarray:
    """Whether a run from ``init_s`` with steps ``steps_s`` (sorted) brackets each [lo, hi]. [s]"""
    return brackets(steps_s, lo_s - init_s, hi_s - init_s)


def analysis_availability(launch_s, top_s, ana) -> np.ndarray:
    """Per day "" or why the analyses do not cover launch .. launch + top_s ("actual")."""
    ok = analyses_cover(to_seconds(ana["time"].values), launch_s, launch_s + top_s)
    reason = np.full(np.shape(launch_s), "", dtype=object)
    for i in np.flatnonzero(~ok):
        t = launch_s[i]
        reason[i] = f"analyses {iso(t)} .. {iso(t + top_s)} (actual) incomplete"
    return reason


def run_axes(fc) -> tuple[np.ndarray, np.ndarray]:
    """(init times [s since 1970], sorted steps [s]) of a canonical forecast dataset."""
    return to_seconds(fc["init"].values), np.sort(step_seconds(fc["step"].values))


def forecast_availability(launch_s, top_s, fc, leads_h) -> tuple[np.ndarray, dict]:
    """Per (day, lead) "" or why run "fc-LL" cannot fly the ascent, and the inits per lead.

    fc: a canonical forecast dataset, or its :func:`run_axes`. Returns (reason (n, L) object
    array, {lead: init times (n,) [s]}); the init of a missing run is the one the rule names
    (on the data's init hours), so it can still be reported.
    """
    init_all, steps_s = fc if isinstance(fc, tuple) else run_axes(fc)
    reason = np.full((launch_s.size, len(leads_h)), "", dtype=object)
    inits = {}
    for j, lead in enumerate(leads_h):
        init_s = forecast_inits_s(init_all, launch_s - lead * 3600.0)
        inits[lead] = init_s
        no_steps = ~run_covers(steps_s, init_s, launch_s, launch_s + top_s)
        absent = ~np.isin(init_s, init_all)
        for i in np.flatnonzero(absent | no_steps):
            if absent[i]:
                reason[i, j] = f"forecast init {iso(init_s[i])} ({lead_source(lead)}) missing"
            else:
                reason[i, j] = (
                    f"forecast {iso(init_s[i])} ({lead_source(lead)}) has no "
                    f"steps to {(launch_s[i] + top_s - init_s[i]) / 3600:g} h"
                )
    return reason, inits


def data_availability(launch_s, top_s, ana, fc, leads_h, *, sounding_lead_h=None):
    """Per day the first missing piece of data (or ""), and the forecast inits per lead [s].

    launch_s (n,) and the flight duration top_s [s]; ana, fc: canonical datasets; with
    ``sounding_lead_h`` the analysis at launch - sounding_lead_h must exist too.
    """
    reason = np.full(launch_s.size, "", dtype=object)
    if sounding_lead_h is not None:
        sounding_s = launch_s - sounding_lead_h * 3600.0
        absent = ~np.isin(sounding_s, to_seconds(ana["time"].values))
        for i in np.flatnonzero(absent):
            reason[i] = f"analysis {iso(sounding_s[i])} (sounding) missing"
    fc_reason, inits = forecast_availability(launch_s, top_s, fc, leads_h)
    for why in (analysis_availability(launch_s, top_s, ana), *fc_reason.T):
        reason = np.where(reason == "", why, reason)
    return reason, inits


def analysis_times_needed(launch_s, flight_s: float, sounding_lead_h: float, step_s: float):
    """Per launch the analysis times [s] the rule above asks for: launch - sounding_lead_h to
    the end of the flight, on the data's ``step_s`` grid, without a gap (list of arrays)."""
    launch_s = np.atleast_1d(np.asarray(launch_s, dtype=float))
    lo = np.floor((launch_s - sounding_lead_h * 3600.0) / step_s) * step_s
    hi = np.ceil((launch_s + flight_s) / step_s) * step_s
    return [np.arange(a, b + step_s / 2, step_s) for a, b in zip(lo, hi, strict=True)]


def forecast_steps_needed(
    launch_s, flight_s: float, leads_h, init_hours_utc, step_s: float
) -> dict[float, np.ndarray]:
    """Forecast run init [s] -> the steps [s] the rule above asks for: for every launch and
    lead the run fc-LL (:func:`forecast_inits_s` on ``init_hours_utc``) and its steps, on the
    source's ``step_s`` grid, from the last at or before launch to the first at or after the
    end of the flight. Runs shared by several (day, lead) pairs get the union of their steps."""
    launch_s = np.atleast_1d(np.asarray(launch_s, dtype=float))
    hours_s = np.asarray(init_hours_utc, dtype=float) * 3600.0
    runs: dict[float, set] = {}
    for lead in leads_h:
        init_s = forecast_inits_s(hours_s, launch_s - float(lead) * 3600.0)
        lo = np.floor((launch_s - init_s) / step_s) * step_s
        hi = np.ceil((launch_s + flight_s - init_s) / step_s) * step_s
        for i, a, b in zip(init_s, lo, hi, strict=True):
            runs.setdefault(float(i), set()).update(np.arange(a, b + step_s / 2, step_s).tolist())
    return {i: np.array(sorted(s)) for i, s in sorted(runs.items())}


def gridded_times_needed(
    launch_s,
    flight_s: float,
    sounding_lead_h: float,
    analysis_step_s: float,
    leads_h,
    init_hours_utc,
    forecast_step_s: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What one rectangular pair of datasets must hold for every launch: the analysis times
    (:func:`analysis_times_needed`), the forecast run inits and the union of their steps
    (:func:`forecast_steps_needed`): (datetime64[ns], datetime64[ns], steps [s])."""
    analyses = np.unique(
        np.concatenate(analysis_times_needed(launch_s, flight_s, sounding_lead_h, analysis_step_s))
    )
    runs = forecast_steps_needed(launch_s, flight_s, leads_h, init_hours_utc, forecast_step_s)
    steps_s = np.unique(np.concatenate(list(runs.values())))
    return to_datetime64(analyses), to_datetime64(list(runs)), steps_s
