"""Free lift <-> lifting-gas mass and the gas-mass margins (Morani 2009, Eqs. 13, 20-24).

Configs and outputs use the fractional free lift F_L; the paper's f = 1 + F_L = mu (sigma - 1)
(Eq. 13) appears only inside these formulas. ``balloon`` is any object with
``payload_mass_kg`` (M_gr), ``ballast_mass_kg`` (M_bal) and ``gas`` (a name in
:data:`pipeline.constants.GAS_MOLAR_MASS_KG_MOL`), e.g. ``cfg.balloon``.
"""

from __future__ import annotations

import numpy as np

from pipeline.constants import GAS_MOLAR_MASS_KG_MOL, M_AIR_KG_MOL

DM_LOWER_NOTE = (
    "dm_lower_kg and dm_upper_kg are the gas-mass margins of the balloon P_hat was computed "
    "for (M_gr + M_bal, Eq. 20 at f_bar_min and f_bar_max); dm_lower_eq24_kg is Eq. 24 as "
    "printed, f_bar_min = (sigma - 1)(M_gas_opt + dM_lower)/M_gr, divided by M_gr alone "
    "(it assumes the ballast can be dropped to make up for too little gas, a balloon P_hat "
    "was not computed for)"
)
"""The caveat that goes with every output of :func:`gas_mass_margins`."""


def molar_mass_ratio(gas: str) -> float:
    """sigma = M_air / M_gas, the ratio of molecular weights of air and gas (Eq. 8). [-]"""
    return M_AIR_KG_MOL / GAS_MOLAR_MASS_KG_MOL[gas]


def gas_mass_kg(free_lift, balloon) -> np.ndarray:
    """Gas mass for a fractional free lift, Eqs. 20-22: M_gas = (1 + F_L)(M_gr + M_bal)/(sigma - 1).

    free_lift: fractional free lift F_L [-]. Returns [kg].
    """
    sigma = molar_mass_ratio(balloon.gas)
    total_kg = balloon.payload_mass_kg + balloon.ballast_mass_kg
    return (1.0 + np.asarray(free_lift, dtype=float)) * total_kg / (sigma - 1.0)


def free_lift_from_gas_mass(gas_mass, balloon) -> np.ndarray:
    """Fractional free lift of a gas mass, Eq. 20 inverted.

    F_L = (sigma - 1) M_gas/(M_gr + M_bal) - 1.

    gas_mass: [kg]. Returns F_L [-].
    """
    sigma = molar_mass_ratio(balloon.gas)
    total_kg = balloon.payload_mass_kg + balloon.ballast_mass_kg
    return (sigma - 1.0) * np.asarray(gas_mass, dtype=float) / total_kg - 1.0


def gas_mass_margins(f_bar_min, f_bar_max, m_gas_opt_kg, balloon) -> tuple[np.ndarray, ...]:
    """Gas-mass errors keeping P_hat >= p0 (Eqs. 20, 24): (dM_upper >= 0, dM_lower <= 0,
    dM_lower of Eq. 24 as printed).

    dM_upper = (1 + F_bar_max)(M_gr + M_bal)/(sigma - 1) - M_gas_opt;
    dM_lower = (1 + F_bar_min)(M_gr + M_bal)/(sigma - 1) - M_gas_opt: the margins of the
    balloon P_hat was computed for (Eq. 20 at the free lifts where P_hat = p0);
    dM_lower_eq24 = (1 + F_bar_min) M_gr/(sigma - 1) - M_gas_opt (Eq. 24 as printed, M_gr
    alone: about 3-4 times more generous; see :data:`DM_LOWER_NOTE`).

    f_bar_min, f_bar_max: fractional free lifts where P_hat = p0 [-] (NaN: none);
    m_gas_opt_kg: optimal gas mass [kg]. Returns (dm_upper_kg, dm_lower_kg,
    dm_lower_eq24_kg), NaN where the free lift is NaN.
    """
    sigma = molar_mass_ratio(balloon.gas)
    m_opt = np.asarray(m_gas_opt_kg, dtype=float)
    dm_upper = gas_mass_kg(f_bar_max, balloon) - m_opt
    dm_lower = gas_mass_kg(f_bar_min, balloon) - m_opt
    dm_lower_eq24 = (1.0 + np.asarray(f_bar_min, dtype=float)) * balloon.payload_mass_kg / (
        sigma - 1.0
    ) - m_opt
    return dm_upper, dm_lower, dm_lower_eq24
