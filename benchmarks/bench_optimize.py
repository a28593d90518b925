"""P_hat over one day x 6 leads x 202 free lifts (Eqs. 14-18), against a Monte Carlo of it;
and the whole optimisation per launch day on the default world, in blocks against day by day.

Trajectories are a smooth synthetic family (drift growing with altitude and shrinking with
free lift as 1/k, Eq. 11) on the default 250 m grid; statistics grow with altitude and lead.
The baseline is :func:`p_hat_monte_carlo` with 10^4 members per (lead, free lift, altitude),
timed in the same run. The per-day line runs :func:`optimize_block` (field loads, every
(lead, free lift) trajectory, refinement, trajectories at f_opt) on history days of the
default world with fixed statistics, in one block of BLOCK_DAYS days against blocks of one.
"""

import time
from pathlib import Path

import numpy as np

from pipeline.config import load_config
from pipeline.days import altitude_grid, history_days
from pipeline.io.inputs import input_paths
from pipeline.optimization.blocks import BLOCK_DAYS, BlockJob, optimize_block
from pipeline.optimization.plan import make_plan
from pipeline.outputs import lead_source
from pipeline.report import Reporter
from pipeline.stats.error_stats import VelocityErrorStats
from pipeline.stats.probability import free_lift_grid, p_hat, p_hat_monte_carlo

ZONE = np.array([[39.6, 40.4, 10.6, 11.6]])
N_MC = 10_000
CONFIG = Path(__file__).resolve().parents[1] / "configs" / "default.toml"
SINGLE_DAYS = 4
"""Days timed one by one (the baseline of the per-day line)."""


def _inputs():
    alt = np.arange(250.0, 25_000.0 + 1, 250.0)
    f = free_lift_grid(0.06, 0.25, 201, 0.12)
    k = np.sqrt(f / 0.12)
    leads = np.array([66, 54, 42, 30, 18, 6])
    t_h = (alt / 5.0)[None, :] / k[:, None]  # (F, A)
    drift_deg = 1.4 * (alt / 20_000.0) ** 1.3  # eastward drift at the reference free lift
    lon = 9.7 + drift_deg[None, None, :] / k[None, :, None] + 0.01 * leads[:, None, None] / 66
    lat = 39.93 + 0.2 * np.sin(alt / 8000.0)[None, None, :] + 0.0 * lon
    std = (2.0 + 4.0 * alt / 25_000.0)[None, None, :] * (1 + leads / 66.0)[:, None, None]
    mean = 0.1 * std
    return alt, f, lat, lon, t_h, mean, std


def _per_day_in_blocks() -> None:
    """Seconds per launch day of the whole optimisation, in one block and day by day."""
    from pipeline.stages.synth import ensure_world

    cfg = load_config(CONFIG)
    ensure_world(cfg, Reporter(-1))
    leads = np.array(sorted(cfg.schedule.forecast_leads_h, reverse=True), dtype=np.int64)
    alt = altitude_grid(cfg.stats, cfg.site.altitude_m)
    std = (2.0 + 4.0 * alt / 25_000.0)[None, :] * (1 + leads / 66.0)[:, None]
    plan = make_plan(
        cfg,
        alt,
        leads,
        VelocityErrorStats(
            tuple(lead_source(x) for x in leads), alt, 0.1 * std, std, -0.1 * std, std
        ),
    )
    paths = {
        "analysis_paths": input_paths(cfg)[0],
        "forecast_paths": input_paths(cfg)[1],
    }
    days = history_days(cfg)[:BLOCK_DAYS]
    optimize_block([BlockJob(days[:1], plan)], **paths)  # warm-up: open the files
    t0 = time.perf_counter()
    (block,) = optimize_block([BlockJob(days, plan)], **paths)
    t_block = (time.perf_counter() - t0) / days.size
    t0 = time.perf_counter()
    for i in range(SINGLE_DAYS):
        optimize_block([BlockJob(days[i : i + 1], plan)], **paths)
    t_single = (time.perf_counter() - t0) / SINGLE_DAYS
    assert block.days.size == days.size, block.skipped
    print(
        f"bench optimize_per_day_default_world: {t_block * 1e3:.0f} ms/day in a block of "
        f"{days.size} days x {leads.size} leads x {plan.free_lift.size} free lifts "
        f"(x{t_single / t_block:.1f} vs day by day, {t_single * 1e3:.0f} ms/day)"
    )


def main():
    _per_day_in_blocks()
    alt, f, lat, lon, t_h, mean, std = _inputs()
    args = (lat, lon, t_h, mean, std, -mean, std, ZONE, alt, 19_000.0, 21_000.0)
    p_hat(*args)  # warm-up
    reps = 5
    t0 = time.perf_counter()
    for _ in range(reps):
        analytic = p_hat(*args)
    t_analytic = (time.perf_counter() - t0) / reps
    t0 = time.perf_counter()
    mc = p_hat_monte_carlo(*args, n_samples=N_MC, seed=0)
    t_mc = time.perf_counter() - t0
    n = lat.shape[0] * lat.shape[1]
    print(
        f"bench p_hat_analytic_6x{f.size}: {t_analytic * 1e3:.2f} ms "
        f"(x{t_mc / t_analytic:.0f} vs monte-carlo 1e4 members per free lift, "
        f"{t_mc:.1f} s)"
    )
    print(
        f"bench p_hat_analytic_per_trajectory: {t_analytic / n * 1e6:.2f} us "
        f"(x{t_mc / t_analytic:.0f} vs monte-carlo 1e4)"
    )
    # the Monte Carlo maximum over the band has a sampling error of about 0.5/sqrt(1e4)
    print(
        f"bench p_hat_max_abs_diff_analytic_vs_mc: {np.abs(analytic - mc).max():.4f} 1 "
        f"(x{np.abs(analytic - mc).max() / (0.5 / np.sqrt(N_MC)):.1f} vs 0.5/sqrt(n) MC error)"
    )
