"""The synthetic atmosphere's mean state and vertical shapes, in x = ln(P_REF / p).

A mid-latitude winter reference temperature (Morani Sec. II uses a standard mid-latitude
winter atmosphere), the seasonal background jet U0(x, day of year) peaking at 250 hPa, and
the vertical shape of the horizontally uniform air-mass anomaly (troposphere, reversed above
the tropopause), with the mean and spread of the 1000 hPa height.
"""

from __future__ import annotations

import numpy as np

from pipeline.constants import G0_M_S2, R_DRY_AIR_J_KG_K

P_REF_PA = 100_000.0
"""Reference pressure of the vertical coordinate x = ln(P_REF / p). [Pa]"""

X_JET = float(np.log(1000.0 / 250.0))
"""x of the 250 hPa jet level."""

# Reference mid-latitude winter profile (Sardinia in January, close to the AFGL mid-latitude
# winter model above 2 km): T at mean sea level, lapse rate to the tropopause, isothermal
# lower stratosphere, warming above 20 km like the U.S. Standard Atmosphere 1976.
T_SEA_LEVEL_K = 283.0
LAPSE_K_M = 0.0062
T_TROPOPAUSE_K = 217.0
Z_STRAT_WARMING_M = 20_000.0
STRAT_LAPSE_K_M = -0.001
P_SEA_LEVEL_PA = 101_700.0
Z1000_MEAN_M = 140.0
"""Mean 1000 hPa height of the winter western Mediterranean (about 1017 hPa at sea level). [m]"""
Z1000_ANOMALY_STD_M = 40.0
"""Std of the horizontally uniform 1000 hPa height anomaly. [m]"""

# Background jet: U0(x) = floor(x) + (U_jet - floor(x_jet)) exp(-((x - x_jet)/w)^2).
JET_WIDTH_X = 0.9
U_FLOOR_SURFACE_M_S = 3.0
U_FLOOR_STRATOSPHERE_M_S = 10.0
X_FLOOR_TOP = 2.5

AIRMASS_PROFILE = ((0.4, 0.8, 1.0), (2.0, 0.6, -0.4))
"""Air-mass temperature anomaly profile: sum of amp exp(-((x - x0)/w)^2) for (x0, w, amp)."""
AIRMASS_DECORRELATION_H = 48.0
"""Decorrelation time of the air-mass anomalies (temperature, 1000 hPa height). [h]"""


def reference_temperature_k(p_pa) -> np.ndarray:
    """Mid-latitude winter reference temperature at pressure p [Pa] -> [K].

    Integrates the hydrostatic equation of the piecewise profile on a 10 m grid, then
    interpolates T in ln p.
    """
    z = np.arange(0.0, 40_000.0, 10.0)
    t = np.maximum(T_SEA_LEVEL_K - LAPSE_K_M * z, T_TROPOPAUSE_K)
    t = np.where(
        z > Z_STRAT_WARMING_M, T_TROPOPAUSE_K - STRAT_LAPSE_K_M * (z - Z_STRAT_WARMING_M), t
    )
    t_mid = 0.5 * (t[1:] + t[:-1])
    ln_p = np.log(P_SEA_LEVEL_PA) - np.concatenate(
        [[0.0], np.cumsum(G0_M_S2 * np.diff(z) / (R_DRY_AIR_J_KG_K * t_mid))]
    )
    return np.interp(-np.log(np.asarray(p_pa, dtype=np.float64)), -ln_p, t)


def airmass_profile(x) -> np.ndarray:
    """Vertical shape of the air-mass temperature anomaly (1 near 850-600 hPa)."""
    x = np.asarray(x, dtype=np.float64)
    return sum(amp * np.exp(-(((x - x0) / w) ** 2)) for x0, w, amp in AIRMASS_PROFILE)


def background_jet_m_s(x, day_of_year, sy) -> tuple[np.ndarray, np.ndarray]:
    """Background zonal wind U0 [m s-1] and dU0/dx at x (levels) and day of year: (days, levels)."""
    x = np.asarray(x, dtype=np.float64)[None, :]
    doy = np.asarray(day_of_year, dtype=np.float64)[:, None]
    u_jet = sy.jet_speed_mean_m_s + sy.jet_seasonal_amplitude_m_s * np.cos(
        2 * np.pi * (doy - sy.jet_peak_day_of_year) / 365.25
    )
    slope = (U_FLOOR_STRATOSPHERE_M_S - U_FLOOR_SURFACE_M_S) / X_FLOOR_TOP
    floor = U_FLOOR_SURFACE_M_S + slope * np.clip(x, 0.0, X_FLOOR_TOP)
    dfloor = np.where((x > 0) & (x < X_FLOOR_TOP), slope, 0.0)
    floor_jet = U_FLOOR_SURFACE_M_S + slope * min(X_JET, X_FLOOR_TOP)
    g = np.exp(-(((x - X_JET) / JET_WIDTH_X) ** 2))
    u = floor + (u_jet - floor_jet) * g
    du = dfloor + (u_jet - floor_jet) * g * (-2.0 * (x - X_JET) / JET_WIDTH_X**2)
    return u, du
