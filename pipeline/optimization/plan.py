"""The shared part of every day's optimisation, from the configuration (Eqs. 9-11)."""

from __future__ import annotations

import functools

import numpy as np

from pipeline.days import reference_ascent
from pipeline.io import products
from pipeline.optimization.flights import DayPlan
from pipeline.outputs import ERROR_STATS_NAME, lead_source
from pipeline.stats.error_stats import VelocityErrorStats
from pipeline.stats.probability import free_lift_grid, zone_bounds


def lead_stats(
    cfg, leads_h: np.ndarray, altitude_m: np.ndarray, launch_hour: int | None = None
) -> VelocityErrorStats:
    """The statistics of the sources fc-LL of ``leads_h`` from OUT/error_stats.nc, (L, A),
    under the config's ``[stats] centre`` (those of ``launch_hour`` in a launch window)."""
    return lead_stats_by_hour(cfg, leads_h, altitude_m, [launch_hour])[launch_hour]


def lead_stats_by_hour(cfg, leads_h: np.ndarray, altitude_m: np.ndarray, launch_hours) -> dict:
    """:func:`lead_stats` of each of ``launch_hours``, error_stats.nc read once."""
    return products.read_error_stats_by_hour(
        cfg.out_dir / ERROR_STATS_NAME,
        [lead_source(lead) for lead in leads_h],
        launch_hours,
        altitude_m,
        centre=cfg.stats.centre,
    )


def make_plan(
    cfg, altitude_m: np.ndarray, leads_h: np.ndarray, stats: VelocityErrorStats
) -> DayPlan:
    """The shared part of every day's optimisation, from the config (Eqs. 9-11)."""
    from pipeline.balloon.ascent import scale_factor

    b = cfg.balloon
    profile = reference_ascent(cfg, altitude_m)
    return DayPlan(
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
