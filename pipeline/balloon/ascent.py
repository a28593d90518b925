"""Ascent of a zero-pressure balloon: rate of climb V_z(h) and time t_h(h) (Morani Eqs. 4, 6-11).

Two models of the reference profile ``V_z_hat(h)`` at the reference free lift:

- ``steady`` (default): zero vertical acceleration, Eq. (9)
  ``V_z = sqrt(2 (M_gr + M_bal) g L / (rho_air C_D A_D))``, L = mu (sigma / tau_bar - 1) - 1,
  in the U.S. Standard Atmosphere 1976 (Morani Sec. II: a standard atmosphere makes a(h)
  of Eq. 10 time invariant). While the balloon is partly inflated its volume follows the gas
  law, V = M_gas R T_gas / (p M_gas_molar) with T_gas = T_air / tau_bar; A_D is the
  cross-section of the *sphere* of that volume, pi (3 V / 4 pi)^(2/3). (A natural-shape
  envelope has a different constant in A_D ~ V^(2/3); a constant factor is the same as a
  different C_D, so the configured drag coefficient is referred to the sphere's area.)
  Where V reaches ``volume_max_m3`` (the ceiling) the balloon floats: V_z = 0 above, and
  altitudes above the ceiling are never reached (t_h = NaN).
- ``thermal``: the ascent integrated in time from rest at the site (classical RK4, step
  ``THERMAL_STEP_S``) in the same atmosphere. State: altitude, vertical speed, film and gas
  temperatures, gas mass. Vertical force balance (Das Eq. 1 for the lifting gas)
  ``(M + m_g + C_add rho V) dv/dt = g (rho V - M - m_g) - 0.5 rho C_D A_D |v| v`` with
  M = M_gr + M_bal, the gas-law volume V = m_g R T_g / (p M_g) of the *gas* temperature,
  A_D as above and the added mass of a sphere (C_add = 0.5). Film and gas temperatures from
  the Carlson & Horn heat balances (pipeline.balloon.thermal, Das Eqs. 2, 3, 5-7, A1-A8):
  free/forced convection film-air and gas-film, the adiabatic expansion term
  -g m_g T_g (M_a / M_g) v / T_a of Eq. (3), and the film's radiation as in the module
  (infrared exchange with the module's 214.4 K blackball environment, sunlight with its
  solar constant and albedo; helium is transparent, so the gas exchanges heat only by
  convection with the film). The film taking part is the sphere of the gas volume, with
  heat capacity ``FILM_AREAL_DENSITY_KG_M2`` per m2. Where V reaches ``volume_max_m3`` the
  zero-pressure balloon vents: V stays at volume_max_m3 and the gas mass falls with it; the
  integration stops at the first apex (the float) or the top of the grid. ``ceiling_m`` is
  where venting starts. With ``isothermal=True`` the gas is held at T_a / tau_bar (heat
  exchange infinitely fast), which reduces the force balance to Eq. (9) at terminal speed;
  otherwise tau_bar is not used (the gas temperature is computed). With the module's
  convective laws the exchange is slow (m_g c_p / (CH A) ~ 1000 s) against the 7 K/km by
  which helium's adiabat (13.7 K/km) outruns the air's lapse rate, so a heavy balloon's
  helium lags by 10-20 K and its climb is limited by the heat it receives.

Any other free lift scales the reference profile (Eqs. 10-11): V_z = k V_z_hat with
L = k^2 L_hat, so t_h = t_h_hat / k.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple, Protocol

import numpy as np

from pipeline.atmosphere.standard import us76
from pipeline.balloon.gas import gas_mass_kg, molar_mass_ratio
from pipeline.balloon.thermal import (
    DAS_AIR,
    LIFTING_GASES,
    Radiation,
    heat_fluxes,
    temperature_rates_k_s,
)
from pipeline.constants import (
    G0_M_S2,
    GAS_MOLAR_MASS_KG_MOL,
    M_AIR_KG_MOL,
    R_UNIVERSAL_J_MOL_K,
)

FINE_STEP_M = 5.0
"""Altitude step of the quadrature of t_h = integral dh / V_z (Eq. 4). [m]"""
THERMAL_STEP_S = 4.0
"""Time step of the RK4 integration of the thermal model [s] (a 1 s step changes t_h by ~1e-6)."""
MAX_FLIGHT_S = 12 * 3600.0
"""Longest ascent the thermal model integrates [s]."""
ADDED_MASS_COEFFICIENT = 0.5
"""Virtual (added) mass of the displaced air, as a fraction of rho V: a sphere's 1/2. [-]"""
FILM_AREAL_DENSITY_KG_M2 = 0.0184
"""Film mass per area: a 20 um polyethylene film of density 920 kg m-3 (typical of
zero-pressure stratospheric balloons) [kg m-2]."""
THERMAL_AIR = replace(DAS_AIR, molar_mass_kg_mol=M_AIR_KG_MOL)
"""Ambient air of the thermal model: Das transport laws, the US76 molar mass."""
THERMAL_RADIATION = Radiation(gravity_m_s2=G0_M_S2, gas_constant_j_mol_k=R_UNIVERSAL_J_MOL_K)
"""The module's radiative environment with the constants of the steady model (US76)."""


class Balloon(Protocol):
    """The balloon parameters the ascent models read (e.g. the config's frozen ``[balloon]``:
    read-only members)."""

    @property
    def payload_mass_kg(self) -> float: ...

    @property
    def ballast_mass_kg(self) -> float: ...

    @property
    def drag_coefficient(self) -> float: ...

    @property
    def volume_max_m3(self) -> float: ...

    @property
    def reference_free_lift(self) -> float: ...

    @property
    def gas(self) -> str: ...

    @property
    def model(self) -> str: ...

    @property
    def gas_temperature_ratio(self) -> float: ...


class AscentProfile(NamedTuple):
    """Rate of climb and time since launch on an altitude grid."""

    altitude_m: np.ndarray
    """Altitudes [m above MSL]."""
    rate_of_climb_m_s: np.ndarray
    """V_z [m s-1]; 0 above the ceiling."""
    t_h_s: np.ndarray
    """Time since launch at which the balloon reaches each altitude [s]; NaN above the ceiling."""
    ceiling_m: float
    """Altitude where the envelope is full (volume_max_m3) [m]; inf if above 86 km (steady) or
    not reached below the top of the grid (thermal)."""


def gross_mass_kg(balloon: Balloon) -> float:
    """M_gr + M_bal: everything that is not gas. [kg]"""
    return balloon.payload_mass_kg + balloon.ballast_mass_kg


def average_free_lift(free_lift, balloon: Balloon):
    """L_tau = mu (sigma / tau_bar - 1) - 1 with mu = (1 + F_L) / (sigma - 1) (Eqs. 9, 13)."""
    sigma = molar_mass_ratio(balloon.gas)
    mu = (1.0 + np.asarray(free_lift, dtype=np.float64)) / (sigma - 1.0)
    return mu * (sigma / balloon.gas_temperature_ratio - 1.0) - 1.0


def scale_factor(free_lift, reference_free_lift: float, balloon: Balloon):
    """k of Eq. (11): V_z = k V_z_hat with L = k^2 L_hat, for free lift(s) F_L (fractional)."""
    lift = average_free_lift(free_lift, balloon)
    lift_hat = average_free_lift(reference_free_lift, balloon)
    if np.any(lift <= 0) or lift_hat <= 0:
        raise ValueError(
            f"free lift {free_lift} gives no net lift (L = mu (sigma/tau - 1) - 1 <= 0 "
            f"with gas_temperature_ratio {balloon.gas_temperature_ratio})"
        )
    return np.sqrt(lift / lift_hat)


def flight_duration_s(t_h_hat_s, k=1.0) -> float:
    """Time from launch to the highest altitude the reference ascent ``t_h_hat_s`` reaches,
    flown at scale factor ``k`` (Eq. 11: t_h = t_h_hat / k), rounded up to the second: the
    window a flight's data must cover. [s]"""
    return float(np.ceil(np.nanmax(t_h_hat_s) / k))


def balloon_volume_m3(gas_mass, temperature_gas_k, pressure_pa, balloon: Balloon):
    """Gas-law volume V = M_gas R T_gas / (p M_gas_molar) of the partly inflated envelope. [m3]"""
    molar = GAS_MOLAR_MASS_KG_MOL[balloon.gas]
    return gas_mass * R_UNIVERSAL_J_MOL_K * temperature_gas_k / (pressure_pa * molar)


def sphere_cross_section_m2(volume_m3):
    """A_D = pi r^2 of the sphere of volume V. [m2]"""
    return np.pi * (3.0 * np.asarray(volume_m3) / (4.0 * np.pi)) ** (2.0 / 3.0)


def steady_rate_of_climb_m_s(altitude_m, balloon: Balloon, free_lift: float):
    """V_z of Eq. (9) in the US76 atmosphere at geometric altitudes [m], for free lift F_L.

    Returns (V_z [m s-1], volume [m3]); V_z = 0 where the volume exceeds volume_max_m3.
    """
    temp_k, p_pa, rho = us76(altitude_m)
    m_gas = gas_mass_kg(free_lift, balloon)
    volume = balloon_volume_m3(m_gas, temp_k / balloon.gas_temperature_ratio, p_pa, balloon)
    lift = average_free_lift(free_lift, balloon)
    area = sphere_cross_section_m2(np.minimum(volume, balloon.volume_max_m3))
    vz = np.sqrt(
        2.0 * gross_mass_kg(balloon) * G0_M_S2 * lift / (rho * balloon.drag_coefficient * area)
    )
    return np.where(volume <= balloon.volume_max_m3, vz, 0.0), volume


def _time_to_altitude(fine_m: np.ndarray, rate_m_s: np.ndarray) -> np.ndarray:
    """t(h) = integral of dh / V_z from fine_m[0] (Eq. 4), trapezoidal; NaN once V_z = 0."""
    with np.errstate(divide="ignore"):
        inv = np.where(rate_m_s > 0, 1.0 / rate_m_s, np.inf)
    dt = 0.5 * (inv[1:] + inv[:-1]) * np.diff(fine_m)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return np.where(np.isfinite(t), t, np.nan)


def _fine_grid(site_altitude_m: float, altitude_grid_m: np.ndarray) -> np.ndarray:
    top = max(float(altitude_grid_m.max()), site_altitude_m)
    n = int(np.ceil((top - site_altitude_m) / FINE_STEP_M)) + 1
    return np.union1d(np.linspace(site_altitude_m, top, max(n, 2)), altitude_grid_m)


def _ceiling_m(balloon: Balloon, free_lift: float) -> float:
    """Altitude where the gas-law volume reaches volume_max_m3 (the volume grows with h)."""
    z = np.linspace(0.0, 86_000.0, 8601)
    temp_k, p_pa, _rho = us76(z)
    vol = balloon_volume_m3(
        gas_mass_kg(free_lift, balloon), temp_k / balloon.gas_temperature_ratio, p_pa, balloon
    )
    if vol[-1] < balloon.volume_max_m3:
        return float("inf")
    return float(np.interp(np.log(balloon.volume_max_m3), np.log(vol), z))


class ThermalAscent(NamedTuple):
    """Time series of a thermal-model ascent (one row per RK4 step, from launch)."""

    t_s: np.ndarray
    """Time since launch [s]."""
    altitude_m: np.ndarray
    """Altitude [m above MSL]."""
    rate_of_climb_m_s: np.ndarray
    """Vertical speed [m s-1]."""
    air_temperature_k: np.ndarray
    """US76 air temperature at the balloon [K]."""
    film_temperature_k: np.ndarray
    """Film temperature [K]."""
    gas_temperature_k: np.ndarray
    """Gas temperature [K]."""
    gas_mass_kg: np.ndarray
    """Gas mass [kg] (falls once the balloon vents)."""
    ceiling_m: float
    """Altitude where the envelope first became full (venting starts) [m]; inf if never."""


def _thermal_rhs(state, balloon: Balloon, isothermal: bool) -> np.ndarray:
    """d/dt of (z, v, T_f, T_g, m_g): force balance and Carlson & Horn heat balances."""
    z, v, t_f, t_g, m_g = state
    gas = LIFTING_GASES[balloon.gas]
    t_a, p_a, rho_a = us76(z)
    if isothermal:
        t_g = t_a / balloon.gas_temperature_ratio
    volume = min(float(balloon_volume_m3(m_g, t_g, p_a, balloon)), balloon.volume_max_m3)
    radius = np.cbrt(3.0 * volume / (4.0 * np.pi))
    m_tot = gross_mass_kg(balloon) + m_g
    accel = (
        G0_M_S2 * (rho_a * volume - m_tot)
        - 0.5 * rho_a * balloon.drag_coefficient * np.pi * radius**2 * abs(v) * v
    ) / (m_tot + ADDED_MASS_COEFFICIENT * rho_a * volume)
    if isothermal:
        return np.array([v, accel, 0.0, 0.0, 0.0])
    kw = {"gas": gas, "air": THERMAL_AIR, "rad": THERMAL_RADIATION}
    fluxes = heat_fluxes(t_f, t_g, t_a, p_a, rho_a, v, radius, **kw)
    film_mass_kg = FILM_AREAL_DENSITY_KG_M2 * 4.0 * np.pi * radius**2
    dtf, dtg = temperature_rates_k_s(fluxes, 0.0, film_mass_kg, m_g, t_g, t_a, v, **kw)
    return np.array([v, accel, dtf, dtg, 0.0])


def _vent(state, balloon: Balloon, isothermal: bool) -> tuple[np.ndarray, float]:
    """Gas held at T_a / tau_bar if isothermal; gas beyond volume_max_m3 vented.

    Returns the state and the fill ratio V / volume_max_m3 of the gas-law volume before venting.
    """
    t_a, p_a, _rho = us76(state[0])
    if isothermal:
        state[2], state[3] = t_a, t_a / balloon.gas_temperature_ratio
    fill = float(balloon_volume_m3(state[4], state[3], p_a, balloon)) / balloon.volume_max_m3
    state[4] /= max(fill, 1.0)
    return state, fill


def check_lift_off(
    balloon: Balloon,
    site_altitude_m: float = 0.0,
    *,
    free_lift: float | None = None,
    isothermal: bool = False,
) -> tuple[np.ndarray, float]:
    """The thermal model's state at rest at ``site_altitude_m`` [m] (gas and film at the air
    temperature, gas mass of Eq. 20 at ``free_lift``, default the reference) and its fill
    fraction; ValueError when the net upward force there is not positive."""
    lift = balloon.reference_free_lift if free_lift is None else free_lift
    t_a0 = float(us76(site_altitude_m)[0])
    t_g0 = t_a0 / balloon.gas_temperature_ratio if isothermal else t_a0
    state = np.array([site_altitude_m, 0.0, t_a0, t_g0, float(gas_mass_kg(lift, balloon))])
    state, fill = _vent(state, balloon, isothermal)
    if _thermal_rhs(state, balloon, isothermal)[1] <= 0:
        raise ValueError(
            f"free lift {lift} does not lift the balloon off the ground "
            f"(thermal model, gas {balloon.gas}, volume_max_m3 {balloon.volume_max_m3})"
        )
    return state, fill


def thermal_ascent(
    balloon: Balloon,
    top_m: float,
    site_altitude_m: float = 0.0,
    *,
    free_lift: float | None = None,
    isothermal: bool = False,
    time_step_s: float = THERMAL_STEP_S,
) -> ThermalAscent:
    """Ascent from rest at ``site_altitude_m`` [m] to ``top_m`` [m] or the float (thermal model).

    Gas and film start at the air temperature (gas at T_a / tau_bar if ``isothermal``); the gas
    mass is Eq. (20) of the free lift (default the reference free lift). RK4 in time with
    step ``time_step_s`` [s]; stops past ``top_m``, at the first apex once venting, or after
    MAX_FLIGHT_S.
    """
    state, fill = check_lift_off(
        balloon, site_altitude_m, free_lift=free_lift, isothermal=isothermal
    )
    full = fill >= 1.0
    rows, ceiling, h = [state.copy()], site_altitude_m if full else float("inf"), time_step_s
    for _ in range(int(np.ceil(MAX_FLIGHT_S / h))):
        k1 = _thermal_rhs(state, balloon, isothermal)
        k2 = _thermal_rhs(state + 0.5 * h * k1, balloon, isothermal)
        k3 = _thermal_rhs(state + 0.5 * h * k2, balloon, isothermal)
        k4 = _thermal_rhs(state + h * k3, balloon, isothermal)
        previous, fill_before = state, fill
        state, fill = _vent(state + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4), balloon, isothermal)
        if fill >= 1.0 and not full:  # the envelope fills during this step: log-linear crossing
            frac = -np.log(fill_before) / (np.log(fill) - np.log(fill_before))
            ceiling = float(previous[0] + frac * (state[0] - previous[0]))
            full = True
        rows.append(state.copy())
        if state[0] > top_m or (full and state[1] <= 0.0):
            break
    s = np.array(rows)
    t_a = us76(s[:, 0])[0]
    t_s = h * np.arange(len(rows))
    return ThermalAscent(t_s, s[:, 0], s[:, 1], t_a, s[:, 2], s[:, 3], s[:, 4], ceiling)


def _thermal_profile(balloon: Balloon, grid: np.ndarray, site_altitude_m: float) -> AscentProfile:
    """The thermal model's V_z and t_h at the grid altitudes: first passage, linear in time."""
    top = max(float(grid.max()), site_altitude_m)
    run = thermal_ascent(balloon, top, site_altitude_m)
    highest = np.maximum.accumulate(run.altitude_m)
    first = np.concatenate([[True], np.diff(highest) > 0])
    z, t, v = run.altitude_m[first], run.t_s[first], run.rate_of_climb_m_s[first]
    reached = (grid > site_altitude_m) & (grid <= z[-1])
    t_h = np.where(reached, np.interp(grid, z, t), np.nan)
    rate = np.where(grid <= z[-1], np.interp(grid, z, v), 0.0)
    return AscentProfile(grid, rate, t_h, run.ceiling_m)


def reference_profile(
    balloon_cfg: Balloon, altitude_grid_m, site_altitude_m: float = 0.0
) -> AscentProfile:
    """V_z_hat(h) and t_h_hat(h) at the reference free lift on ``altitude_grid_m`` [m], for a
    launch at ``site_altitude_m`` [m] (model ``balloon_cfg.model``: steady Eq. 9 or thermal).
    ValueError when the balloon cannot rise (the stages report it as a config error)."""
    grid = np.asarray(altitude_grid_m, dtype=np.float64)
    if balloon_cfg.model == "thermal":
        return _thermal_profile(balloon_cfg, grid, float(site_altitude_m))
    fine = _fine_grid(float(site_altitude_m), grid)
    rate_fine, _vol = steady_rate_of_climb_m_s(fine, balloon_cfg, balloon_cfg.reference_free_lift)
    rate = rate_fine[np.searchsorted(fine, grid)]
    t_fine = _time_to_altitude(fine, rate_fine)
    t_h = t_fine[np.searchsorted(fine, grid)]
    t_h = np.where(grid > site_altitude_m, t_h, np.nan)
    return AscentProfile(grid, rate, t_h, _ceiling_m(balloon_cfg, balloon_cfg.reference_free_lift))
