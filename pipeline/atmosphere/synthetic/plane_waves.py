"""Random geopotential fields as sums of plane waves, with their geostrophic winds.

A component Phi'(x, y, p, t) = A(p) G(x, y, t) is a set of plane waves of random wavelength
(log-uniform between its bounds) and direction, drifting east; the complex amplitudes of the
waves evolve in time (``autoregressive``). A(p) peaks at 1 at 250 hPa.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.atmosphere.synthetic.profiles import X_JET


@dataclass(frozen=True)
class Component:
    """One random geopotential component: wavelengths, drift, time process, vertical profile."""

    name: str
    wavelength_min_m: float
    wavelength_max_m: float
    drift_east_m_s: float
    profile_base: float
    """Vertical profile A(x) = base + (1 - base) exp(-((x - x_jet)/width)^2), A(250 hPa) = 1."""
    profile_width_x: float
    n_modes: int = 96


SYNOPTIC = Component("synoptic", 2.5e6, 6.0e6, 4.0, 0.40, 0.9)
MESOSCALE = Component("mesoscale", 6.0e5, 1.5e6, 10.0, 0.30, 0.7)
ERROR = Component("forecast_error", 8.0e5, 2.5e6, 0.0, 0.45, 1.0, n_modes=128)


def vertical_profile(comp: Component, x) -> tuple[np.ndarray, np.ndarray]:
    """A(x) and dA/dx of a component's vertical profile, x = ln(p_ref/p)."""
    x = np.asarray(x, dtype=np.float64)
    g = np.exp(-(((x - X_JET) / comp.profile_width_x) ** 2))
    a = comp.profile_base + (1.0 - comp.profile_base) * g
    da = (1.0 - comp.profile_base) * g * (-2.0 * (x - X_JET) / comp.profile_width_x**2)
    return a, da


class PlaneWaves:
    """Plane-wave basis of one component on the grid: exp(i (k x + l y)) and its derivatives."""

    def __init__(
        self,
        rng: np.random.Generator,
        comp: Component,
        x_m: np.ndarray,
        y_m: np.ndarray,
        f0: float,
        wind_std_m_s: float,
    ):
        n = comp.n_modes
        # wavelengths log-uniform between the bounds, directions uniform
        wl = np.exp(rng.uniform(np.log(comp.wavelength_min_m), np.log(comp.wavelength_max_m), n))
        ang = rng.uniform(0.0, 2 * np.pi, n)
        self.k = 2 * np.pi / wl * np.cos(ang)
        self.l = 2 * np.pi / wl * np.sin(ang)
        # amplitude so that E[u'^2 + v'^2] = wind_std^2 at A = 1 (each mode has E|a|^2 = 1):
        # var(u) + var(v) = sum amp^2 (k^2 + l^2) / (2 f0^2)
        amp = wind_std_m_s * f0 * np.sqrt(2.0 / np.sum(self.k**2 + self.l**2))
        e = amp * np.exp(1j * (np.outer(self.k, x_m) + np.outer(self.l, y_m)))
        # columns: Phi, u = -(1/f0) dPhi/dy, v = (1/f0) dPhi/dx
        self.basis = np.concatenate(
            [e, -1j * self.l[:, None] * e / f0, 1j * self.k[:, None] * e / f0], axis=1
        )
        self.n_points = x_m.size
        self.drift_east_m_s = comp.drift_east_m_s

    def drift(self, t_s: np.ndarray) -> np.ndarray:
        """Phase factor exp(-i k c t) of an eastward drift at c, (times, modes)."""
        return np.exp(-1j * np.outer(t_s, self.k * self.drift_east_m_s))

    def fields(self, coeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Phi [m2 s-2], u, v [m s-1] at A = 1, each (n, points), from coefficients (n, modes)."""
        out = (coeffs @ self.basis).real
        s = self.n_points
        return out[:, :s], out[:, s : 2 * s], out[:, 2 * s :]
