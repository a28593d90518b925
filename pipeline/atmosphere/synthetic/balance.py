"""Balance relations of the synthetic atmosphere on the f-plane of the site.

Winds are geostrophic, u = -(1/f0) dPhi/dy, v = (1/f0) dPhi/dx (the plane-wave basis of
``plane_waves`` carries them); temperature perturbations are hydrostatic,
T' = (1/R) dPhi'/dln(p0/p); heights are integrated level by level with the hypsometric
equation.
"""

from __future__ import annotations

import numpy as np

from pipeline.constants import G0_M_S2, R_DRY_AIR_J_KG_K

OMEGA_EARTH_RAD_S = 7.2921159e-5
"""Earth's rotation rate [rad s-1] (IERS)."""


def coriolis_s(lat_deg: float) -> float:
    """Coriolis parameter f = 2 Omega sin(lat). [s-1]"""
    return 2.0 * OMEGA_EARTH_RAD_S * np.sin(np.deg2rad(lat_deg))


def hypsometric_heights_m(z_bottom_m, t_k, p_pa) -> np.ndarray:
    """Geopotential heights [m] of levels p [Pa] (bottom to top, last axis) from the bottom
    height z_bottom [m] (shape of t without the last axis) and temperatures t [K]:
    z_k = z_{k-1} + (R / g0) (T_{k-1} + T_k) / 2 ln(p_{k-1} / p_k) (hypsometric equation)."""
    p = np.asarray(p_pa, dtype=np.float64)
    t_k = np.asarray(t_k)
    dz = (
        (R_DRY_AIR_J_KG_K / G0_M_S2) * 0.5 * (t_k[..., 1:] + t_k[..., :-1]) * np.log(p[:-1] / p[1:])
    )
    z0 = np.asarray(z_bottom_m)[..., None]
    return np.concatenate([z0, z0 + np.cumsum(dz, axis=-1)], axis=-1)
