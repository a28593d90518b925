"""How large the forecasts' errors are: the 250 hPa vector-wind error std per lead."""

from __future__ import annotations

import numpy as np

from pipeline.atmosphere.synthetic.layout import WorldParameters

DEFAULT_ERROR_CURVE_H_M_S = (
    (0.0, 1.8),
    (6.0, 2.8),
    (18.0, 3.5),
    (30.0, 4.4),
    (42.0, 5.1),
    (54.0, 5.8),
    (66.0, 6.5),
    (90.0, 7.9),
    (240.0, 14.0),
)
"""(step h, 250 hPa vector-wind error std m s-1) used for leads without a configured value,
linear in between: about 3 m/s at +6 h, 4-5 at +30 h, 6-7 at +66 h, roughly the sizes of
ECMWF verification against its own analyses in the mid-2000s."""


T_ERROR_PER_WIND_ERROR_K_S_M = 0.2
"""Std of the forecasts' air-mass temperature error per m s-1 of 250 hPa wind error
(about 0.6 K at +6 h, 1.3 K at +66 h near 850-600 hPa). [K s m-1]"""


def error_std_m_s(steps_h, leads_h, values_m_s) -> np.ndarray:
    """250 hPa vector-wind error std [m s-1] at steps [h]: linear between (lead, value) points
    completed by DEFAULT_ERROR_CURVE_H_M_S outside the configured leads."""
    pts = dict(DEFAULT_ERROR_CURVE_H_M_S)
    if len(values_m_s):
        lo, hi = min(leads_h), max(leads_h)
        pts = {h: v for h, v in pts.items() if h < lo or h > hi}
        pts.update(zip((float(h) for h in leads_h), values_m_s, strict=True))
    h = np.array(sorted(pts))
    v = np.array([pts[k] for k in h])
    return np.interp(np.asarray(steps_h, dtype=np.float64), h, v)


def configured_errors_m_s(params: WorldParameters) -> dict[int, float]:
    """The 250 hPa vector-wind error std per configured lead [h -> m s-1]."""
    leads = params.forecast_leads_h
    values = error_std_m_s(leads, leads, params.synthetic.forecast_error_jet_m_s)
    return {int(h): float(v) for h, v in zip(leads, values, strict=True)}
