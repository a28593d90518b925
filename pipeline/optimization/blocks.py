"""Optimisation of launch days in blocks: inputs opened once per block, the days that
cannot be flown listed with why, and the per-block work mapped through dask.

A block opens the analysis and forecast files once (:func:`pipeline.io.readers.open_cached`),
holds every available (day, lead) run in one forecast field and every covered day's window
in one analysis field (:mod:`pipeline.coverage`), and calls
:func:`pipeline.optimization.flights.optimize_days` once.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.compute import map_blocks
from pipeline.coverage import analysis_availability, forecast_availability
from pipeline.io.inputs import input_paths
from pipeline.io.readers import open_cached
from pipeline.optimization.flights import DayPlan, first_gap_m, fly_grid, optimize_days
from pipeline.outputs import ERROR_STATS_NAME, FAILURE, PENDING, SUCCESS, UNKNOWN, lead_source
from pipeline.timeaxis import iso, to_datetime64, to_seconds

BLOCK_DAYS = 32
"""Launch days per dask task: their (day, lead, free lift) trajectories fly in one call."""


@dataclasses.dataclass
class BlockResult:
    """The optimisation of the days of one block that could be flown, and why others not."""

    days: np.ndarray
    """Launch datetimes (d,) datetime64[ns]."""
    arrays: dict[str, np.ndarray]
    """:func:`pipeline.optimization.flights.optimize_days` output, each (d, L, ...)."""
    skipped: dict[np.datetime64, str]
    """{launch datetime: reason} (named by :func:`pipeline.timeaxis.launch_label`)"""
    cross_validated: dict[str, np.ndarray] | None = None
    """The same days optimised with each day's own statistics (``day_stats`` of
    :func:`optimize_block`), on the same flights of the grid: its (d, L) arrays (what the
    decisions read); None without them."""

    def subset(self, keep: np.ndarray) -> BlockResult:
        """The days where ``keep`` (d,) is True, their arrays (both sets) and no skips."""
        cv = self.cross_validated
        return BlockResult(
            self.days[keep],
            {k: a[keep] for k, a in self.arrays.items()},
            {},
            None if cv is None else {k: a[keep] for k, a in cv.items()},
        )


def optimize_block(
    days, *, plan: DayPlan, analysis_paths, forecast_paths, issued_f_opt=None, day_stats=None
) -> BlockResult:
    """:func:`optimize_days` for the launch datetimes ``days`` (one dask task).

    One forecast field holds every available (day, lead) run of the block and one analysis
    field every covered day's window (:mod:`pipeline.coverage`). A (day, lead) whose run is
    missing, holds NaN, left the data or meets NaN statistics in [h1, h2] gets P_opt NaN and
    a ``reason``; a day whose analyses do not cover the flight gets the outcome "pending"
    (the analyses end before it) or "unknown". A day without any forecast run is skipped,
    with the reason. ``issued_f_opt``: {YYYY-MM-DD: f_opt (L,)} of decisions already issued.
    ``day_stats``: {YYYY-MM-DD: VelocityErrorStats}: when it holds every day of the block,
    the days are optimised a second time with these (``cross_validated``), on the grid's
    flights already flown (the costly part, which does not depend on the statistics).
    """
    from pipeline.atmosphere.wind_field import AnalysisField, ForecastField

    days = np.asarray(days, dtype="datetime64[ns]")
    ana, fc = open_cached("analysis", analysis_paths), open_cached("forecast", forecast_paths)
    flight_s = plan.slowest_flight_s()
    launch_s = to_seconds(days)
    fc_reason, inits = forecast_availability(launch_s, flight_s, fc, plan.leads_h)
    some = (fc_reason == "").any(axis=1)
    skipped = {d: fc_reason[i, 0] for i, d in enumerate(days) if not some[i]}
    days, launch_s, fc_reason = days[some], launch_s[some], fc_reason[some]
    inits_s = np.stack([inits[lead][some] for lead in plan.leads_h], axis=1)  # (D, L)
    if days.size == 0:
        return BlockResult(days, {}, skipped)
    t_end = days + np.timedelta64(int(flight_s), "s")
    n_days, n_leads = days.size, plan.leads_h.size
    fc_ok = (fc_reason == "").ravel()
    init_ns = to_datetime64(inits_s.ravel()[fc_ok])
    fc_field = ForecastField.from_dataset(
        fc, init_ns, np.repeat(days, n_leads)[fc_ok], np.repeat(t_end, n_leads)[fc_ok]
    )
    forecast_run = np.full(n_days * n_leads, -1)
    forecast_run[fc_ok] = np.arange(fc_ok.sum())
    for r, k in enumerate(np.flatnonzero(fc_ok)):
        if not fc_field.finite_run[r]:
            fc_reason.flat[k] = (
                f"NaN in forecast {iso(inits_s.flat[k])} ({lead_source(plan.leads_h[k % n_leads])})"
            )
            forecast_run[k] = -1
    an_reason = analysis_availability(launch_s, flight_s, ana)
    an_ok = an_reason == ""
    analysis_run = np.full(n_days, -1)
    an_field = None
    if an_ok.any():
        an_field = AnalysisField.from_dataset(ana, days[an_ok], t_end[an_ok])
        analysis_run[an_ok] = np.arange(an_ok.sum())
        for r, i in enumerate(np.flatnonzero(an_ok)):
            if not an_field.finite_run[r]:
                an_reason[i], analysis_run[i] = "NaN in the analyses (actual)", -1
    fixed = None
    if issued_f_opt:
        fixed = np.array(
            [issued_f_opt.get(str(d)[:10], np.full(n_leads, np.nan)) for d in days], dtype=float
        )
    runs = {"forecast_run": forecast_run.reshape(n_days, n_leads), "analysis_run": analysis_run}
    grid = fly_grid(plan, fc_field, launch_s, runs["forecast_run"])
    beyond = launch_s + flight_s > float(to_seconds(ana["time"].values).max())
    sets: list[tuple[np.ndarray, ...]] = [plan.stats.gaussians()]  # (L, A)
    keys = [str(d)[:10] for d in days]
    cross = bool(day_stats) and all(k in day_stats for k in keys)
    if cross:
        per_day = [day_stats[k].gaussians() for k in keys]
        sets.append(tuple(np.stack(g) for g in zip(*per_day, strict=True)))  # (D, L, A)
    results = []
    for gaussians in sets:
        arrays = optimize_days(
            plan,
            fc_field,
            an_field,
            launch_s,
            **runs,
            fixed_f_opt=fixed,
            grid=grid,
            gaussians=gaussians,
        )
        arrays.update(explanations(plan, gaussians, arrays, fc_reason, an_reason, beyond, inits_s))
        arrays["run_init_s"] = inits_s
        results.append(arrays)
    cv = None
    if cross:  # decided per (day, lead) only: the per-altitude arrays are not kept
        cv = {k: a for k, a in results[1].items() if a.ndim == 2}
    return BlockResult(days, results[0], skipped, cv)


def explanations(plan: DayPlan, gaussians, arrays, fc_reason, an_reason, beyond, inits_s) -> dict:
    """Decision reasons and outcomes as text, (D, L) object arrays.

    gaussians: the statistics the days were optimised with, each (L, A) or (D, L, A).

    reason: why P_opt is NaN (the run's reason, NaN statistics in the band, the trajectory
    at f_opt leaving the data); outcome: success | failure | unknown | pending with
    outcome_reason; ``beyond`` (D,): the flight ends after the last analysis (pending).
    """
    n_days, n_leads = fc_reason.shape
    leads = [lead_source(lead) for lead in plan.leads_h]
    reason = np.array(fc_reason, dtype=object)
    nb = plan.n_band
    lo = max(int(np.searchsorted(plan.altitude_m, plan.h1_m, side="right")) - 1, 0)
    band = np.stack(np.broadcast_arrays(*gaussians))[..., lo:nb]
    stats_nan = np.broadcast_to(
        ~np.isfinite(band).all(axis=0), (n_days, n_leads, nb - lo)
    )  # (D, L, nb - lo)
    left_m = first_gap_m(arrays["lat_pred"], arrays["t_h"], plan.altitude_m, nb)
    act_left_m = first_gap_m(arrays["lat_actual"], arrays["t_h"], plan.altitude_m, nb)
    outcome = np.full((n_days, n_leads), "", dtype=object)
    outcome_reason = np.full((n_days, n_leads), "", dtype=object)
    for i, j in np.ndindex(n_days, n_leads):
        if np.isnan(arrays["p_opt"][i, j]) and not reason[i, j]:
            run = f"forecast {iso(inits_s[i, j])} ({leads[j]})"
            if stats_nan[i, j].any():
                h = plan.altitude_m[lo + int(np.argmax(stats_nan[i, j]))]
                reason[i, j] = f"{ERROR_STATS_NAME}: statistics of {leads[j]} NaN at {h:.0f} m"
            elif np.isfinite(left_m[i, j]):
                reason[i, j] = (
                    f"{run}: the trajectory at f_opt left the forecast data (top level, "
                    f"region or time span) at {left_m[i, j]:.0f} m"
                )
            else:
                reason[i, j] = f"{run}: P_hat undefined in [h1, h2]"
        a = arrays["actual_success"][i, j]
        if an_reason[i]:
            outcome[i, j] = PENDING if beyond[i] else UNKNOWN
            outcome_reason[i, j] = an_reason[i] + (
                " (after the last analysis)" if beyond[i] else ""
            )
        elif np.isnan(a):
            outcome[i, j] = UNKNOWN
            outcome_reason[i, j] = (
                "the actual trajectory left the analyses (top level or region) at "
                f"{act_left_m[i, j]:.0f} m without having been in the zone"
            )
        else:
            outcome[i, j] = SUCCESS if a == 1.0 else FAILURE
    return {"reason": reason, "outcome": outcome, "outcome_reason": outcome_reason}


def merge_blocks(parts: list[BlockResult]) -> BlockResult:
    """The blocks' days, arrays and skipped days, in block order."""
    done = [p for p in parts if p.days.size]

    def joined(sets: list[dict]) -> dict:
        return {k: np.concatenate([a[k] for a in sets]) for k in sets[0]} if sets else {}

    days = np.concatenate([p.days for p in parts]) if parts else np.array([], "datetime64[ns]")
    cv = [p.cross_validated for p in done]
    return BlockResult(
        days,
        joined([p.arrays for p in done]),
        {d: why for p in parts for d, why in p.skipped.items()},
        joined([c for c in cv if c is not None]) if cv and None not in cv else None,
    )


def split_blocks(days: np.ndarray) -> list[np.ndarray]:
    """``days`` in consecutive blocks of at most BLOCK_DAYS, of nearly equal sizes."""
    return np.array_split(days, -(-days.size // BLOCK_DAYS)) if days.size else []


@dataclasses.dataclass(frozen=True)
class DaySets:
    """Sets of launch datetimes optimised with one plan (one launch hour of a window):
    ``issued``: f_opt of decisions already issued ({YYYY-MM-DD: (L,)}); ``day_stats``:
    {YYYY-MM-DD: VelocityErrorStats}, each day of the sets in it optimised a second time
    with its own (:func:`optimize_block`)."""

    plan: DayPlan
    sets: list[np.ndarray]
    issued: dict | None = None
    day_stats: dict | None = None


def _day_sets_block(item, *, jobs: list[DaySets], analysis_paths, forecast_paths) -> BlockResult:
    """:func:`optimize_block` of the block ``item`` = (job index, launch datetimes)."""
    j, days = item
    job = jobs[j]
    return optimize_block(
        days,
        plan=job.plan,
        analysis_paths=analysis_paths,
        forecast_paths=forecast_paths,
        issued_f_opt=job.issued or None,
        day_stats=job.day_stats or None,
    )


def optimize_day_sets(cfg, rep, jobs: list[DaySets]) -> list[list[BlockResult]]:
    """Every set of every job in blocks through dask, one task list for all; returns each
    job's sets, merged. The tasks go set by set, then block by block, then job by job: the
    jobs of a launch window (its hours) cover the same dates, so consecutive tasks read the
    same stored chunks, decoded once (:mod:`pipeline.atmosphere.snapshots`)."""
    analysis_paths, forecast_paths = input_paths(cfg)
    blocks = [[split_blocks(days) for days in job.sets] for job in jobs]
    order = sorted(  # set, then block, then job
        (s, k, j)
        for j, per_set in enumerate(blocks)
        for s, b in enumerate(per_set)
        for k in range(len(b))
    )
    where: dict[tuple[int, int], list[int]] = {}
    for i, (s, _, j) in enumerate(order):
        where.setdefault((j, s), []).append(i)
    results = map_blocks(
        _day_sets_block,
        [(j, blocks[j][s][k]) for s, k, j in order],
        cfg,
        rep,
        label="optimize",
        jobs=jobs,
        analysis_paths=analysis_paths,
        forecast_paths=forecast_paths,
    )
    return [
        [merge_blocks([results[i] for i in where.get((j, s), [])]) for s in range(len(job.sets))]
        for j, job in enumerate(jobs)
    ]
