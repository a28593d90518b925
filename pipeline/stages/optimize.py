"""`optimize`: optimal free lift per day and forecast lead (Morani et al. 2009, Sec. III).

For every campaign day (or ``--day``) and every forecast lead:

1. the forecast trajectory is integrated at every free lift of the grid
   (``balloon.free_lift_steps`` points on [free_lift_min, free_lift_max] plus the reference
   free lift): each free lift scales the reference rate of climb by k (Eq. 11), so the
   times t_h = t_h_hat / k and the trajectory change; one call to ``integrate_ascents`` per
   block of days flies every (day, lead, free lift) at once, up to the first grid altitude
   at or above h2;
2. P_hat (Eqs. 14-18) is evaluated on the whole (day, lead, free lift) grid at once from
   the fitted statistics of each lead (OUT/error_stats.nc, source ``fc-LL``);
3. the grid maximum is refined by Brent's bounded method (Eq. 19) and the free lifts where
   P_hat = p0 are found by bisection on each side (Eq. 23), both vectorised over every
   (day, lead) of the block (pipeline.stats.probability); between grid points
   the trajectory is interpolated linearly in free lift (its curvature in F_L gives errors
   below a metre on a 200-point grid) while t_h is exact;
4. the forecast trajectory at f_opt is integrated again over the whole altitude grid, and so
   is the "actual" one (the analysis at launch time, time-interpolated) flown with that
   f_opt: its success against the zone (crossings between grid altitudes included) is
   ``actual_success``; P_opt and P_good(h) are those of the exact trajectory at f_opt;
5. M_gas_opt (Eq. 20) and the gas-mass margins of the balloon P_hat was computed for
   (``dm_upper_kg``, ``dm_lower_kg``: Eq. 20 at f_bar_max, f_bar_min), Eq. 24 as printed
   beside them (``dm_lower_eq24_kg``, divided by M_gr alone), and ``f_bar_*_at_limit`` where
   P_hat is still >= p0 at the structural free-lift limit (the true bound lies beyond);
6. the decision of Sec. IV against the lead's threshold from OUT/thresholds.csv
   (:func:`pipeline.stages.decide.launch_decision`).

Outputs (atomic): OUT/decisions.csv and OUT/optimize.nc for the campaign days (DESIGN 4.4;
``--day`` replaces that day's rows and keeps the others), and, on a full run,
OUT/optimize_history.csv: the same optimisation on every history day (day, lead_h, f_opt,
p_opt, actual_success, decision), which `decide` scores (Brier, reliability) together with
the campaign. Scores on history days are in-sample (the statistics were fitted on them).
Days run in blocks of up to BLOCK_DAYS through dask (:mod:`pipeline.compute`, so
``--scheduler tcp://...`` gives the same results): one field load per block, one forecast
field holding every (day, lead) run. A day whose data are incomplete (a forecast init
missing, a window not covered, NaN values) is skipped and listed in manifest.json.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from pipeline.balloon.gas import DM_LOWER_NOTE, gas_mass_kg, gas_mass_margins
from pipeline.compute import map_blocks
from pipeline.coverage import analysis_availability, forecast_availability, input_paths, iso
from pipeline.days import altitude_grid, campaign_days, history_days, reference_ascent
from pipeline.errors import ConfigError, DataError, InputError
from pipeline.io.atomic import write_csv_atomic, write_netcdf_atomic
from pipeline.io.manifest import update_manifest
from pipeline.io.readers import open_cached
from pipeline.outputs import (
    BOARD,
    CONFIRM,
    DECISION_COLUMNS,
    DECISION_EXTRA_COLUMNS,
    DECISIONS_NAME,
    ERROR_STATS_NAME,
    FAILURE,
    HISTORY_COLUMNS,
    HISTORY_NAME,
    NO_DATA,
    OPTIMIZE_NAME,
    OUTCOME_COLUMNS,
    PENDING,
    STOP,
    SUCCESS,
    THRESHOLDS_NAME,
    UNKNOWN,
)
from pipeline.stats.probability import (
    free_lift_grid,
    optimize_free_lift,
    p_good,
    p_hat,
    zone_bounds,
)
from pipeline.stats.zones import zone_outcome

STAT_NAMES = ("mean_east", "std_east", "mean_north", "std_north")
BLOCK_DAYS = 32
"""Launch days per dask task: their (day, lead, free lift) trajectories fly in one call."""


@dataclasses.dataclass(frozen=True)
class DayPlan:
    """What every day's optimisation shares: grids, reference ascent, statistics, zone.

    altitude_m (A,) [m]; t_h_hat_s (A,): reference ascent time [s]; free_lift (F,) [-];
    scale(F_L) -> k of Eq. 11; leads_h (L,); stats: (mean_east, std_east, mean_north,
    std_north) each (L, A) [m s-1]; zones (Z, 4) [deg]; h1_m, h2_m [m]; site_lat_deg,
    site_lon_deg [deg]; p0, reference_free_lift [-].
    """

    altitude_m: np.ndarray
    t_h_hat_s: np.ndarray
    free_lift: np.ndarray
    scale: Callable
    leads_h: np.ndarray
    stats: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    zones: np.ndarray
    h1_m: float
    h2_m: float
    site_lat_deg: float
    site_lon_deg: float
    p0: float
    reference_free_lift: float
    site_altitude_m: float = 0.0

    @property
    def n_band(self) -> int:
        """Grid altitudes up to the first at or above h2 (all the optimisation needs)."""
        return int(
            min(np.searchsorted(self.altitude_m, self.h2_m, side="left") + 1, self.altitude_m.size)
        )

    def t_h_s(self, free_lift) -> np.ndarray:
        """t_h at each free lift: t_h_hat / k (Eq. 11), shape (*free_lift.shape, A). [s]"""
        k = np.asarray(self.scale(np.asarray(free_lift, dtype=float)), dtype=float)
        return self.t_h_hat_s / k[..., None]


def _fly(integrate, field, launch_s, plan: DayPlan, t_h_s: np.ndarray, run):
    """Trajectories (lat, lon) (n, m) of n ascents from the site: launch times launch_s (n,)
    [s since 1970], times t_h_s (n, m) [s], run (n,) each one's run in ``field``; rows whose
    run is negative (no data) are not flown and stay NaN."""
    n, m = t_h_s.shape
    lat, lon = np.full((n, m), np.nan), np.full((n, m), np.nan)
    fly = np.flatnonzero(run >= 0)
    if fly.size:
        traj = integrate(
            field,
            launch_s[fly],
            np.full(fly.size, plan.site_lat_deg),
            np.full(fly.size, plan.site_lon_deg),
            plan.altitude_m[:m],
            t_h_s[fly],
            run=run[fly],
            launch_altitude_m=plan.site_altitude_m,
        )
        lat[fly], lon[fly] = traj.lat, traj.lon
    return lat, lon


def optimize_days(
    plan: DayPlan,
    forecast_field,
    analysis_field,
    launch_s,
    integrate=None,
    *,
    forecast_run=None,
    analysis_run=None,
    fixed_f_opt=None,
) -> dict[str, np.ndarray]:
    """Steps 1-4 of the module docstring for D launches at once; arrays (D, L, ...).

    launch_s (D,): launch times [s since 1970-01-01 UTC]; forecast_field holds the forecast
    runs, ``forecast_run`` (D, L) the run of each (day, lead) (default d L + i; -1: no run,
    not flown); analysis_field: the "actual" atmosphere, ``analysis_run`` (D,) each day's
    run (default d; -1: no analyses, not flown); fixed_f_opt (D, L): an f_opt already issued
    (NaN: optimise), flown as it is; integrate: ``integrate_ascents`` (or a stand-in of the
    same signature). Every (day, lead, free lift) of the grid is flown in one call, and the
    refinement of Eqs. 19 and 23 runs on all (day, lead) problems at once.
    Returns p_hat (D, L, F), f_opt, p_opt (NaN: missing data), f_bar_min, f_bar_max,
    f_bar_min_at_limit, f_bar_max_at_limit (P_hat >= p0 at the grid's bound), altitude_best
    (D, L), lat_pred, lon_pred, t_h, p_good, lat_actual, lon_actual (D, L, A), actual_success
    (D, L) as 1.0/0.0/NaN (:func:`pipeline.stats.zones.zone_outcome`; NaN: unknown).
    """
    if integrate is None:
        from pipeline.trajectory import integrate_ascents as integrate
    launch_s = np.atleast_1d(np.asarray(launch_s, dtype=float))
    n_days, n_leads, f = launch_s.size, plan.leads_h.size, plan.free_lift
    n_runs, nb = n_days * n_leads, plan.n_band
    if forecast_run is None:
        forecast_run = np.arange(n_runs)
    if analysis_run is None:
        analysis_run = np.arange(n_days)
    forecast_run = np.asarray(forecast_run, dtype=np.int64).reshape(n_runs)
    alt_b = plan.altitude_m[:nb]
    t_h_grid = plan.t_h_s(f)[:, :nb]  # (F, nb)
    lat, lon = _fly(
        integrate,
        forecast_field,
        np.repeat(launch_s, n_leads * f.size),
        plan,
        np.tile(t_h_grid, (n_runs, 1)),
        run=np.repeat(forecast_run, f.size),
    )
    lat = lat.reshape(n_days, n_leads, f.size, nb)
    lon = lon.reshape(n_days, n_leads, f.size, nb)
    stats_b = [s[:, :nb] for s in plan.stats]  # (L, nb)
    band = (plan.zones, alt_b, plan.h1_m, plan.h2_m)
    p_grid = p_hat(lat, lon, t_h_grid, *(s[:, None] for s in stats_b), *band)
    day_i, lead_i = np.indices((n_days, n_leads))

    def p_hat_at(x: np.ndarray) -> np.ndarray:
        """P_hat of every (day, lead) at free lifts x (D, L); trajectories linear in F_L."""
        j = np.clip(np.searchsorted(f, x, side="right") - 1, 0, f.size - 2)
        w = ((x - f[j]) / (f[j + 1] - f[j]))[..., None]
        lat_x = lat[day_i, lead_i, j] * (1.0 - w) + lat[day_i, lead_i, j + 1] * w
        lon_x = lon[day_i, lead_i, j] * (1.0 - w) + lon[day_i, lead_i, j + 1] * w
        return p_hat(lat_x, lon_x, plan.t_h_s(x)[..., :nb], *stats_b, *band)

    f_opt, _, f_lo, f_hi = optimize_free_lift(
        f, p_grid, p_hat_at, plan.p0, plan.reference_free_lift
    )
    if fixed_f_opt is not None:
        f_opt = np.where(np.isfinite(fixed_f_opt), fixed_f_opt, f_opt)
    t_h_opt = plan.t_h_s(f_opt)  # (D, L, A)
    flat = (np.repeat(launch_s, n_leads), plan, t_h_opt.reshape(n_runs, -1))
    lat_pred, lon_pred = _fly(integrate, forecast_field, *flat, run=forecast_run)
    lat_act, lon_act = _fly(
        integrate, analysis_field, *flat, run=np.repeat(np.asarray(analysis_run), n_leads)
    )
    shape = t_h_opt.shape
    lat_pred, lon_pred, lat_act, lon_act = (
        a.reshape(shape) for a in (lat_pred, lon_pred, lat_act, lon_act)
    )
    pg = p_good(lat_pred, lon_pred, t_h_opt, *plan.stats, plan.zones)
    p_opt, h_best = p_hat(
        lat_pred,
        lon_pred,
        t_h_opt,
        *plan.stats,
        plan.zones,
        plan.altitude_m,
        plan.h1_m,
        plan.h2_m,
        return_altitude=True,
    )
    outcome = zone_outcome(
        lat_act, lon_act, t_h_opt, plan.altitude_m, plan.h1_m, plan.h2_m, plan.zones
    )
    acceptable = p_opt >= plan.p0
    return {
        "p_hat": p_grid,
        "f_opt": f_opt,
        "p_opt": p_opt,
        "f_bar_min": np.where(acceptable, f_lo, np.nan),
        "f_bar_max": np.where(acceptable, f_hi, np.nan),
        "f_bar_min_at_limit": acceptable & (p_grid[..., 0] >= plan.p0),
        "f_bar_max_at_limit": acceptable & (p_grid[..., -1] >= plan.p0),
        "altitude_best": h_best,
        "lat_pred": lat_pred,
        "lon_pred": lon_pred,
        "t_h": t_h_opt,
        "p_good": pg,
        "lat_actual": lat_act,
        "lon_actual": lon_act,
        "actual_success": outcome,
    }


def first_gap_m(lat: np.ndarray, t_h_s: np.ndarray, altitude_m: np.ndarray, n: int):
    """First grid altitude below index n where a trajectory has no position although the
    balloon reaches it (t_h finite): where it left the data; NaN if none. (..., A) -> (...)"""
    gap = np.isnan(lat[..., :n]) & np.isfinite(t_h_s[..., :n])
    return np.where(gap.any(axis=-1), altitude_m[np.argmax(gap, axis=-1)], np.nan)


# ----------------------------------------------------------------------------- stage inputs


def _need(path: Path, stage: str) -> Path:
    if not path.exists():
        raise InputError(f"{path}: not found; run `balloon-pipeline {stage}` first")
    return path


def _truthy(value) -> bool:
    return str(value).strip().lower() in ("1", "true", "yes")


def read_error_stats(cfg, leads_h: np.ndarray, altitude_m: np.ndarray):
    """(mean_east, std_east, mean_north, std_north) (L, A) of sources fc-LL (the means zero
    when ``[stats] centre = "prediction"``), whether synthetic, and fit-stats' centre reason."""
    path = _need(cfg.out_dir / ERROR_STATS_NAME, "fit-stats")
    try:
        ds = xr.open_dataset(path, engine="netcdf4")
    except (OSError, ValueError) as err:
        raise DataError(f"{path}: cannot read as netCDF ({err})") from None
    with ds:
        missing = [v for v in STAT_NAMES if v not in ds.variables]
        if missing:
            raise DataError(f"{path}: missing variable(s) {', '.join(missing)} (DESIGN 4.4)")
        alt = ds["altitude"].values.astype(float)
        if alt.shape != altitude_m.shape or not np.allclose(alt, altitude_m):
            raise DataError(
                f"{path}: altitude: grid differs from the config's [stats] grid; "
                "rerun build-db and fit-stats"
            )
        sources = [f"fc-{int(lead):02d}" for lead in leads_h]
        absent = [s for s in sources if s not in [str(v) for v in ds["source"].values]]
        if absent:
            raise DataError(f"{path}: source: no statistics for {', '.join(absent)}")
        stats = tuple(
            ds[v].sel(source=sources).transpose("source", "altitude").values.astype(float)
            for v in STAT_NAMES
        )
        synthetic = _truthy(ds.attrs.get("synthetic", 0)) or bool(cfg.data.synthetic)
        reason = str(ds.attrs.get("centre_reason", ""))
    if cfg.stats.centre == "prediction":  # P_good centred on the raw prediction
        stats = (np.zeros_like(stats[0]), stats[1], np.zeros_like(stats[2]), stats[3])
    return stats, synthetic, reason


def read_thresholds(cfg, leads_h: np.ndarray) -> np.ndarray:
    """Decision threshold of each lead (L,) from thresholds.csv (NaN: undefined index)."""
    path = _need(cfg.out_dir / THRESHOLDS_NAME, "indices")
    try:
        df = pd.read_csv(path)
    except (OSError, ValueError) as err:
        raise DataError(f"{path}: cannot read as CSV ({err})") from None
    if not {"lead_h", "threshold"} <= set(df.columns):
        raise DataError(f"{path}: expected columns lead_h, threshold; found {list(df.columns)}")
    by_lead = dict(zip(df["lead_h"].astype(int), df["threshold"].astype(float), strict=True))
    missing = [int(lead) for lead in leads_h if int(lead) not in by_lead]
    if missing:
        raise DataError(f"{path}: lead_h: no threshold for lead(s) {missing} h; rerun indices")
    return np.array([by_lead[int(lead)] for lead in leads_h], dtype=float)


def make_plan(cfg, altitude_m: np.ndarray, leads_h: np.ndarray, stats) -> DayPlan:
    """The shared part of every day's optimisation, from the config (Eqs. 9-11)."""
    from pipeline.balloon.ascent import scale_factor

    b = cfg.balloon
    profile = reference_ascent(cfg, altitude_m)
    plan = DayPlan(
        altitude_m=altitude_m,
        t_h_hat_s=np.asarray(profile.t_h_s, dtype=float),
        free_lift=free_lift_grid(
            b.free_lift_min, b.free_lift_max, b.free_lift_steps, b.reference_free_lift
        ),
        scale=functools.partial(scale_factor, reference_free_lift=b.reference_free_lift, balloon=b),
        leads_h=leads_h,
        stats=stats,
        zones=zone_bounds(cfg.target.zones),
        h1_m=cfg.target.altitude_min_m,
        h2_m=cfg.target.altitude_max_m,
        site_lat_deg=cfg.site.lat,
        site_lon_deg=cfg.site.lon,
        p0=cfg.decision.p0,
        reference_free_lift=b.reference_free_lift,
        site_altitude_m=cfg.site.altitude_m,
    )
    try:
        plan.scale(plan.free_lift)
    except ValueError as err:
        raise ConfigError(f"{cfg.path}: balloon: {err}") from None
    return plan


@dataclasses.dataclass
class BlockResult:
    """The optimisation of the days of one block that could be flown, and why others not."""

    days: np.ndarray
    """Launch datetimes (d,) datetime64[ns]."""
    arrays: dict[str, np.ndarray]
    """:func:`optimize_days` output, each (d, L, ...)."""
    skipped: dict[str, str]
    """{YYYY-MM-DD: reason}"""


def optimize_block(
    days, *, plan: DayPlan, analysis_paths, forecast_paths, issued_f_opt=None
) -> BlockResult:
    """:func:`optimize_days` for the launch datetimes ``days`` (one dask task).

    One forecast field holds every available (day, lead) run of the block and one analysis
    field every covered day's window (:mod:`pipeline.coverage`). A (day, lead) whose run is
    missing, holds NaN, left the data or meets NaN statistics in [h1, h2] gets P_opt NaN and
    a ``reason``; a day whose analyses do not cover the flight gets the outcome "pending"
    (the analyses end before it) or "unknown". A day without any forecast run is skipped,
    with the reason. ``issued_f_opt``: {YYYY-MM-DD: f_opt (L,)} of decisions already issued.
    """
    from pipeline.atmosphere.wind_field import AnalysisField, ForecastField, to_seconds

    days = np.asarray(days, dtype="datetime64[ns]")
    ana, fc = open_cached("analysis", analysis_paths), open_cached("forecast", forecast_paths)
    flight_s = float(np.ceil(np.nanmax(plan.t_h_s(plan.free_lift[0]))))  # slowest ascent
    launch_s = to_seconds(days)
    fc_reason, inits = forecast_availability(launch_s, flight_s, fc, plan.leads_h)
    some = (fc_reason == "").any(axis=1)
    skipped = {str(d)[:10]: fc_reason[i, 0] for i, d in enumerate(days) if not some[i]}
    days, launch_s, fc_reason = days[some], launch_s[some], fc_reason[some]
    inits_s = np.stack([inits[lead][some] for lead in plan.leads_h], axis=1)  # (D, L)
    if days.size == 0:
        return BlockResult(days, {}, skipped)
    t_end = days + np.timedelta64(int(flight_s), "s")
    n_days, n_leads = days.size, plan.leads_h.size
    fc_ok = (fc_reason == "").ravel()
    init_ns = (inits_s.ravel()[fc_ok] * 1e9).astype(np.int64).astype("datetime64[ns]")
    fc_field = ForecastField.from_dataset(
        fc, init_ns, np.repeat(days, n_leads)[fc_ok], np.repeat(t_end, n_leads)[fc_ok]
    )
    forecast_run = np.full(n_days * n_leads, -1)
    forecast_run[fc_ok] = np.arange(fc_ok.sum())
    for r, k in enumerate(np.flatnonzero(fc_ok)):
        if not fc_field.finite_run[r]:
            fc_reason.flat[k] = (
                f"NaN in forecast {iso(inits_s.flat[k])} (fc-{plan.leads_h[k % n_leads]:02d})"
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
    arrays = optimize_days(
        plan,
        fc_field,
        an_field,
        launch_s,
        forecast_run=forecast_run.reshape(n_days, n_leads),
        analysis_run=analysis_run,
        fixed_f_opt=fixed,
    )
    last_analysis_s = float(to_seconds(ana["time"].values).max())
    arrays.update(
        _explanations(
            plan, arrays, fc_reason, an_reason, launch_s + flight_s > last_analysis_s, inits_s
        )
    )
    arrays["run_init_s"] = inits_s
    return BlockResult(days, arrays, skipped)


def _explanations(plan: DayPlan, arrays, fc_reason, an_reason, beyond, inits_s) -> dict:
    """Decision reasons and outcomes as text, (D, L) object arrays.

    reason: why P_opt is NaN (the run's reason, NaN statistics in the band, the trajectory
    at f_opt leaving the data); outcome: success | failure | unknown | pending with
    outcome_reason; ``beyond`` (D,): the flight ends after the last analysis (pending).
    """
    n_days, n_leads = fc_reason.shape
    leads = [f"fc-{int(lead):02d}" for lead in plan.leads_h]
    reason = np.array(fc_reason, dtype=object)
    nb = plan.n_band
    lo = max(int(np.searchsorted(plan.altitude_m, plan.h1_m, side="right")) - 1, 0)
    stats_nan = ~np.isfinite(np.stack(plan.stats)[:, :, lo:nb]).all(axis=0)  # (L, nb - lo)
    left_m = first_gap_m(arrays["lat_pred"], arrays["t_h"], plan.altitude_m, nb)
    act_left_m = first_gap_m(arrays["lat_actual"], arrays["t_h"], plan.altitude_m, nb)
    outcome = np.full((n_days, n_leads), "", dtype=object)
    outcome_reason = np.full((n_days, n_leads), "", dtype=object)
    for i, j in np.ndindex(n_days, n_leads):
        if np.isnan(arrays["p_opt"][i, j]) and not reason[i, j]:
            run = f"forecast {iso(inits_s[i, j])} ({leads[j]})"
            if stats_nan[j].any():
                h = plan.altitude_m[lo + int(np.argmax(stats_nan[j]))]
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


def _merge_blocks(parts: list[BlockResult]) -> BlockResult:
    """The blocks' days, arrays and skipped days, in block order."""
    done = [p for p in parts if p.days.size]
    arrays = (
        {k: np.concatenate([p.arrays[k] for p in done]) for k in done[0].arrays} if done else {}
    )
    days = np.concatenate([p.days for p in parts]) if parts else np.array([], "datetime64[ns]")
    return BlockResult(days, arrays, {d: why for p in parts for d, why in p.skipped.items()})


def _blocks(days: np.ndarray) -> list[np.ndarray]:
    """``days`` in consecutive blocks of at most BLOCK_DAYS, of nearly equal sizes."""
    return np.array_split(days, -(-days.size // BLOCK_DAYS)) if days.size else []


# ----------------------------------------------------------------------------- outputs


PER_LEAD = ("f_opt", "p_opt", "f_bar_min", "f_bar_max", "altitude_best", "actual_success")
PER_ALTITUDE = ("p_good", "lat_pred", "lon_pred", "t_h", "lat_actual", "lon_actual")


def iso_utc(t_s) -> np.ndarray:
    """Times [s since 1970] as ISO 8601 UTC text, ``YYYY-MM-DDTHH:MM:SSZ``."""
    secs = np.round(np.asarray(t_s, dtype=float)).astype(np.int64).astype("datetime64[s]")
    return np.char.add(np.datetime_as_string(secs, unit="s"), "Z").astype(object)


def decision_rows(cfg, result: BlockResult, thresholds: np.ndarray, leads_h: np.ndarray):
    """decisions.csv rows (DESIGN 4.4 columns first, then DECISION_EXTRA_COLUMNS)."""
    from pipeline.atmosphere.wind_field import to_seconds
    from pipeline.stages.decide import launch_decision

    n_days, n_leads = result.days.size, leads_h.size
    get = {k: result.arrays[k].reshape(-1) for k in result.arrays if result.arrays[k].ndim == 2}
    m_gas = gas_mass_kg(get["f_opt"], cfg.balloon)
    dm_up, dm_low, dm_eq24 = gas_mass_margins(
        get["f_bar_min"], get["f_bar_max"], m_gas, cfg.balloon
    )
    thr = np.tile(thresholds, n_days)
    launch_s = np.repeat(to_seconds(result.days), n_leads)
    issued_s = get["run_init_s"] + cfg.fetch.dissemination_delay_h * 3600.0
    due_s = launch_s - cfg.schedule.decision_lead_h * 3600.0
    columns = {
        "day": np.repeat(result.days, n_leads),
        "lead_h": np.tile(leads_h, n_days),
        "f_opt": get["f_opt"],
        "p_opt": get["p_opt"],
        "m_gas_opt_kg": m_gas,
        "f_bar_min": get["f_bar_min"],
        "f_bar_max": get["f_bar_max"],
        "dm_upper_kg": dm_up,
        "dm_lower_kg": dm_low,
        "threshold": thr,
        "decision": launch_decision(get["p_opt"], thr, cfg.decision.stop_probability),
        "actual_success": get["outcome"],
        "reason": get["reason"],
        "usable": issued_s <= due_s,
        "run_init": iso_utc(get["run_init_s"]),
        "issued_at": iso_utc(issued_s),
        "dm_lower_eq24_kg": dm_eq24,
        "f_bar_min_at_limit": get["f_bar_min_at_limit"],
        "f_bar_max_at_limit": get["f_bar_max_at_limit"],
        "altitude_best_m": get["altitude_best"],
        "outcome_reason": get["outcome_reason"],
    }
    return pd.DataFrame({c: columns[c] for c in DECISION_COLUMNS + DECISION_EXTRA_COLUMNS})


def optimize_dataset(cfg, plan: DayPlan, result: BlockResult, synthetic: bool):
    """optimize.nc: p_hat (day, lead_h, free_lift), per-altitude arrays at f_opt, per lead."""
    dla, dl = ("day", "lead_h", "altitude"), ("day", "lead_h")
    units = {
        "p_good": "1",
        "lat_pred": "degrees_north",
        "lon_pred": "degrees_east",
        "t_h": "s",
        "lat_actual": "degrees_north",
        "lon_actual": "degrees_east",
        "f_opt": "1",
        "p_opt": "1",
        "f_bar_min": "1",
        "f_bar_max": "1",
        "altitude_best": "m",
        "actual_success": "1",
    }
    names = {
        "p_good": "P_good(h) of the forecast trajectory at f_opt (Eq. 16)",
        "lat_pred": "forecast trajectory at f_opt",
        "lon_pred": "forecast trajectory at f_opt",
        "t_h": "time since launch at f_opt (Eq. 11 scaling of the reference ascent)",
        "lat_actual": "actual trajectory (analysis) flown with f_opt of this update",
        "lon_actual": "actual trajectory (analysis) flown with f_opt of this update",
        "f_opt": "optimal fractional free lift (Eq. 19)",
        "p_opt": "P_hat at f_opt (NaN: missing data, decision no-data)",
        "f_bar_min": "lowest free lift with P_hat >= p0 (Eq. 23)",
        "f_bar_max": "highest free lift with P_hat >= p0 (Eq. 23)",
        "altitude_best": "altitude of the maximum of P_good in [h1, h2] at f_opt",
        "actual_success": "1: the actual trajectory at f_opt reached the zone in [h1, h2], "
        "0: it did not, NaN: unknown or pending (decisions.csv actual_success says which)",
    }
    data = {
        "p_hat": (
            ("day", "lead_h", "free_lift"),
            result.arrays["p_hat"],
            {"units": "1", "long_name": "P_hat over free lift (Eq. 18)"},
        )
    }
    for k in PER_ALTITUDE + PER_LEAD:
        dims = dla if k in PER_ALTITUDE else dl
        data[k] = (dims, result.arrays[k], {"units": units[k], "long_name": names[k]})
    ds = xr.Dataset(
        data,
        coords={
            "day": ("day", result.days, {"long_name": "launch time"}),
            "lead_h": ("lead_h", plan.leads_h, {"units": "h", "long_name": "forecast lead"}),
            "free_lift": (
                "free_lift",
                plan.free_lift,
                {"units": "1", "long_name": "fractional free lift F_L"},
            ),
            "altitude": ("altitude", plan.altitude_m, {"units": "m", "long_name": "altitude"}),
        },
    )
    ds.attrs.update(
        {
            "Conventions": "CF-1.8",
            "title": "free-lift optimisation (Morani et al. 2009 Sec. III)",
            "source": "balloon-pipeline optimize",
            "config_sha256": cfg.sha256,
            "synthetic": int(synthetic),
            "p0": plan.p0,
            "h1_m": plan.h1_m,
            "h2_m": plan.h2_m,
            "reference_free_lift": plan.reference_free_lift,
            "dm_lower_note": DM_LOWER_NOTE,
        }
    )
    return ds


def read_issued(path: Path) -> pd.DataFrame | None:
    """The rows of an existing decisions.csv, read so that they write back byte for byte."""
    if not path.exists():
        return None
    text = {c: object for c in ("reason", "outcome_reason", "run_init", "issued_at")}
    return pd.read_csv(path, parse_dates=["day"], dtype=text)  # floats round-trip exactly


def issued_f_opt(old: pd.DataFrame | None, days: np.ndarray, leads_h: np.ndarray) -> dict:
    """{YYYY-MM-DD: f_opt (L,)} of the decisions in ``old`` already issued for ``days``
    (confirm, board or stop: a no-data row is computed again when the data arrive)."""
    if old is None:
        return {}
    out = {}
    for d in days:
        rows = old[(old["day"] == pd.Timestamp(d)) & old["decision"].isin([CONFIRM, BOARD, STOP])]
        if len(rows):
            f = rows.set_index("lead_h")["f_opt"].reindex(leads_h.tolist()).to_numpy(float)
            out[str(d)[:10]] = f
    return out


def _merge_csv(old: pd.DataFrame | None, new: pd.DataFrame) -> pd.DataFrame:
    """The rows of ``old`` for other days, then ``new``, sorted by day and lead (longest
    first). A (day, lead) decision already issued in ``old`` is kept as it was; only its
    outcome columns (OUTCOME_COLUMNS) take the new values (a decision is a record)."""
    if old is not None:
        key = ["day", "lead_h"]
        issued = old[old["decision"].isin([CONFIRM, BOARD, STOP])].set_index(key)
        fresh = new.set_index(key)
        keep = fresh.index.isin(issued.index)
        frozen = issued.loc[fresh.index[keep]].copy()
        for c in OUTCOME_COLUMNS:
            frozen[c] = fresh.loc[keep, c].to_numpy()
        fresh = pd.concat([frozen, fresh[~keep]])
        new = pd.concat(
            [old[~old["day"].isin(new["day"])], fresh.reset_index()], ignore_index=True
        )[list(new.columns)]
    return new.sort_values(["day", "lead_h"], ascending=[True, False]).reset_index(drop=True)


def _merge_nc(path: Path, new: xr.Dataset) -> xr.Dataset:
    """optimize.nc's other days and ``new``; InputError if the grids differ."""
    if not path.exists():
        return new
    with xr.open_dataset(path, engine="netcdf4") as old:
        old = old.load()
    for c in ("lead_h", "free_lift", "altitude"):
        if old[c].shape != new[c].shape or not np.allclose(old[c].values, new[c].values):
            raise InputError(
                f"{path}: {c}: grid differs from the config's; rerun optimize without --day"
            )
    keep = old.sel(day=~old["day"].isin(new["day"].values))
    return xr.concat([keep, new], dim="day", data_vars="all").sortby("day").assign_attrs(new.attrs)


def _select_days(cfg, day) -> tuple[np.ndarray, np.ndarray]:
    """(campaign launch datetimes to optimise, history ones) for ``--day`` or a full run."""
    camp = campaign_days(cfg)
    if day is None:
        return camp, np.setdiff1d(history_days(cfg), camp)
    pick = camp[camp.astype("datetime64[D]") == np.datetime64(day, "D")]
    if pick.size == 0:
        sc = cfg.schedule
        raise InputError(
            f"--day {day}: not a campaign day of {cfg.path} "
            f"([schedule] campaign_start {sc.campaign_start} to {sc.campaign_end})"
        )
    return pick, pick[:0]


def _optimize(
    cfg, rep, plan: DayPlan, day_sets: list[np.ndarray], issued: dict | None = None
) -> list[BlockResult]:
    """Every set of launch datetimes in blocks through dask (one task list for all sets);
    ``issued``: f_opt of decisions already issued ({YYYY-MM-DD: (L,)})."""
    analysis_paths, forecast_paths = input_paths(cfg)
    per_set = [_blocks(days) for days in day_sets]
    results = map_blocks(
        optimize_block,
        [b for blocks in per_set for b in blocks],
        cfg,
        rep,
        label="optimize",
        plan=plan,
        analysis_paths=analysis_paths,
        forecast_paths=forecast_paths,
        issued_f_opt=issued or None,
    )
    out, start = [], 0
    for blocks in per_set:
        out.append(_merge_blocks(results[start : start + len(blocks)]))
        start += len(blocks)
    return out


def run(cfg, rep, day=None, **_options) -> list[Path]:
    """Optimise every campaign day (or ``day``) and lead; write decisions.csv, optimize.nc."""
    t0 = time.monotonic()
    leads = np.array(sorted(cfg.schedule.forecast_leads_h, reverse=True), dtype=np.int64)
    alt = altitude_grid(cfg.stats, cfg.site.altitude_m)
    stats, synthetic, centre_reason = read_error_stats(cfg, leads, alt)
    thresholds = read_thresholds(cfg, leads)
    plan = make_plan(cfg, alt, leads, stats)
    camp, hist = _select_days(cfg, day)
    out = cfg.out_dir
    old = read_issued(out / DECISIONS_NAME) if day is not None else None
    campaign, history = _optimize(cfg, rep, plan, [camp, hist], issued_f_opt(old, camp, leads))
    skipped = {**campaign.skipped, **history.skipped}
    if not campaign.days.size:
        raise DataError(
            f"{cfg.resolve(cfg.data.forecast)}: no campaign day could be optimised "
            f"({'; '.join(f'{k}: {v}' for k, v in list(campaign.skipped.items())[:3])})"
        )
    rows = decision_rows(cfg, campaign, thresholds, leads)
    ds = optimize_dataset(cfg, plan, campaign, synthetic)
    ds.attrs.update({"centre": cfg.stats.centre, "centre_reason": centre_reason})
    if day is not None:
        rows = _merge_csv(old, rows)
        ds = _merge_nc(out / OPTIMIZE_NAME, ds)
    written = [
        write_csv_atomic(rows, out / DECISIONS_NAME),
        write_netcdf_atomic(ds, out / OPTIMIZE_NAME),
    ]
    if history.days.size:
        h_rows = decision_rows(cfg, history, thresholds, leads)[list(HISTORY_COLUMNS)]
        written.append(write_csv_atomic(h_rows, out / HISTORY_NAME))
    for path in written:
        rep.wrote(path)
    for d, why in skipped.items():
        rep.warn(f"optimize: skipped {d}: {why}")
    update_manifest(
        cfg,
        "optimize",
        timing_s=time.monotonic() - t0,
        skipped=skipped,
        extra={
            "campaign_days": int(campaign.days.size),
            "free_lifts": int(plan.free_lift.size),
            "synthetic": synthetic,
            "dm_lower_note": DM_LOWER_NOTE,
        },
    )
    mine = rows[rows["day"].isin(campaign.days)]
    counts = {
        "no-data": int((mine["decision"] == NO_DATA).sum()),
        "unusable": int((~mine["usable"].astype(bool)).sum()),
        **{o: int((mine["actual_success"] == o).sum()) for o in (UNKNOWN, PENDING)},
    }
    rep.result(
        f"optimize: {campaign.days.size} campaign day(s) x {leads.size} leads x "
        f"{plan.free_lift.size} free lifts"
        + (" (SYNTHETIC world)" if synthetic else "")
        + "; "
        + ", ".join(f"{k} {v}" for k, v in counts.items())
    )
    return written
