"""What a synthetic world is made from (WorldParameters) and what it holds (WorldSpec)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pipeline.coverage import gridded_times_needed
from pipeline.timeaxis import to_seconds


@dataclass(frozen=True)
class WorldParameters:
    """What a world is made from (the stage builds it from the config: `synth`).

    synthetic: the generating parameters (the fields of the config's ``[synthetic]``);
    site_name, site_lat, site_lon [deg]; sounding_lead_h, forecast_leads_h [h]; days: the
    launch datetimes the world must serve (datetime64[ns], sorted).
    """

    synthetic: Any
    site_name: str
    site_lat: float
    site_lon: float
    sounding_lead_h: int
    forecast_leads_h: tuple[int, ...]
    days: np.ndarray


@dataclass(frozen=True)
class WorldSpec:
    """What the world holds: grid, levels, analysis times, forecast inits and steps."""

    lat: np.ndarray
    lon: np.ndarray
    level_pa: np.ndarray
    analysis_times: np.ndarray
    forecast_inits: np.ndarray
    forecast_steps_h: np.ndarray
    site_lat: float
    site_lon: float


def _grid_axis(center: float, half_width: float, step: float) -> np.ndarray:
    lo = np.floor((center - half_width) / step + 1e-9) * step
    hi = np.ceil((center + half_width) / step - 1e-9) * step
    n = int(round((hi - lo) / step)) + 1
    return np.round(lo + step * np.arange(n), 6)


def world_spec(params: WorldParameters) -> WorldSpec:
    """Grid, levels and the times actually needed by every launch day of ``params``."""
    sy = params.synthetic
    days = params.days
    analysis_times, forecast_inits, steps_s = gridded_times_needed(
        to_seconds(days),
        sy.ascent_window_h * 3600.0,
        params.sounding_lead_h,
        sy.analysis_step_h * 3600.0,
        params.forecast_leads_h,
        sy.forecast_inits_utc,
        sy.forecast_step_h * 3600.0,
    )
    forecast_steps = np.round(steps_s / 3600.0).astype(np.int64)
    return WorldSpec(
        lat=_grid_axis(params.site_lat, sy.half_width_deg, sy.grid_step_deg),
        lon=_grid_axis(params.site_lon, sy.half_width_deg, sy.grid_step_deg),
        level_pa=np.array(sy.levels_hpa, dtype=np.float64) * 100.0,
        analysis_times=analysis_times,
        forecast_inits=forecast_inits,
        forecast_steps_h=forecast_steps,
        site_lat=params.site_lat,
        site_lon=params.site_lon,
    )
