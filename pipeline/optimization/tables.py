"""The tables of an optimisation: decisions.csv rows and optimize.nc (DESIGN 4.4)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from pipeline.balloon.gas import DM_LOWER_NOTE, gas_mass_kg, gas_mass_margins
from pipeline.decision import launch_decision
from pipeline.optimization.blocks import BlockResult
from pipeline.optimization.flights import DayPlan
from pipeline.outputs import (
    DECISION_COLUMNS,
    DECISION_EXTRA_COLUMNS,
    ERROR_STATS_NAME,
    THRESHOLDS_NAME,
    product_attrs,
)
from pipeline.timeaxis import iso_utc, to_seconds

PER_LEAD = ("f_opt", "p_opt", "f_bar_min", "f_bar_max", "altitude_best", "actual_success")
PER_ALTITUDE = ("p_good", "lat_pred", "lon_pred", "t_h", "lat_actual", "lon_actual")


def decision_rows(cfg, result: BlockResult, thresholds: np.ndarray, leads_h: np.ndarray):
    """decisions.csv rows (DESIGN 4.4 columns first, then DECISION_EXTRA_COLUMNS)."""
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
    data: dict[str, tuple[tuple[str, ...], np.ndarray, dict[str, str]]] = {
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
        product_attrs(
            cfg,
            title="free-lift optimisation (Morani et al. 2009 Sec. III)",
            history="balloon-pipeline optimize",
            source=f"analyses {cfg.data.analysis}, forecasts {cfg.data.forecast}; "
            f"{ERROR_STATS_NAME}, {THRESHOLDS_NAME}",
            synthetic=int(synthetic),
            p0=plan.p0,
            h1_m=plan.h1_m,
            h2_m=plan.h2_m,
            reference_free_lift=plan.reference_free_lift,
            dm_lower_note=DM_LOWER_NOTE,
        )
    )
    return ds
