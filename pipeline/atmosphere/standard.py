"""Standard atmospheres, vectorised: U.S. Standard Atmosphere 1976 (0-86 km geopotential).

Used for the reference rate of climb (Morani Sec. II: a standard atmosphere makes the
profile a(h) of Eq. 10 time invariant) and wherever a climatological atmosphere is needed.
"""

from __future__ import annotations

import numpy as np

from pipeline.constants import G0_M_S2, M_AIR_KG_MOL, R_DRY_AIR_J_KG_K, R_UNIVERSAL_J_MOL_K
from pipeline.elementwise import as_float, exp, maximum, where

R_EARTH_US76_M = 6_356_766.0
"""Earth radius used by US76 for geopotential altitude [m]."""

# Layer bases: geopotential altitude [m], lapse rate [K m-1] (US Standard Atmosphere 1976, Table 4)
_H_BASE_M = np.array([0.0, 11_000.0, 20_000.0, 32_000.0, 47_000.0, 51_000.0, 71_000.0])
_LAPSE_K_M = np.array([-0.0065, 0.0, 0.001, 0.0028, 0.0, -0.0028, -0.002])
_T0_K = 288.15
_P0_PA = 101_325.0


def _layer_bases() -> tuple[np.ndarray, np.ndarray]:
    t_base = [_T0_K]
    p_base = [_P0_PA]
    for i in range(1, len(_H_BASE_M)):
        dh = _H_BASE_M[i] - _H_BASE_M[i - 1]
        lapse, t0, p0 = _LAPSE_K_M[i - 1], t_base[-1], p_base[-1]
        t1 = t0 + lapse * dh
        if lapse == 0.0:
            p1 = p0 * np.exp(-G0_M_S2 * M_AIR_KG_MOL * dh / (R_UNIVERSAL_J_MOL_K * t0))
        else:
            p1 = p0 * (t1 / t0) ** (-G0_M_S2 * M_AIR_KG_MOL / (R_UNIVERSAL_J_MOL_K * lapse))
        t_base.append(t1)
        p_base.append(p1)
    return np.array(t_base), np.array(p_base)


_T_BASE_K, _P_BASE_PA = _layer_bases()


def geopotential_altitude_m(z_m):
    """Geopotential altitude H [m'] of geometric altitude z [m] (US76 Eq. 18)."""
    z = np.asarray(z_m, dtype=np.float64)
    return R_EARTH_US76_M * z / (R_EARTH_US76_M + z)


def geometric_altitude_m(h_m):
    """Geometric altitude z [m] of geopotential altitude H [m'] (inverse of US76 Eq. 18)."""
    h = np.asarray(h_m, dtype=np.float64)
    return R_EARTH_US76_M * h / (R_EARTH_US76_M - h)


def us76(z_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Temperature [K], pressure [Pa] and density [kg m-3] at geometric altitude z [m], 0-86 km."""
    h = np.clip(geopotential_altitude_m(z_m), 0.0, 84_852.0)
    i = np.clip(np.searchsorted(_H_BASE_M, h, side="right") - 1, 0, len(_H_BASE_M) - 1)
    lapse, t0, p0 = _LAPSE_K_M[i], _T_BASE_K[i], _P_BASE_PA[i]
    dh = h - _H_BASE_M[i]
    t = t0 + lapse * dh
    k = G0_M_S2 * M_AIR_KG_MOL / R_UNIVERSAL_J_MOL_K
    with np.errstate(divide="ignore", invalid="ignore"):
        p_grad = p0 * (t / t0) ** (-k / np.where(lapse == 0.0, 1.0, lapse))
    p_iso = p0 * np.exp(-k * dh / t0)
    p = np.where(lapse == 0.0, p_iso, p_grad)
    rho = p / (R_DRY_AIR_J_KG_K * t)
    return t, p, rho


def temperature_k(z_m):
    """US76 temperature [K] at geometric altitude z [m]."""
    return us76(z_m)[0]


def pressure_pa(z_m):
    """US76 pressure [Pa] at geometric altitude z [m]."""
    return us76(z_m)[1]


def density_kg_m3(z_m):
    """US76 density [kg m-3] at geometric altitude z [m]."""
    return us76(z_m)[2]


# ----------------------------------------------------------------------------- Das et al. (A5)

DAS_T_INV_K = 282.0
"""Inversion-layer temperature of Das Eq. (A5) [K]."""
DAS_T_SEA_K = 288.15
"""Sea-level temperature of Das Eq. (A5) [K]."""
DAS_T_STRAT_K = 214.4
"""Stratospheric temperature of Das Eq. (A5) [K]."""
DAS_Z_INV_M = 944.7
"""Top of the inversion layer of Das Eq. (A5) [m]."""
DAS_Z_TROP_M = 10_769.0
"""Tropopause altitude of Das Eq. (A5) [m]."""
DAS_P_TROP_PA = 23_502.0
"""Pressure scale of the stratospheric branch of Das Eq. (A5) [Pa]."""


def das_a5(z_m) -> tuple[np.ndarray, np.ndarray]:
    """Temperature [K] and pressure [Pa] of the piecewise atmosphere of Das et al. Eq. (A5).

    z_m : altitude [m] (array or scalar). The temperature has a 3.6 K step at the tropopause
    (as printed); the pressure is continuous to 0.01 %.
    """
    z = as_float(z_m)
    t_k = where(
        z < DAS_Z_INV_M,
        DAS_T_INV_K,
        where(z < DAS_Z_TROP_M, DAS_T_SEA_K - 0.00651 * z, DAS_T_STRAT_K),
    )
    troposphere = maximum(8.966 - 0.0002025 * z, 0.0) ** 5.256
    p_pa = where(z < DAS_Z_TROP_M, troposphere, DAS_P_TROP_PA * exp(1.69 - 0.000157 * z))
    return t_k, p_pa
