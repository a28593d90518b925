"""Thermal model (Das appendix A1-A8) and the Eq. (A5) atmosphere."""

import numpy as np
import pytest

from pipeline.atmosphere.standard import das_a5
from pipeline.balloon.thermal import (
    DAS_AIR,
    HELIUM,
    HYDROGEN,
    LIFTING_GASES,
    NU_G_THRESHOLD,
    Film,
    HeatFluxes,
    convective_coefficients,
    effective_optics,
    heat_fluxes,
    temperature_rates_k_s,
)
from pipeline.constants import GAS_MOLAR_MASS_KG_MOL


def test_a5_at_13_km_and_sea_level():
    t, p = das_a5([0.0, 13_000.0])
    assert t[1] == 214.4
    assert p[1] == pytest.approx(16_545.0, abs=0.5)  # docs/HOTAIR_PAPER_NOTES.md: p_a = 16 545 Pa
    assert p[0] == pytest.approx(101_500.0, rel=2e-3)
    assert t[0] == 282.0  # inversion layer


def test_a5_pressure_continuous_at_tropopause():
    _, p = das_a5([10_768.999, 10_769.0])
    assert p[0] == pytest.approx(p[1], rel=3e-4)


def test_effective_optics_energy_closure():
    """Film optics of Eq. (28) close to 1; eps_weff of Eq. (7) with a transparent gas."""
    f = Film()
    assert f.ir_emissivity + f.ir_reflectivity + f.ir_transmissivity == pytest.approx(1.0)
    o = effective_optics(f, 0.0, 0.0)
    expected = f.ir_emissivity * (1 + f.ir_transmissivity / (1 - f.ir_reflectivity))
    assert o["eps_weff"] == pytest.approx(expected)
    assert o["eps_int"] == 0.0 and o["alpha_geff"] == 0.0


def test_gas_emissivity_as_printed():
    assert DAS_AIR.ir_emissivity(300.0) == pytest.approx(3.58e-4, rel=0.01)


def test_nusselt_gas_continuous_at_threshold():
    """Carlson & Horn's 0.325 (Gr Pr)^(1/3) meets 2.5 (2 + 0.6 (Gr Pr)^(1/4)) at 1.34681e8."""
    turbulent = 0.325 * NU_G_THRESHOLD ** (1 / 3)
    laminar = 2.5 * (2.0 + 0.6 * NU_G_THRESHOLD**0.25)
    assert turbulent == pytest.approx(laminar, rel=1e-4)


def test_forced_convection_only_while_rising():
    args = (250.0, 300.0, 214.4, 16_545.0, 0.2688)
    ch_up, _ = convective_coefficients(*args, 4.0, 9.07, gas=DAS_AIR)
    ch_down, _ = convective_coefficients(*args, -4.0, 9.07, gas=DAS_AIR)
    ch_zero, _ = convective_coefficients(*args, 0.0, 9.07, gas=DAS_AIR)
    assert ch_down == ch_zero and ch_up > ch_zero


def test_heat_fluxes_vectorised_and_signs():
    tf = np.array([[250.0, 214.4], [260.0, 240.0]])
    q = heat_fluxes(tf, 300.0, 214.4, 16_545.0, 0.2688, 0.0, 9.07, gas=DAS_AIR)
    assert q.film_w.shape == (2, 2)
    assert np.all(q.gas_w < 0)  # hot gas loses heat to the cooler film
    # film at ambient temperature gains from the gas; hotter film gains less
    assert q.film_w[0, 1] > q.film_w[0, 0] > 0


def test_helium_transport_matches_petersen_1970():
    """Sutherland forms within 0.5 % of Petersen's mu = 3.674e-7 T^0.7, K = 2.682e-3 T^0.71."""
    t = np.linspace(180.0, 300.0, 25)
    np.testing.assert_allclose(HELIUM.viscosity_pa_s(t), 3.674e-7 * t**0.7, rtol=5e-3)
    np.testing.assert_allclose(HELIUM.conductivity_w_m_k(t), 2.682e-3 * t**0.71, rtol=5e-3)
    assert HELIUM.cp_j_kg_k == pytest.approx(20.786 / 4.0026e-3, rel=1e-4)  # 5/2 R per mol
    prandtl = HELIUM.cp_j_kg_k * HELIUM.viscosity_pa_s(t) / HELIUM.conductivity_w_m_k(t)
    np.testing.assert_allclose(prandtl, HELIUM.prandtl, rtol=1e-12)
    assert HELIUM.molar_mass_kg_mol == GAS_MOLAR_MASS_KG_MOL["helium"]
    assert set(LIFTING_GASES) == {"helium", "hydrogen"}


def test_hydrogen_viscosity_sutherland():
    """mu_0 = 8.76e-6 Pa s at 293.85 K; 8.96e-6 at 300 K (Incropera Table A.4) within 1 %."""
    assert HYDROGEN.viscosity_pa_s(293.85) == pytest.approx(8.76e-6, rel=1e-12)
    assert HYDROGEN.viscosity_pa_s(300.0) == pytest.approx(8.96e-6, rel=0.01)
    assert HYDROGEN.molar_mass_kg_mol == GAS_MOLAR_MASS_KG_MOL["hydrogen"]


def test_transparent_gas_exchanges_heat_only_by_convection():
    """Zero IR emissivity and solar absorptivity: q_g = CH_gf (T_f - T_g) S, nothing else."""
    args = (240.0, 230.0, 245.0, 54_000.0, 0.77, 4.0, 12.0)
    q = heat_fluxes(*args, gas=HELIUM)
    _ch_fa, ch_gf = convective_coefficients(*args, gas=HELIUM)
    area = 4.0 * np.pi * 12.0**2
    assert q.gas_w == pytest.approx(ch_gf * (240.0 - 230.0) * area, rel=1e-12)


def test_helium_adiabatic_lapse_rate():
    """No heat exchange: dT_g/dz = -g M_a T_g / (c_p,mol T_a), 13.7 K/km for helium (T_g = T_a)."""
    fluxes = HeatFluxes(film_w=np.array(0.0), gas_w=np.array(0.0))
    v = 5.0
    _dtf, dtg = temperature_rates_k_s(fluxes, 0.0, 1.0, 600.0, 250.0, 250.0, v, gas=HELIUM)
    g_m_air = 9.81 * 0.02896  # the module's Das constants
    assert dtg / v == pytest.approx(-g_m_air / 20.786, rel=1e-3)
