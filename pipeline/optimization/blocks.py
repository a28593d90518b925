"""Optimisation of launch days in blocks: inputs opened once per block, the days that
cannot be flown listed with why, and the per-block work mapped through dask.

A block is a run of dates. It opens the analysis and forecast files once
(:func:`pipeline.io.readers.open_cached`), holds every available (launch, lead) run of every
launch hour in one forecast field and every covered launch's window in one analysis field
(:mod:`pipeline.coverage`), so that each snapshot is read and stored once for all the hours
of a window, and calls :func:`pipeline.optimization.flights.optimize_days` once for them all.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from pipeline.compute import map_blocks
from pipeline.coverage import analysis_availability, forecast_availability
from pipeline.days import date_blocks, on_dates
from pipeline.io.inputs import input_paths
from pipeline.io.readers import open_cached
from pipeline.optimization.flights import DayPlan, first_gap_m, fly_grid, optimize_days
from pipeline.outputs import ERROR_STATS_NAME, FAILURE, PENDING, SUCCESS, UNKNOWN, lead_source
from pipeline.timeaxis import iso, to_datetime64, to_seconds

BLOCK_DAYS = 32
"""Launch days per dask task: their (day, lead, free lift) trajectories fly in one call."""
BLOCK_LAUNCHES = 72
"""Launches per dask task in a launch window (3 days of 24 hours): every hour's runs are in
the task's fields, and its launches are optimised twice in one call (in sample and out of
sample), so its memory grows with the dates of the block."""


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


class BlockJob(NamedTuple):
    """Launches of one block optimised with one plan (one launch hour of a window; the
    plans of a block's jobs differ in their statistics only):
    ``issued_f_opt``: {YYYY-MM-DD: f_opt (L,)} of decisions already issued; ``day_stats``:
    {YYYY-MM-DD: VelocityErrorStats}, see :func:`optimize_block`."""

    days: np.ndarray
    plan: DayPlan
    issued_f_opt: dict | None = None
    day_stats: dict | None = None


class _Coverage(NamedTuple):
    """What the data hold for the launches of a block's jobs: the flyable ones (with some
    forecast run), in job order (the order of the fields' runs), and why the others are
    skipped."""

    days: np.ndarray
    """Launch datetimes (d,)."""
    job: np.ndarray
    """(d,) the index of each launch's job."""
    ends: np.ndarray
    """(d,) the end of each one's slowest flight (datetime64)."""
    fc_reason: np.ndarray
    """(d, L) "" or why the run of that lead cannot fly."""
    inits_s: np.ndarray
    """(d, L) the init of each lead's run [s]."""
    an_reason: np.ndarray
    """(d,) "" or why the analyses do not cover the flight."""
    skipped: list[dict]
    """Per job, {launch datetime: why} of its launches without any forecast run."""

    def forecast_requests(self) -> tuple[np.ndarray, ...]:
        """(init, valid start, valid end) of each available (day, lead) run, datetime64."""
        ok, n_leads = (self.fc_reason == "").ravel(), self.fc_reason.shape[1]
        return (
            to_datetime64(self.inits_s.ravel()[ok]),
            np.repeat(self.days, n_leads)[ok],
            np.repeat(self.ends, n_leads)[ok],
        )


def _coverage(jobs, ana, fc) -> _Coverage:
    """The coverage of the jobs' launches, checked for all of them at once (their plans share
    the leads and the free-lift grid, hence the slowest flight)."""
    plan = jobs[0].plan
    days = np.concatenate([np.asarray(j.days, dtype="datetime64[ns]") for j in jobs])
    job = np.repeat(np.arange(len(jobs)), [np.size(j.days) for j in jobs])
    flight_s = plan.slowest_flight_s()
    launch_s = to_seconds(days)
    fc_reason, inits = forecast_availability(launch_s, flight_s, fc, plan.leads_h)
    inits_s = np.stack([inits[lead] for lead in plan.leads_h], axis=1)  # (n, L)
    an_reason = analysis_availability(launch_s, flight_s, ana)
    some = (fc_reason == "").any(axis=1)
    skipped: list[dict] = [{} for _ in jobs]
    for i in np.flatnonzero(~some):
        skipped[job[i]][days[i]] = fc_reason[i, 0]
    ends = days + np.timedelta64(int(flight_s), "s")
    return _Coverage(
        days[some], job[some], ends[some], fc_reason[some], inits_s[some], an_reason[some], skipped
    )


def optimize_block(jobs, *, analysis_paths, forecast_paths) -> list[BlockResult]:
    """:func:`optimize_days` for the launches of each :class:`BlockJob` of ``jobs`` (one dask
    task: the hours of a launch window over the same dates).

    One forecast field holds every available (launch, lead) run of every job and one analysis
    field every covered launch's window (:mod:`pipeline.coverage`): the jobs' runs share
    their snapshots, read and stored once. A (day, lead) whose run is missing, holds NaN,
    left the data or meets NaN statistics in [h1, h2] gets P_opt NaN and a ``reason``; a day
    whose analyses do not cover the flight gets the outcome "pending" (the analyses end
    before it) or "unknown". A day without any forecast run is skipped, with the reason.
    ``day_stats``: when it holds every day of the job, the days are optimised a second time
    with these (``cross_validated``), on the grid's flights already flown (the costly part,
    which does not depend on the statistics).
    """
    from pipeline.atmosphere.wind_field import AnalysisField, ForecastField

    ana, fc = open_cached("analysis", analysis_paths), open_cached("forecast", forecast_paths)
    cov = _coverage(jobs, ana, fc)
    if not cov.days.size:
        return [BlockResult(cov.days, {}, skipped) for skipped in cov.skipped]
    fc_field = ForecastField.from_dataset(fc, *cov.forecast_requests())  # some run per day
    an_ok = cov.an_reason == ""
    an_field = (
        AnalysisField.from_dataset(ana, cov.days[an_ok], cov.ends[an_ok]) if an_ok.any() else None
    )
    last_analysis_s = float(to_seconds(ana["time"].values).max())
    arrays, cv = _optimize_launches(jobs, cov, fc_field, an_field, last_analysis_s)
    bounds = np.searchsorted(cov.job, np.arange(len(jobs) + 1))  # cov.job is sorted
    results = []
    for j, skipped in enumerate(cov.skipped):
        mine = slice(bounds[j], bounds[j + 1])
        if mine.start == mine.stop:
            results.append(BlockResult(cov.days[mine], {}, skipped))
            continue
        part = None if cv is None else {k: a[mine] for k, a in cv.items()}
        results.append(
            BlockResult(cov.days[mine], {k: a[mine] for k, a in arrays.items()}, skipped, part)
        )
    return results


def _launch_gaussians(jobs, cov: _Coverage) -> tuple[tuple[np.ndarray, ...], int]:
    """The statistics (mean_e, std_e, mean_n, std_n) the launches are optimised with and the
    number of passes: their job's, (L, A) for one job and per launch (D, L, A) for several,
    one pass; when every launch's job has ``day_stats`` for its day, two passes, per launch
    (2 D, L, A): the job's, then the day's own."""
    if len(jobs) == 1:
        first = jobs[0].plan.stats.gaussians()
    else:
        of_job = [j.plan.stats.gaussians() for j in jobs]
        first = tuple(np.stack(g)[cov.job] for g in zip(*of_job, strict=True))
    owners = [(jobs[j], str(d)[:10]) for j, d in zip(cov.job, cov.days, strict=True)]
    if not all(job.day_stats and key in job.day_stats for job, key in owners):
        return first, 1
    per_day = [job.day_stats[key].gaussians() for job, key in owners]
    own = (np.stack(g) for g in zip(*per_day, strict=True))
    shape = (cov.days.size, *first[0].shape[-2:])
    return tuple(
        np.concatenate([np.broadcast_to(a, shape), b]) for a, b in zip(first, own, strict=True)
    ), 2


def _optimize_launches(jobs, cov: _Coverage, fc_field, an_field, last_analysis_s):
    """:func:`optimize_days` of every launch of the jobs in one call (``cov``: their
    coverage, in the order of the fields' runs), twice over when the day statistics are
    there (in sample, then with each day's own: the refinements run on twice the problems
    instead of twice): (arrays, cross-validated arrays or None), each (D, L, ...)."""
    plan, days = jobs[0].plan, cov.days
    fc_reason, an_reason = cov.fc_reason.copy(), cov.an_reason.copy()
    n_days, n_leads = days.size, plan.leads_h.size
    launch_s = to_seconds(days)
    forecast_run = np.full(n_days * n_leads, -1)
    fc_ok = np.flatnonzero(fc_reason == "")  # flat (day, lead): the field's runs, in order
    forecast_run[fc_ok] = np.arange(fc_ok.size)
    for k in fc_ok[~fc_field.finite_run]:
        fc_reason.flat[k] = (
            f"NaN in forecast {iso(cov.inits_s.flat[k])} ({lead_source(plan.leads_h[k % n_leads])})"
        )
        forecast_run[k] = -1
    analysis_run = np.full(n_days, -1)
    an_ok = np.flatnonzero(an_reason == "")
    analysis_run[an_ok] = np.arange(an_ok.size)
    if an_ok.size:
        nan_days = an_ok[~an_field.finite_run]
        an_reason[nan_days], analysis_run[nan_days] = "NaN in the analyses (actual)", -1
    fixed = None
    if any(j.issued_f_opt for j in jobs):
        no_f = np.full(n_leads, np.nan)
        fixed = np.array(
            [
                (jobs[j].issued_f_opt or {}).get(str(d)[:10], no_f)
                for j, d in zip(cov.job, days, strict=True)
            ],
            dtype=float,
        )
    forecast_run = forecast_run.reshape(n_days, n_leads)
    grid = fly_grid(plan, fc_field, launch_s, forecast_run)
    beyond = launch_s + plan.slowest_flight_s() > last_analysis_s
    gaussians, passes = _launch_gaussians(jobs, cov)

    def repeated(a):
        return a if passes == 1 or a is None else np.concatenate([a] * passes)

    arrays = optimize_days(
        plan,
        fc_field,
        an_field,
        repeated(launch_s),
        forecast_run=repeated(forecast_run),
        analysis_run=repeated(analysis_run),
        fixed_f_opt=repeated(fixed),
        grid=tuple(repeated(a) for a in grid),
        gaussians=gaussians,
    )
    arrays.update(
        explanations(
            plan,
            gaussians,
            arrays,
            *(repeated(a) for a in (fc_reason, an_reason, beyond, cov.inits_s)),
        )
    )
    arrays["run_init_s"] = repeated(cov.inits_s)
    first = {name: a[:n_days] for name, a in arrays.items()}
    # the cross-validated set is decided per (day, lead) only: no per-altitude arrays kept
    cv = _per_lead({name: a[n_days:] for name, a in arrays.items()}) if passes > 1 else None
    return first, cv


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
    decided_only: tuple[int, ...] = ()
    """The sets of which only the (day, lead) arrays are kept (what the decisions read)."""


def _per_lead(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The (day, lead) arrays of ``arrays``: what the decisions read."""
    return {k: a for k, a in arrays.items() if a.ndim == 2}


def _day_sets_block(
    item, *, jobs: list[DaySets], analysis_paths, forecast_paths
) -> list[BlockResult]:
    """:func:`optimize_block` of the task ``item`` = (set index, dates): every job's
    launches of that set on those dates."""
    s, dates = item
    block_jobs = [
        BlockJob(on_dates(job.sets[s], dates), job.plan, job.issued or None, job.day_stats or None)
        for job in jobs
    ]
    results = optimize_block(
        block_jobs, analysis_paths=analysis_paths, forecast_paths=forecast_paths
    )
    return [
        dataclasses.replace(r, arrays=_per_lead(r.arrays)) if s in job.decided_only else r
        for r, job in zip(results, jobs, strict=True)
    ]


def optimize_day_sets(cfg, rep, jobs: list[DaySets]) -> list[list[BlockResult]]:
    """Every set of every job in blocks of dates through dask, one task per (set, block)
    holding every job (the hours of a launch window cover the same dates, and their runs
    share the snapshots read once: :func:`optimize_block`); returns each job's sets, merged."""
    analysis_paths, forecast_paths = input_paths(cfg)
    n_sets = max((len(job.sets) for job in jobs), default=0)
    items = [
        (s, dates)
        for s in range(n_sets)
        for dates in date_blocks([job.sets[s] for job in jobs], BLOCK_DAYS, BLOCK_LAUNCHES)
    ]
    results = map_blocks(
        _day_sets_block,
        items,
        cfg,
        rep,
        label="optimize",
        jobs=jobs,
        analysis_paths=analysis_paths,
        forecast_paths=forecast_paths,
    )
    of_set = [s for s, _ in items]
    return [
        [
            merge_blocks([r[j] for r, s_item in zip(results, of_set, strict=True) if s_item == s])
            for s in range(len(job.sets))
        ]
        for j, job in enumerate(jobs)
    ]
