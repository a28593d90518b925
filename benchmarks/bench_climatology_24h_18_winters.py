"""`python -m benchmarks climatology_24h_18_winters`: the planning climatology for 24 launch
hours over 18 winters x 90 days at the 8 free lifts of a coarse grid (about 311 000
ascents), timed in its own process with its peak memory; goal under 5 minutes and 1 GB, and
linear in days x hours: the ratio against 9 winters (half the days), measured in the same
run, should be about 2.

The history is synthetic and analyses only (the climatology reads no forecast): one world
per winter (seed + year), the default site on a coarse grid (site +- 2.5 deg at 1 deg, the
default levels), written once under data/bench-climatology-18w by :func:`write_history`.
"""

from __future__ import annotations

import dataclasses
import datetime as dt

import numpy as np

from benchmarks.common import ROOT, derived_config, report, timed_stage
from pipeline.atmosphere.synthetic.world import World
from pipeline.config import load_config
from pipeline.days import history_days
from pipeline.io.writers import write_era5_analysis
from pipeline.stages.synth import world_parameters

FOLDER = ROOT / "data" / "bench-climatology-18w"
FIRST_WINTER, WINTERS = 1988, 18
GOAL_S = 300.0
GRID = "\n[climatology]\nfree_lift_steps = 8\n"


def config(winters: int):
    return derived_config(
        FOLDER,
        f"climatology{winters}.toml",
        {
            "launch_hours_utc": str(list(range(24))),
            "history_start": dt.date(FIRST_WINTER + WINTERS - winters, 12, 1).isoformat(),
            "history_end": dt.date(FIRST_WINTER + WINTERS, 2, 28).isoformat(),
            "half_width_deg": "2.5",
            "grid_step_deg": "1.0",
            "synthetic": "false",
        },
        GRID,
    )


def write_history(cfg) -> None:
    """Analyses of every winter (one world each), one file per month; kept when present."""
    days = history_days(cfg)
    params = world_parameters(cfg)
    for year in range(FIRST_WINTER, FIRST_WINTER + WINTERS):
        winter = days[
            (days >= np.datetime64(f"{year}-12-01")) & (days < np.datetime64(f"{year + 1}-03-01"))
        ]
        world = World(
            dataclasses.replace(
                params,
                synthetic=dataclasses.replace(cfg.synthetic, seed=cfg.synthetic.seed + year),
                days=winter,
            )
        )
        times = world.spec.analysis_times
        months = times.astype("datetime64[M]")
        for m in np.unique(months):
            path = FOLDER / "data" / f"analysis_{str(m).replace('-', '')}.nc"
            if not path.exists():
                write_era5_analysis(world.analysis_dataset(times[months == m]), path, naming="old")


def main() -> None:
    full, half = config(WINTERS), config(WINTERS // 2)
    write_history(load_config(full))
    halves = [("climatology", *timed_stage("climatology", half))]
    report(
        "climatology_24h_18_winters",
        GOAL_S,
        [("climatology", *timed_stage("climatology", full))],
        halves,
    )


if __name__ == "__main__":
    main()
