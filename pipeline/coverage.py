"""Which data a launch day needs and whether the inputs hold it (DESIGN 4.3).

One rule for every stage: "fc-LL" is the latest run on the data's init hours at or before
launch - LL; the analyses must bracket the flight without a gap longer than 1.5 analysis
steps; a forecast run's steps must bracket the flight. Times in seconds since 1970 UTC.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.atmosphere.wind_field import to_seconds
from pipeline.io.readers import expand_paths

DAY_S = 86_400.0


def analysis_paths(cfg) -> tuple[Path, ...]:
    """The analysis files the config's ``[data] analysis`` glob matches (DataError if none)."""
    return tuple(expand_paths(str(cfg.resolve(cfg.data.analysis))))


def input_paths(cfg) -> tuple[tuple[Path, ...], tuple[Path, ...]]:
    """The analysis and forecast files the config's ``[data]`` globs match (DataError if none)."""
    return analysis_paths(cfg), tuple(expand_paths(str(cfg.resolve(cfg.data.forecast))))


def iso(t_s) -> str:
    """A time in seconds since 1970 as ISO text to the second."""
    return str(np.datetime64(int(round(float(t_s))), "s"))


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


def analysis_availability(launch_s, top_s, ana) -> np.ndarray:
    """Per day "" or why the analyses do not cover launch .. launch + top_s ("actual")."""
    a_times = to_seconds(ana["time"].values)
    native_s = float(np.median(np.diff(a_times))) if a_times.size > 1 else np.inf
    ok = brackets(a_times, launch_s, launch_s + top_s, 1.5 * native_s)
    return np.array(
        [
            "" if ok[i] else f"analyses {iso(t)} .. {iso(t + top_s)} (actual) incomplete"
            for i, t in enumerate(launch_s)
        ],
        dtype=object,
    )


def run_axes(fc) -> tuple[np.ndarray, np.ndarray]:
    """(init times [s since 1970], steps [s]) of a canonical forecast dataset."""
    steps_s = fc["step"].values.astype("timedelta64[ns]").astype(np.int64) / 1e9
    return to_seconds(fc["init"].values), steps_s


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
        no_steps = ~brackets(steps_s, launch_s - init_s, launch_s + top_s - init_s)
        for i in range(launch_s.size):
            if not np.isin(init_s[i], init_all):
                reason[i, j] = f"forecast init {iso(init_s[i])} (fc-{lead:02d}) missing"
            elif no_steps[i]:
                reason[i, j] = (
                    f"forecast {iso(init_s[i])} (fc-{lead:02d}) has no "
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
