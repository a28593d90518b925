"""The synthetic world's statistics at one level, against the targets it is built to meet."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from pipeline.atmosphere.synthetic.forecast_error import configured_errors_m_s
from pipeline.atmosphere.synthetic.layout import WorldParameters
from pipeline.outputs import SYNTHETIC_WORLD, lead_source


def _nearest(values: np.ndarray, x: float) -> int:
    return int(np.argmin(np.abs(values - x)))


def _vector_std(du: np.ndarray, dv: np.ndarray) -> float:
    """sqrt(var(du) + var(dv)) over all samples. [m s-1]"""
    return float(np.sqrt(np.nanvar(du) + np.nanvar(dv)))


def world_statistics(
    analysis: xr.Dataset, forecast: xr.Dataset, params: WorldParameters, level_pa: float = 25_000.0
) -> dict:
    """The world's statistics at one level (default 250 hPa) against the figures of issue 3.

    analysis, forecast: canonical datasets (at least u and v at ``level_pa``). Returns the jet
    speed at the site at launch hour (mean, 5 and 95 %) [m s-1], the vector std of the 6-hour
    analysis change before launch [m s-1], per lead the vector std of forecast - analysis at
    launch [m s-1] with the configured value, the lag-1-day autocorrelation of the wind anomaly
    at launch hour (mean of u and v, pooled over grid points), and the error correlation of the
    two shortest leads valid at the same launch.
    """
    a = analysis[["u", "v"]].sel(level=level_pa)
    f = forecast[["u", "v"]].sel(level=level_pa)
    days = np.intersect1d(params.days, a["time"].values)
    at = a.sel(time=days).load()
    i, j = _nearest(a["lat"].values, params.site_lat), _nearest(a["lon"].values, params.site_lon)
    speed = np.hypot(at["u"].values[:, i, j], at["v"].values[:, i, j])
    out: dict[str, Any] = {
        "n_days": int(days.size),
        "jet_speed_mean_m_s": float(speed.mean()),
        "jet_speed_p5_m_s": float(np.percentile(speed, 5)),
        "jet_speed_p95_m_s": float(np.percentile(speed, 95)),
    }
    before = days - np.timedelta64(params.sounding_lead_h, "h")
    ok = np.isin(before, a["time"].values)
    ab = a.sel(time=before[ok]).load()
    out["change_6h_m_s"] = _vector_std(
        at["u"].values[ok] - ab["u"].values, at["v"].values[ok] - ab["v"].values
    )
    configured = configured_errors_m_s(params)
    errors, err_fields = {}, {}
    for lead in sorted(params.forecast_leads_h):
        inits = days - np.timedelta64(lead, "h")
        have = np.isin(inits, f["init"].values)
        step = np.timedelta64(lead, "h").astype("timedelta64[ns]")
        if not have.any() or step not in f["step"].values:
            continue
        fc = f.sel(init=inits[have], step=step).load()
        du = fc["u"].values - at["u"].values[have]
        dv = fc["v"].values - at["v"].values[have]
        errors[lead] = {"std_m_s": _vector_std(du, dv), "configured_m_s": configured[lead]}
        err_fields[lead] = (have, du, dv)
    out["error_by_lead"] = errors
    if len(err_fields) >= 2:
        l1, l2 = sorted(err_fields)[:2]
        h1, u1, v1 = err_fields[l1]
        h2, u2, v2 = err_fields[l2]
        both = h1 & h2
        e1 = np.concatenate([u1[both[h1]].ravel(), v1[both[h1]].ravel()])
        e2 = np.concatenate([u2[both[h2]].ravel(), v2[both[h2]].ravel()])
        out["error_correlation"] = {"leads_h": [l1, l2], "r": float(np.corrcoef(e1, e2)[0, 1])}
    consecutive = (days[1:] - days[:-1]) == np.timedelta64(1, "D")
    r = []
    for name in ("u", "v"):
        x = at[name].values
        x = x - x.mean(axis=0)
        x0, x1 = x[:-1][consecutive], x[1:][consecutive]
        scale = float(np.sqrt(np.sum(x0 * x0) * np.sum(x1 * x1)))
        # NaN without two consecutive days (or without variance): undefined, not 0/0
        r.append(float(np.sum(x0 * x1)) / scale if scale > 0 else float("nan"))
    out["lag1_day_autocorrelation"] = float(np.mean(r))
    return out


def format_statistics(stats: dict) -> str:
    """A short table of world_statistics against the targets of issue 3."""
    lines = [
        f"{SYNTHETIC_WORLD} statistics at 250 hPa ({stats['n_days']} launch days)",
        f"{'quantity':<44}{'world':>10}  target",
        f"{'jet speed at the site, mean [m/s]':<44}{stats['jet_speed_mean_m_s']:>10.1f}  30-50",
        f"{'jet speed 5-95 % [m/s]':<44}"
        f"{stats['jet_speed_p5_m_s']:>5.0f}-{stats['jet_speed_p95_m_s']:<4.0f}",
        f"{'6-h analysis change, vector std [m/s]':<44}{stats['change_6h_m_s']:>10.2f}"
        "  > fc-6 error",
    ]
    for lead, e in sorted(stats["error_by_lead"].items()):
        lines.append(
            f"{f'{lead_source(lead)} - analysis, vector std [m/s]':<44}{e['std_m_s']:>10.2f}"
            f"  {e['configured_m_s']:.2f} +-15 %"
        )
    if "error_correlation" in stats:
        c = stats["error_correlation"]
        lines.append(
            f"{'error correlation {} / {}'.format(*map(lead_source, c['leads_h'])):<44}"
            f"{c['r']:>10.2f}  (shared fraction)"
        )
    lines.append(
        f"{'lag-1-day autocorrelation of the anomaly':<44}"
        f"{stats['lag1_day_autocorrelation']:>10.2f}  0.3-0.8"
    )
    return "\n".join(lines)
