"""Carlson & Horn balloon thermal model as printed in Das et al. (2003), appendix A1-A8.

Film and gas heat balances (Das Eqs. 2, 3, 5-7), convective coefficients from Grashof,
Reynolds and Nusselt numbers (A1-A4, A6-A7) and the gas emissivity (A8), with the lifting
gas as a parameter: hot air (Das) or, for the stratospheric ascent model, helium in a
zero-pressure balloon. Every function is vectorised (numpy arrays of any common shape).

Readings of the print (docs/HOTAIR_PAPER_NOTES.md): Nu_g uses Carlson & Horn's
0.325 (Gr Pr)^(1/3) above Gr Pr = 1.34681e8 (continuous there); (Nu_a)_2 uses Gr_a;
forced convection acts only while rising (Re = 0 when descending); Gr uses |Delta T|.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.constants import M_HELIUM_KG_MOL, M_HYDROGEN_KG_MOL, R_UNIVERSAL_J_MOL_K
from pipeline.elementwise import as_float, cbrt, maximum, where

NU_G_THRESHOLD = 1.34681e8
"""Gr Pr above which the gas-side Nusselt number is turbulent, Eq. (A6) (read as 1e8)."""
VOLUME_CRITICAL_M3 = 538_000.0
"""Balloon volume above which (Nu_a)_1 doubles, Eq. (A7) [m3]."""


@dataclass(frozen=True)
class Gas:
    """A gas for the thermal model: molar mass, heat capacity and Sutherland-form transport.

    Conductivity K = conductivity_coef T^1.5 / (T + sutherland_k) [W m-1 K-1] (A2),
    viscosity mu = viscosity_coef T^1.5 / (T + sutherland_k) [Pa s] (A4), infrared
    emissivity eps = ir_emissivity_coef (ir_emissivity_scale_1_k T)^ir_emissivity_exponent
    (A8; zero coefficient for a transparent gas).
    """

    name: str
    molar_mass_kg_mol: float
    cp_j_kg_k: float
    prandtl: float
    conductivity_coef: float
    viscosity_coef: float
    sutherland_k: float
    solar_absorptivity: float
    ir_emissivity_coef: float
    ir_emissivity_scale_1_k: float
    ir_emissivity_exponent: float

    def conductivity_w_m_k(self, t_k):
        """Thermal conductivity [W m-1 K-1] at temperature t_k [K] (Eq. A2)."""
        t = as_float(t_k)
        return self.conductivity_coef * t**1.5 / (t + self.sutherland_k)

    def viscosity_pa_s(self, t_k):
        """Dynamic viscosity [Pa s] at temperature t_k [K] (Eq. A4)."""
        t = as_float(t_k)
        return self.viscosity_coef * t**1.5 / (t + self.sutherland_k)

    def ir_emissivity(self, t_k):
        """Infrared emissivity of the gas [-] at temperature t_k [K] (Eq. A8)."""
        t = as_float(t_k)
        return self.ir_emissivity_coef * (self.ir_emissivity_scale_1_k * t) ** (
            self.ir_emissivity_exponent
        )


DAS_AIR = Gas(
    name="air",
    molar_mass_kg_mol=0.02896,
    cp_j_kg_k=1004.5,
    prandtl=0.72,
    conductivity_coef=1.99e-3,
    viscosity_coef=1.49e-6,
    sutherland_k=112.0,
    solar_absorptivity=0.003,
    ir_emissivity_coef=0.169,
    ir_emissivity_scale_1_k=1.746e-6,
    ir_emissivity_exponent=0.8152,
)
"""Air as in the Das et al. nomenclature and Eqs. (A2, A4, A8): M_a 28.96 kg/kmol,
c_pg 1004.5 J/kg K, Pr 0.72, alpha_g 0.003."""


def transparent_gas(name, molar_mass_kg_mol, cp_j_kg_k, prandtl, viscosity_coef, sutherland_k):
    """A lifting gas with no solar absorption and no infrared emissivity (He, H2), Sutherland
    viscosity mu = coef T^1.5 / (T + S) and conductivity K = c_p mu / Pr (Eqs. A2, A4)."""
    return Gas(
        name=name,
        molar_mass_kg_mol=molar_mass_kg_mol,
        cp_j_kg_k=cp_j_kg_k,
        prandtl=prandtl,
        conductivity_coef=viscosity_coef * cp_j_kg_k / prandtl,
        viscosity_coef=viscosity_coef,
        sutherland_k=sutherland_k,
        solar_absorptivity=0.0,
        ir_emissivity_coef=0.0,
        ir_emissivity_scale_1_k=1.0,
        ir_emissivity_exponent=1.0,
    )


HELIUM_CP_J_KG_K = 2.5 * R_UNIVERSAL_J_MOL_K / M_HELIUM_KG_MOL
"""c_p of helium, a monatomic ideal gas: (5/2) R / M = 5193 J/kg K (NIST-JANAF: 20.786 J/mol K)."""
HELIUM_PRANDTL = 0.673
"""Pr of helium at 245 K from Petersen's correlations (below): c_p mu / K = 0.672-0.675 over
180-300 K (kinetic theory of a monatomic gas: about 2/3)."""
HELIUM_VISCOSITY_COEF = 1.3781e-6
HELIUM_SUTHERLAND_K = 60.0

HELIUM = transparent_gas(
    "helium",
    M_HELIUM_KG_MOL,
    HELIUM_CP_J_KG_K,
    HELIUM_PRANDTL,
    HELIUM_VISCOSITY_COEF,
    HELIUM_SUTHERLAND_K,
)
"""Helium in the forms of (A2, A4): the Sutherland form matched to Petersen (1970, Riso report
224, "The properties of helium", the correlations mu = 3.674e-7 T^0.7 Pa s and, at low
pressure, K = 2.682e-3 T^0.71 W/m K) at 200 and 290 K, within 0.5 % of both over 180-300 K;
K = c_p mu / Pr. Monatomic and transparent: no solar absorption, no infrared emissivity."""

HYDROGEN_CP_J_KG_K = 14_060.0
"""c_p of normal hydrogen at 250 K (Incropera & DeWitt, Fundamentals of Heat and Mass
Transfer, Table A.4; NIST-JANAF 28.3 J/mol K) [J kg-1 K-1]."""
HYDROGEN_PRANDTL = 0.71
"""Pr of hydrogen at 200-300 K (Incropera & DeWitt, Table A.4)."""
HYDROGEN_SUTHERLAND_K = 72.0
HYDROGEN_VISCOSITY_COEF = 8.76e-6 * (293.85 + HYDROGEN_SUTHERLAND_K) / 293.85**1.5

HYDROGEN = transparent_gas(
    "hydrogen",
    M_HYDROGEN_KG_MOL,
    HYDROGEN_CP_J_KG_K,
    HYDROGEN_PRANDTL,
    HYDROGEN_VISCOSITY_COEF,
    HYDROGEN_SUTHERLAND_K,
)
"""Hydrogen: Sutherland's law with mu_0 = 8.76e-6 Pa s at 293.85 K and C = 72 K (Crane Co.,
Flow of Fluids, Technical Paper 410, 1988), K = c_p mu / Pr. Homonuclear diatomic: no infrared
bands; no solar absorption."""

LIFTING_GASES = {"helium": HELIUM, "hydrogen": HYDROGEN}
"""Thermal-model gases by the names of ``[balloon] gas``."""


@dataclass(frozen=True)
class Film:
    """Optical and thermal properties of the balloon film (Das Eq. 28: polyethylene)."""

    specific_heat_j_kg_k: float = 2302.7
    ir_reflectivity: float = 0.127
    solar_reflectivity: float = 0.114
    solar_absorptivity: float = 0.001
    ir_emissivity: float = 0.031
    ir_transmissivity: float = 0.842
    solar_transmissivity: float = 0.885


@dataclass(frozen=True)
class Radiation:
    """Radiative environment and the physical constants of the Das et al. nomenclature."""

    solar_constant_w_m2: float = 1395.0
    albedo: float = 0.18
    blackball_temperature_k: float = 214.4
    stefan_boltzmann_w_m2_k4: float = 5.669e-8
    gravity_m_s2: float = 9.81
    gas_constant_j_mol_k: float = 8.3143
    """The paper's R = 8314.3 J/(kmol K), here per mol."""


@dataclass(frozen=True)
class HeatFluxes:
    """Net heat fluxes [W] into the film (Eq. 5) and into the gas (Eq. 6, without burner)."""

    film_w: np.ndarray
    gas_w: np.ndarray


def effective_optics(film: Film, gas_emissivity, gas_solar_absorptivity: float) -> dict:
    """Effective absorptivities and emissivities of film and gas, Das Eq. (7) [-]."""
    a_g = gas_solar_absorptivity
    eps_g = as_float(gas_emissivity)
    solar_den = 1.0 - film.solar_reflectivity * (1.0 - a_g)
    ir_den = 1.0 - film.ir_reflectivity * (1.0 - eps_g)
    return {
        "alpha_weff": film.solar_absorptivity
        * (1.0 + film.solar_transmissivity * (1.0 - a_g) / solar_den),
        "alpha_geff": a_g * film.solar_transmissivity / solar_den,
        "eps_int": eps_g * film.ir_emissivity / ir_den,
        "eps_geff": eps_g * film.ir_transmissivity / ir_den,
        "eps_weff": film.ir_emissivity * (1.0 + film.ir_transmissivity * (1.0 - eps_g) / ir_den),
    }


def convective_coefficients(
    film_temperature_k,
    gas_temperature_k,
    ambient_temperature_k,
    ambient_pressure_pa,
    ambient_density_kg_m3,
    vertical_speed_m_s,
    radius_m,
    *,
    gas: Gas,
    air: Gas = DAS_AIR,
    rad: Radiation = Radiation(),
) -> tuple[np.ndarray, np.ndarray]:
    """Convective coefficients CH_fa (film-ambient) and CH_gf (gas-film) [W m-2 K-1], Eqs. A1-A7.

    Temperatures [K], pressure [Pa] (the gas is at ambient pressure), density [kg m-3],
    vertical speed [m s-1] (forced convection only while rising), radius of the
    volume-equivalent sphere [m].
    """
    t_f = as_float(film_temperature_k)
    t_g = as_float(gas_temperature_k)
    t_a = as_float(ambient_temperature_k)
    r = as_float(radius_m)
    g = rad.gravity_m_s2
    rho_a = as_float(ambient_density_kg_m3)
    rho_g = ambient_pressure_pa * gas.molar_mass_kg_mol / (rad.gas_constant_j_mol_k * t_g)
    mu_a = air.viscosity_pa_s(t_a)
    mu_g = gas.viscosity_pa_s(t_g)
    gr_a = g * rho_a**2 * abs(t_f - t_a) * r**3 / (t_a * mu_a**2)
    gr_g = g * rho_g**2 * abs(t_g - t_f) * r**3 / (t_g * mu_g**2)
    re = maximum(2.0 * as_float(vertical_speed_m_s) * r * rho_a / mu_a, 0.0)
    volume_m3 = 4.0 / 3.0 * np.pi * r**3
    nu_a1 = where(volume_m3 < VOLUME_CRITICAL_M3, 0.37, 0.74) * re**0.6
    nu_a2 = 2.0 + 0.6 * (gr_a * air.prandtl) ** 0.25
    nu_a = maximum(nu_a1, nu_a2)
    grpr_g = gr_g * gas.prandtl
    nu_g = where(
        grpr_g > NU_G_THRESHOLD,
        0.325 * cbrt(grpr_g),
        2.5 * (2.0 + 0.6 * grpr_g**0.25),
    )
    ch_fa = nu_a * air.conductivity_w_m_k(t_a) / (2.0 * r)
    ch_gf = nu_g * gas.conductivity_w_m_k(t_g) / (2.0 * r)
    return ch_fa, ch_gf


def heat_fluxes(
    film_temperature_k,
    gas_temperature_k,
    ambient_temperature_k,
    ambient_pressure_pa,
    ambient_density_kg_m3,
    vertical_speed_m_s,
    radius_m,
    *,
    gas: Gas,
    film: Film = Film(),
    air: Gas = DAS_AIR,
    rad: Radiation = Radiation(),
) -> HeatFluxes:
    """Net heat fluxes into film and gas [W], Das Eqs. (5)-(7) with (A1)-(A8); S = 4 pi R^2.

    Arguments as in :func:`convective_coefficients`; the burner input is not included.
    """
    t_f = as_float(film_temperature_k)
    t_g = as_float(gas_temperature_k)
    t_a = as_float(ambient_temperature_k)
    r = as_float(radius_m)
    ch_fa, ch_gf = convective_coefficients(
        t_f,
        t_g,
        t_a,
        ambient_pressure_pa,
        ambient_density_kg_m3,
        vertical_speed_m_s,
        r,
        gas=gas,
        air=air,
        rad=rad,
    )
    o = effective_optics(film, gas.ir_emissivity(t_g), gas.solar_absorptivity)
    sigma = rad.stefan_boltzmann_w_m2_k4
    g_sun = rad.solar_constant_w_m2
    t_bb4 = rad.blackball_temperature_k**4
    exchange = o["eps_int"] * sigma * (t_g**4 - t_f**4) + ch_gf * (t_g - t_f)
    area_m2 = 4.0 * np.pi * r**2
    q_f = (
        g_sun * o["alpha_weff"] * (0.25 + rad.albedo / 2.0)
        + exchange
        + ch_fa * (t_a - t_f)
        + o["eps_weff"] * sigma * (t_bb4 - t_f**4)
    ) * area_m2
    q_g = (
        g_sun * o["alpha_geff"] * (1.0 + rad.albedo)
        - exchange
        + o["eps_geff"] * sigma * (t_bb4 - t_g**4)
    ) * area_m2
    return HeatFluxes(film_w=q_f, gas_w=q_g)


def expansion_cooling_w(
    gas_mass_kg,
    gas_temperature_k,
    ambient_temperature_k,
    vertical_speed_m_s,
    *,
    gas: Gas,
    air: Gas = DAS_AIR,
    rad: Radiation = Radiation(),
):
    """Work of expansion of a gas at ambient pressure while rising [W], Das Eq. (3) term.

    g m_g T_g (M_a / M_g) z_dot / T_a: V dp with dp/dt = -rho_a g z_dot; for hot air
    (M_g = M_a) it is the printed g m_g T_g z_dot / T_a. Masses [kg], temperatures [K],
    speed [m s-1].
    """
    ratio = air.molar_mass_kg_mol / gas.molar_mass_kg_mol
    return (
        rad.gravity_m_s2
        * as_float(gas_mass_kg)
        * as_float(gas_temperature_k)
        * ratio
        * as_float(vertical_speed_m_s)
        / as_float(ambient_temperature_k)
    )


def temperature_rates_k_s(
    fluxes: HeatFluxes,
    burner_w,
    film_mass_kg,
    gas_mass_kg,
    gas_temperature_k,
    ambient_temperature_k,
    vertical_speed_m_s,
    *,
    gas: Gas,
    film: Film = Film(),
    air: Gas = DAS_AIR,
    rad: Radiation = Radiation(),
) -> tuple[np.ndarray, np.ndarray]:
    """dT_f/dt and dT_g/dt [K s-1], Das Eqs. (2) and (3). burner_w: heat input u [W]."""
    dtf = fluxes.film_w / (film_mass_kg * film.specific_heat_j_kg_k)
    cooling = expansion_cooling_w(
        gas_mass_kg,
        gas_temperature_k,
        ambient_temperature_k,
        vertical_speed_m_s,
        gas=gas,
        air=air,
        rad=rad,
    )
    dtg = (fluxes.gas_w - cooling + burner_w) / (as_float(gas_mass_kg) * gas.cp_j_kg_k)
    return dtf, dtg
