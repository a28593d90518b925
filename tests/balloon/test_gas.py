"""Eqs. 13, 20-24: free lift <-> gas mass and the gas-mass margins."""

from types import SimpleNamespace

import numpy as np
import pytest

from pipeline.balloon.gas import (
    free_lift_from_gas_mass,
    gas_mass_kg,
    gas_mass_margins,
    molar_mass_ratio,
)

BALLOON = SimpleNamespace(payload_mass_kg=3000.0, ballast_mass_kg=300.0, gas="helium")


def test_sigma_helium():
    assert molar_mass_ratio("helium") == pytest.approx(28.9644 / 4.0026)


def test_gas_mass_eq20_by_hand():
    sigma = 28.9644 / 4.0026
    # f = 1 + F_L = (sigma - 1) M_gas / (M_gr + M_bal)
    assert gas_mass_kg(0.15, BALLOON) == pytest.approx(1.15 * 3300.0 / (sigma - 1.0))
    assert gas_mass_kg(0.15, BALLOON) == pytest.approx(608.52, abs=0.01)


def test_round_trip():
    f = np.linspace(0.02, 0.4, 39)
    np.testing.assert_allclose(
        free_lift_from_gas_mass(gas_mass_kg(f, BALLOON), BALLOON), f, rtol=0, atol=1e-13
    )
    m = np.array([500.0, 610.0, 700.0])
    np.testing.assert_allclose(gas_mass_kg(free_lift_from_gas_mass(m, BALLOON), BALLOON), m)


def test_margins_of_the_balloon_p_hat_was_computed_for():
    """Issue 14 item 3: dm_lower_kg is the margin of the model (M_gr + M_bal), so the gas
    M_gas_opt + dm_lower gives back f_bar_min; Eq. 24 as printed (M_gr alone) is kept as the
    third value, several times more generous."""
    sigma = 28.9644 / 4.0026
    m_opt = 1.15 * 3300.0 / (sigma - 1.0)
    up, low, low_eq24 = gas_mass_margins(0.10, 0.20, m_opt, BALLOON)
    assert up == pytest.approx(1.20 * 3300.0 / (sigma - 1.0) - m_opt)  # (M_gr + M_bal)
    assert low == pytest.approx(1.10 * 3300.0 / (sigma - 1.0) - m_opt)  # the same balloon
    assert low_eq24 == pytest.approx(1.10 * 3000.0 / (sigma - 1.0) - m_opt)  # M_gr alone
    assert up == pytest.approx(26.46, abs=0.01) and low == pytest.approx(-26.46, abs=0.01)
    assert low_eq24 == pytest.approx(-79.37, abs=0.01)
    assert free_lift_from_gas_mass(m_opt + low, BALLOON) == pytest.approx(0.10, abs=1e-12)
    assert free_lift_from_gas_mass(m_opt + up, BALLOON) == pytest.approx(0.20, abs=1e-12)
    assert up >= 0 >= low > low_eq24


def test_margins_nan_when_no_free_lift_reaches_p0():
    up, low, low_eq24 = gas_mass_margins(np.nan, np.nan, 600.0, BALLOON)
    assert np.isnan(up) and np.isnan(low) and np.isnan(low_eq24)
