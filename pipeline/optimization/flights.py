"""Free-lift optimisation of a block of launches (Morani et al. 2009 Sec. III, Eqs. 11-23).

:func:`optimize_days` flies every (day, lead, free lift) of the grid in one call, evaluates
P_hat on the grid, refines its maximum (Eq. 19) and the bounds where P_hat = p0 (Eq. 23) for
every (day, lead) at once, then flies the forecast and the "actual" trajectory at f_opt.

The grid's trajectories are flown at every FLOWN_EVERY-th free lift (and the grid's last and
reference free lifts) and interpolated between them by cubic Lagrange polynomials in F_L;
a trajectory whose interpolation meets one that left the data, or whose error estimate (two
stencils disagree) is above a tolerance, is flown itself. Between grid
points the refinement interpolates linearly in free lift (its curvature in F_L gives errors
below a metre on a 200-point grid) while t_h is exact.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from pipeline.balloon.ascent import flight_duration_s
from pipeline.constants import R_EARTH_M
from pipeline.stats.error_stats import VelocityErrorStats
from pipeline.stats.probability import optimize_free_lift, p_good, p_hat
from pipeline.stats.zones import zone_outcome


@dataclasses.dataclass(frozen=True)
class DayPlan:
    """What every day's optimisation shares: grids, reference ascent, statistics, zone.

    altitude_m (A,) [m]; t_h_hat_s (A,): reference ascent time [s]; free_lift (F,) [-];
    scale(F_L) -> k of Eq. 11; leads_h (L,); stats: the statistics of the sources fc-LL
    of the leads, (L, A), under their centre convention; zones (Z, 4) [deg]; h1_m, h2_m
    [m]; site_lat_deg, site_lon_deg [deg]; p0, reference_free_lift [-].
    """

    altitude_m: np.ndarray
    t_h_hat_s: np.ndarray
    free_lift: np.ndarray
    scale: Callable
    leads_h: np.ndarray
    stats: VelocityErrorStats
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
        """Grid altitudes up to the first at or above h2 (all the optimisation flies)."""
        n_below = int(np.searchsorted(self.altitude_m, self.h2_m, side="left"))
        return min(n_below + 1, self.altitude_m.size)

    @property
    def band(self) -> slice:
        """The grid altitudes P_hat's band [h1, h2] is interpolated from: the last below
        h1 to the first at or above h2 (Eq. 18)."""
        below = int(np.searchsorted(self.altitude_m, self.h1_m, side="left"))
        return slice(max(below - 1, 0), self.n_band)

    def t_h_s(self, free_lift) -> np.ndarray:
        """t_h at each free lift: t_h_hat / k (Eq. 11), shape (*free_lift.shape, A). [s]"""
        k = np.asarray(self.scale(np.asarray(free_lift, dtype=float)), dtype=float)
        return self.t_h_hat_s / k[..., None]

    def slowest_flight_s(self) -> float:
        """Duration of the slowest ascent of the free-lift grid (its lowest free lift). [s]"""
        return flight_duration_s(self.t_h_hat_s, float(self.scale(self.free_lift.min())))


def fly(integrate, field, launch_s, plan: DayPlan, t_h_s: np.ndarray, run):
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


GRID_VALUES_PER_SLICE = 2**18
"""P_hat on the grid is evaluated for this many (day, lead, free lift, altitude) values at a
time: its temporaries (a dozen of that size, float64) stay under about 25 MB."""
FLOWN_EVERY = 8
"""Grid free lifts per flown one in :func:`fly_grid`. On the default world the interpolated
trajectories are within 3 m of flown ones (P_hat within 1e-4, no decision changes)."""
INTERPOLATION_TOLERANCE_M = 2.0
"""A grid trajectory whose two cubic interpolations differ by more at an altitude of the
band is flown [m]: near a sharp feature of the wind the position is not smooth in F_L."""


def flown_free_lifts(free_lift: np.ndarray, reference_free_lift: float) -> np.ndarray:
    """Indices of the grid's free lifts that :func:`fly_grid` flies: every FLOWN_EVERY-th,
    the last and the reference one (all of them on a grid of fewer than 5 flown)."""
    keep = np.zeros(free_lift.size, dtype=bool)
    keep[::FLOWN_EVERY] = keep[-1] = True
    keep |= free_lift == reference_free_lift
    return np.flatnonzero(keep) if keep.sum() >= 5 else np.arange(free_lift.size)


def cubic_interpolation(nodes: np.ndarray, x: np.ndarray, shift: int = 0) -> np.ndarray:
    """Cubic Lagrange interpolation from ascending ``nodes`` (n >= 5) to ``x`` (F,) as an
    (F, n) matrix of weights, four per row: the two nodes around x and one on each side
    inside the range; ``shift`` 1 takes the four nodes one further (one back at the end),
    whose difference from the first estimates the error. At a node its own weight is 1."""
    j = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)
    start = np.clip(j - 1, 0, nodes.size - 4)
    if shift:
        start = np.where(start + 1 <= nodes.size - 4, start + 1, start - 1)
    index = start[:, None] + np.arange(4)
    xs = nodes[index]
    weights = np.ones(index.shape)
    for k in range(4):
        for m in range(4):
            if m != k:
                weights[:, k] *= (x - xs[:, m]) / (xs[:, k] - xs[:, m])
    matrix = np.zeros((x.size, nodes.size))
    np.put_along_axis(matrix, index, weights, axis=1)
    return matrix


def fly_grid(plan: DayPlan, forecast_field, launch_s, forecast_run, integrate=None):
    """Forecast trajectories (lat, lon) (D, L, F, b) [deg] of every (day, lead, free lift)
    of the grid at the altitudes of ``plan.band``: the free lifts of :func:`flown_free_lifts`
    flown in one call, the others interpolated (cubic in F_L), and flown where the
    interpolation meets a trajectory that left the data (NaN) or its error estimate exceeds
    INTERPOLATION_TOLERANCE_M.

    launch_s (D,) [s since 1970-01-01 UTC]; forecast_run (D, L): the run of each (day, lead)
    in ``forecast_field`` (-1: no run, not flown, NaN).
    """
    if integrate is None:
        from pipeline.trajectory import integrate_ascents as integrate
    launch_s = np.atleast_1d(np.asarray(launch_s, dtype=float))
    n_days, n_leads, f = launch_s.size, plan.leads_h.size, plan.free_lift
    forecast_run = np.asarray(forecast_run, dtype=np.int64).reshape(n_days * n_leads)
    t_h_grid = plan.t_h_s(f)[:, : plan.n_band]  # (F, nb)
    flown = flown_free_lifts(f, plan.reference_free_lift)

    def fly_rows(rows: np.ndarray, free_lift_index: np.ndarray):
        """Trajectories (r, b) of the (day, lead) ``rows`` at the grid's free lifts."""
        lat, lon = fly(
            integrate,
            forecast_field,
            launch_s[rows // n_leads],
            plan,
            t_h_grid[free_lift_index],
            run=forecast_run[rows],
        )
        return lat[:, plan.band], lon[:, plan.band]

    runs = np.arange(n_days * n_leads)
    lat_n, lon_n = (
        a.reshape(runs.size, flown.size, -1)
        for a in fly_rows(np.repeat(runs, flown.size), np.tile(flown, runs.size))
    )
    if flown.size == f.size:
        lat, lon = lat_n, lon_n
    else:
        nodes = f[flown]
        left = np.isnan(lat_n)
        lat_0, lon_0 = np.where(left, 0.0, lat_n), np.where(left, 0.0, lon_n)
        interpolated = []
        for shift in (0, 1):
            weights = cubic_interpolation(nodes, f, shift)
            # (r, F, b): no NaN among its four nodes
            reached = (weights != 0.0).astype(float) @ left.astype(float) == 0.0
            interpolated.append([np.where(reached, weights @ a, np.nan) for a in (lat_0, lon_0)])
        (lat, lon), (lat_2, lon_2) = interpolated
        lat[:, flown], lon[:, flown] = lat_n, lon_n
        metres = np.radians(1.0) * R_EARTH_M
        estimate = np.hypot(lat - lat_2, (lon - lon_2) * np.cos(np.radians(lat))) * metres
        redo = ~(estimate <= INTERPOLATION_TOLERANCE_M).all(axis=-1)  # NaN included
        redo[:, flown] = False
        redo &= (forecast_run >= 0)[:, None]
        rows, free_lift_index = np.nonzero(redo)
        if rows.size:
            lat[rows, free_lift_index], lon[rows, free_lift_index] = fly_rows(rows, free_lift_index)
    shape = (n_days, n_leads, f.size, lat.shape[-1])
    return lat.reshape(shape), lon.reshape(shape)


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
    grid=None,
    gaussians=None,
) -> dict[str, np.ndarray]:
    """Steps 1-4 of the module docstring for D launches at once; arrays (D, L, ...).

    launch_s (D,): launch times [s since 1970-01-01 UTC]; forecast_field holds the forecast
    runs, ``forecast_run`` (D, L) the run of each (day, lead) (default d L + i; -1: no run,
    not flown); analysis_field: the "actual" atmosphere, ``analysis_run`` (D,) each day's
    run (default d; -1: no analyses, not flown); fixed_f_opt (D, L): an f_opt already issued
    (NaN: optimise), flown as it is; integrate: ``integrate_ascents`` (or a stand-in of the
    same signature). ``grid``: the grid's trajectories of :func:`fly_grid` when already
    flown (they do not depend on the statistics); ``gaussians``: (mean_e, std_e, mean_n,
    std_n), each (L, A) or per day (D, L, A) [m s-1] (default: ``plan.stats.gaussians()``).
    The refinement of Eqs. 19 and 23 runs on all (day, lead) problems at once.
    Returns p_hat (D, L, F), f_opt, p_opt (NaN: missing data), f_bar_min, f_bar_max,
    f_bar_min_at_limit, f_bar_max_at_limit (P_hat >= p0 at the grid's bound), altitude_best
    (D, L), lat_pred, lon_pred, t_h, p_good, lat_actual, lon_actual (D, L, A), actual_success
    (D, L) as 1.0/0.0/NaN (:func:`pipeline.stats.zones.zone_outcome`; NaN: unknown).
    """
    if integrate is None:
        from pipeline.trajectory import integrate_ascents as integrate
    launch_s = np.atleast_1d(np.asarray(launch_s, dtype=float))
    n_days, n_leads, f = launch_s.size, plan.leads_h.size, plan.free_lift
    n_runs, band_of = n_days * n_leads, plan.band
    if forecast_run is None:
        forecast_run = np.arange(n_runs)
    if analysis_run is None:
        analysis_run = np.arange(n_days)
    forecast_run = np.asarray(forecast_run, dtype=np.int64).reshape(n_runs)
    if grid is None:
        grid = fly_grid(plan, forecast_field, launch_s, forecast_run, integrate)
    lat, lon = grid
    alt_b = plan.altitude_m[band_of]
    t_h_grid = plan.t_h_s(f)[:, band_of]  # (F, b)
    if gaussians is None:
        gaussians = plan.stats.gaussians()  # (L, A), the centre applied
    g_e, g_se, g_n, g_sn = gaussians
    mean_e, std_e, mean_n, std_n = (s[..., band_of] for s in gaussians)  # (..., L, b)
    band = (plan.zones, alt_b, plan.h1_m, plan.h2_m)
    per_free_lift = (
        mean_e[..., None, :],
        std_e[..., None, :],
        mean_n[..., None, :],
        std_n[..., None, :],
    )
    per_slice = max(GRID_VALUES_PER_SLICE // max(lat[0].size, 1), 1)  # days

    def p_hat_grid(d: slice) -> np.ndarray:
        """P_hat on the grid for the days ``d`` (the statistics given per day sliced too)."""
        me, se, mn, sn = (g[d] if g.ndim == lat.ndim else g for g in per_free_lift)
        return p_hat(lat[d], lon[d], t_h_grid, me, se, mn, sn, *band)

    p_grid = np.concatenate(
        [p_hat_grid(slice(d, d + per_slice)) for d in range(0, n_days, per_slice)]
    )
    lat_r, lon_r = (a.reshape(n_runs, *a.shape[2:]) for a in (lat, lon))  # (D L, F, b)
    stats_r = [  # (D L, b): per lead, or per day and lead
        np.broadcast_to(s, (n_days, n_leads, s.shape[-1])).reshape(n_runs, -1)
        for s in (mean_e, std_e, mean_n, std_n)
    ]

    def p_hat_at(x: np.ndarray, runs: np.ndarray) -> np.ndarray:
        """P_hat of the (day, lead) ``runs`` (flat indices) at free lifts x (k,); trajectories
        linear in F_L between grid points."""
        j = np.clip(np.searchsorted(f, x, side="right") - 1, 0, f.size - 2)
        w = ((x - f[j]) / (f[j + 1] - f[j]))[:, None]
        lat_x = lat_r[runs, j] * (1.0 - w) + lat_r[runs, j + 1] * w
        lon_x = lon_r[runs, j] * (1.0 - w) + lon_r[runs, j + 1] * w
        t_h_x = plan.t_h_s(x)[:, band_of]
        me, se, mn, sn = (s[runs] for s in stats_r)
        return p_hat(lat_x, lon_x, t_h_x, me, se, mn, sn, *band)

    f_opt, _, f_lo, f_hi = optimize_free_lift(
        f, p_grid, p_hat_at, plan.p0, plan.reference_free_lift
    )
    if fixed_f_opt is not None:
        f_opt = np.where(np.isfinite(fixed_f_opt), fixed_f_opt, f_opt)
    t_h_opt = plan.t_h_s(f_opt)  # (D, L, A)
    flat = (np.repeat(launch_s, n_leads), plan, t_h_opt.reshape(n_runs, -1))
    lat_pred, lon_pred = fly(integrate, forecast_field, *flat, run=forecast_run)
    lat_act, lon_act = fly(
        integrate, analysis_field, *flat, run=np.repeat(np.asarray(analysis_run), n_leads)
    )
    shape = t_h_opt.shape
    lat_pred, lon_pred, lat_act, lon_act = (
        a.reshape(shape) for a in (lat_pred, lon_pred, lat_act, lon_act)
    )
    pg = p_good(lat_pred, lon_pred, t_h_opt, g_e, g_se, g_n, g_sn, plan.zones)
    p_opt, h_best = p_hat(
        lat_pred,
        lon_pred,
        t_h_opt,
        g_e,
        g_se,
        g_n,
        g_sn,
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
