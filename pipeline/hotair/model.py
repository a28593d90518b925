"""Nonlinear hot-air balloon model, Das et al. (2003) Eqs. (1)-(9) with appendix (A1)-(A8).

States (STATE_NAMES): x, y, z [m], z_dot [m s-1], T_f, T_g [K], fuel mass [kg]. The
atmosphere is Eq. (A5) at the balloon's altitude; the heat fluxes come from the shared
thermal module (pipeline.balloon.thermal) with hot air as the gas. The fuel burns at
``fuel_rate_kg_s`` while the burner is on, and the burner delivers nothing once it is empty.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeline.atmosphere.standard import das_a5
from pipeline.balloon.thermal import (
    DAS_AIR,
    Film,
    Gas,
    Radiation,
    expansion_cooling_w,
    heat_fluxes,
    temperature_rates_k_s,
)
from pipeline.elementwise import as_float, cbrt

STATE_NAMES = (
    "x_m",
    "y_m",
    "z_m",
    "z_dot_m_s",
    "film_temperature_k",
    "gas_temperature_k",
    "fuel_kg",
)
X, Y, Z, ZDOT, TF, TG, FUEL = range(7)


@dataclass(frozen=True)
class NonlinearModel:
    """Parameters of the nonlinear model (Eqs. 1-9, 27-29); SI units as named."""

    gas_mass_kg: float = 600.0
    film_mass_kg: float = 200.0
    payload_mass_kg: float = 0.0
    drag_coefficient: float = 0.5
    virtual_mass_coefficient: float = 0.5
    burner_power_w: float = 110_000.0
    fuel_rate_kg_s: float = 0.001
    drift_ratio: float = 0.8
    wind_u0_m_s: float = 1.5
    wind_v0_m_s: float = 0.2
    wind_gradient_1_s: tuple[tuple[float, ...], ...] = (
        (-0.001, 0.0, 0.005),
        (0.004, -0.001, 0.003),
    )
    """[[k11, k12, k13], [k21, k22, k23]] of Eq. (9) [s-1]."""
    wind_origin_m: tuple[float, float, float] = (-2000.0, -3000.0, 13_000.0)
    """(x0, y0, z0) where the wind is (U0, V0): the balloon's initial position [m]."""
    gas: Gas = DAS_AIR
    film: Film = field(default_factory=Film)
    rad: Radiation = field(default_factory=Radiation)

    def ambient(self, z_m):
        """T_a [K], p_a [Pa], rho_a [kg m-3] at altitude z [m] (Eq. A5, A4)."""
        t_a, p_a = das_a5(z_m)
        rho_a = p_a * DAS_AIR.molar_mass_kg_mol / (self.rad.gas_constant_j_mol_k * t_a)
        return t_a, p_a, rho_a

    def volume_m3(self, gas_temperature_k, p_a):
        """Balloon volume [m3], Eq. (4): V = m_g R T_g / (p_a M_g)."""
        return (
            self.gas_mass_kg
            * self.rad.gas_constant_j_mol_k
            * gas_temperature_k
            / (p_a * self.gas.molar_mass_kg_mol)
        )

    def wind_m_s(self, x_m, y_m, z_m):
        """Wind components U, V [m s-1] of the linear field, Eq. (9)."""
        (k11, k12, k13), (k21, k22, k23) = self.wind_gradient_1_s
        x0, y0, z0 = self.wind_origin_m
        dx, dy, dz = x_m - x0, y_m - y0, z_m - z0
        u = self.wind_u0_m_s + k11 * dx + k12 * dy + k13 * dz
        v = self.wind_v0_m_s + k21 * dx + k22 * dy + k23 * dz
        return u, v

    def _fluxes(self, z, zdot, t_f, t_g):
        """Heat fluxes [W] (Eqs. 5-6) and ambient values at one or many states."""
        t_a, p_a, rho_a = self.ambient(z)
        volume = self.volume_m3(t_g, p_a)
        radius = cbrt(3.0 * volume / (4.0 * np.pi))
        q = heat_fluxes(
            t_f, t_g, t_a, p_a, rho_a, zdot, radius, gas=self.gas, film=self.film, rad=self.rad
        )
        return q, t_a, p_a, rho_a, volume, radius

    def fluxes(self, states):
        """Heat fluxes [W] (Eqs. 5-6) and ambient values along states (..., 7)."""
        _x, _y, z, zdot, t_f, t_g, _fuel = _columns(states)
        return self._fluxes(z, zdot, t_f, t_g)

    def flux_targets(self, states):
        """Left-hand sides of Eq. (14): -q_f and -q_g + g m_g T_g z_dot / T_a [W]."""
        _x, _y, z, zdot, t_f, t_g, _fuel = _columns(states)
        q, t_a, *_ = self._fluxes(z, zdot, t_f, t_g)
        cooling = expansion_cooling_w(self.gas_mass_kg, t_g, t_a, zdot, gas=self.gas, rad=self.rad)
        return -q.film_w, -q.gas_w + cooling

    def rhs(self, states, burner_on):
        """Time derivative of states (..., 7) with the burner on (1) or off (0), Eqs. 1-3, 8.

        One state (7,) is evaluated on Python floats (the time-stepping loops call it ~10^4
        times), many at once as arrays: the same formulas.
        """
        x, y, z, zdot, t_f, t_g, fuel = _columns(states)
        on = as_float(burner_on) * (fuel > 0.0)
        q, t_a, p_a, rho_a, volume, radius = self._fluxes(z, zdot, t_f, t_g)
        m_tot = self.gas_mass_kg + self.film_mass_kg + self.payload_mass_kg + fuel
        area = np.pi * radius**2
        g = self.rad.gravity_m_s2
        zddot = (
            g * (rho_a * volume - m_tot)
            - 0.5 * rho_a * area * self.drag_coefficient * abs(zdot) * zdot
        ) / (m_tot + self.virtual_mass_coefficient * rho_a * volume)
        dtf, dtg = temperature_rates_k_s(
            q,
            on * self.burner_power_w,
            self.film_mass_kg,
            self.gas_mass_kg,
            t_g,
            t_a,
            zdot,
            gas=self.gas,
            film=self.film,
            rad=self.rad,
        )
        u, v = self.wind_m_s(x, y, z)
        gamma = self.drift_ratio
        rates = [gamma * u, gamma * v, zdot, zddot, dtf, dtg, -on * self.fuel_rate_kg_s]
        if isinstance(z, float):
            return np.array(rates)
        return np.stack(np.broadcast_arrays(*rates), axis=-1)


def _columns(states):
    """The 7 state variables of states (..., 7): Python floats for one state, else arrays."""
    s = np.asarray(states, dtype=np.float64)
    return s.tolist() if s.ndim == 1 else [s[..., j] for j in range(len(STATE_NAMES))]


@dataclass(frozen=True)
class Flight:
    """A simulated flight on the mesh: times [s], states (M, 7), burner on-fraction (M,)."""

    t_s: np.ndarray
    states: np.ndarray
    burner_on: np.ndarray
    """Fraction of each mesh interval [t_k, t_k+1) with the burner on (last = previous)."""


def _rk4(model: NonlinearModel, s, dt, on):
    k1 = model.rhs(s, on)
    k2 = model.rhs(s + 0.5 * dt * k1, on)
    k3 = model.rhs(s + 0.5 * dt * k2, on)
    k4 = model.rhs(s + dt * k3, on)
    return s + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _advance(model: NonlinearModel, s, t0, t1, on, sim_step_s):
    """Integrate from t0 to t1 [s] with the burner fixed, in RK4 steps of at most sim_step_s."""
    n = max(1, int(np.ceil((t1 - t0) / sim_step_s - 1e-9)))
    dt = (t1 - t0) / n
    for _ in range(n):
        s = _rk4(model, s, dt, on)
    return s


def schedule_on_fraction(toggles_s, t_s) -> np.ndarray:
    """On-fraction of each mesh interval [t_k, t_k+1) for a schedule starting off [-].

    toggles_s: switching instants [s] (off -> on at the first, on -> off at the second, ...).
    """
    tog = np.sort(np.asarray(toggles_s, dtype=np.float64))
    t = np.asarray(t_s, dtype=np.float64)
    starts = tog[0::2]
    ends = np.append(tog[1::2], np.inf)[: len(starts)]
    on_until = np.clip(t[:, None] - starts, 0.0, ends - starts).sum(axis=1)  # on-time in [0, t]
    frac = np.diff(on_until) / np.diff(t)
    return np.append(frac, frac[-1])


def fly_schedule(model: NonlinearModel, state0, toggles_s, t_s, sim_step_s=0.5) -> Flight:
    """Fly a burner schedule (starting off, toggling at toggles_s [s]) on the mesh t_s [s].

    Steps break exactly at the switching instants, so the input is exactly piecewise constant.
    """
    tog = np.sort(np.asarray(toggles_s, dtype=np.float64))
    t = np.asarray(t_s, dtype=np.float64)
    states = np.empty((len(t), len(STATE_NAMES)))
    states[0] = state0
    s = np.asarray(state0, dtype=np.float64)
    for k in range(len(t) - 1):
        inside = tog[(tog > t[k]) & (tog < t[k + 1])]
        edges = np.concatenate([[t[k]], inside, [t[k + 1]]])
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            on = float(np.count_nonzero(tog <= 0.5 * (a + b)) % 2)
            s = _advance(model, s, a, b, on, sim_step_s)
        states[k + 1] = s
    return Flight(t_s=t, states=states, burner_on=schedule_on_fraction(tog, t))


def fly_hover(model: NonlinearModel, state0, altitude_m, t_s, sim_step_s=0.5) -> Flight:
    """Hover manoeuvre (Secs. II, V): at each mesh node the burner goes on for the next
    interval if the balloon is below altitude_m [m] and descending, otherwise off."""
    t = np.asarray(t_s, dtype=np.float64)
    states = np.empty((len(t), len(STATE_NAMES)))
    on = np.zeros(len(t))
    s = np.asarray(state0, dtype=np.float64)
    states[0] = s
    for k in range(len(t) - 1):
        on[k] = float(s[Z] < altitude_m and s[ZDOT] < 0.0)
        s = _advance(model, s, t[k], t[k + 1], on[k], sim_step_s)
        states[k + 1] = s
    on[-1] = on[-2]
    return Flight(t_s=t, states=states, burner_on=on)
