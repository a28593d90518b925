"""The synthetic world: a truth atmosphere and forecasts of it on a pressure-level grid (DESIGN 7).

Pure numpy, deterministic from a seed. Everything derives from geopotential fields, so the
winds, temperatures and heights of every analysis and every forecast are mutually consistent:

Truth (the analyses)
    background  a seasonal jet U0(p, day of year) peaking at 250 hPa (Synthetic.jet_*), with
                the meridional temperature gradient that thermal-wind balance requires,
                dT/dy = -(f0 / R) dU0/dln(p0/p), around a mid-latitude winter temperature
                profile (`reference_temperature_k`; Morani Sec. II uses a standard
                mid-latitude winter atmosphere);
    synoptic    a random geopotential field Phi'(x, y, p, t) = A(p) G(x, y, t): plane waves of
                2500-6000 km wavelength drifting east at 4 m/s, whose complex amplitudes follow
                a second-order autoregressive process in time (smooth, autocorrelation
                (1 + tau/T) exp(-tau/T));
    mesoscale   the same with 600-1500 km waves, 10 m/s drift and a first-order process (fast:
                it makes the analysis 6 h before launch differ from the one at launch);
    air mass    a horizontally uniform temperature anomaly (troposphere, reversed above the
                tropopause) and a uniform 1000 hPa height anomaly (no wind, as geostrophy says).
    Winds are geostrophic on the f-plane of the site, u = -(1/f0) dPhi/dy, v = (1/f0) dPhi/dx;
    temperature perturbations are hydrostatic, T' = (1/R) dPhi'/dln(p0/p); geopotential height
    is integrated level by level from the 1000 hPa height with the hypsometric equation
    z_k = z_{k-1} + (R / g0) (T_{k-1} + T_k) / 2 ln(p_{k-1} / p_k).

Forecasts
    forecast(init I, valid V) = truth(V) + error, the error being a geopotential error field
    (800-2500 km waves, vertical profile peaking at 250 hPa, about half as large near 1000 hPa
    and at 20-30 km) whose wind error is geostrophic and temperature error hydrostatic, plus a
    horizontally uniform air-mass temperature error (no wind error, T_ERROR_PER_WIND_ERROR);
    the forecast's heights are integrated from its own temperatures and its own 1000 hPa
    height, so each forecast is itself hypsometric. Error model, with s = V - I the step and
    sigma(s) the 250 hPa vector-wind error std interpolated linearly between the configured
    leads:
        E(I, V) = sigma(s) [sqrt(phi) S(V) + sqrt(1 - phi) P_I(V)]
    S(V) is one unit field shared by every run valid at V (the part of the atmosphere no run
    predicts); P_I is the run's own unit field. Both evolve along V with a second-order
    autoregressive process (Synthetic.forecast_error_decorrelation_h), so successive steps of a
    run are correlated, and runs of different inits valid at the same time have error
    correlation phi (Synthetic.forecast_error_shared_fraction).

Units: SI inside (Pa, K, m, m s-1, m2 s-2); levels are given in hPa in the config.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from scipy.signal import lfilter

from pipeline.constants import G0_M_S2, R_DRY_AIR_J_KG_K, R_EARTH_M
from pipeline.coverage import gridded_times_needed
from pipeline.outputs import SYNTHETIC_WORLD, lead_source
from pipeline.timeaxis import to_seconds

OMEGA_EARTH_RAD_S = 7.2921159e-5
"""Earth's rotation rate [rad s-1] (IERS)."""

P_REF_PA = 100_000.0
"""Reference pressure of the vertical coordinate x = ln(P_REF / p). [Pa]"""

X_JET = float(np.log(1000.0 / 250.0))
"""x of the 250 hPa jet level."""

DEFAULT_ERROR_CURVE_H_M_S = (
    (0.0, 1.8),
    (6.0, 2.8),
    (18.0, 3.5),
    (30.0, 4.4),
    (42.0, 5.1),
    (54.0, 5.8),
    (66.0, 6.5),
    (90.0, 7.9),
    (240.0, 14.0),
)
"""(step h, 250 hPa vector-wind error std m s-1) used for leads without a configured value:
the sizes issue 3 asks for (about 3 m/s at +6 h, 4-5 at +30 h, 6-7 at +66 h, roughly those
of ECMWF verification against its own analyses in the mid-2000s), linear in between."""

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

AIRMASS_PROFILE = ((0.4, 0.8, 1.0), (2.0, 0.6, -0.4))
"""Air-mass temperature anomaly profile: sum of amp exp(-((x - x0)/w)^2) for (x0, w, amp)."""
AIRMASS_DECORRELATION_H = 48.0
T_ERROR_PER_WIND_ERROR_K_S_M = 0.2
"""Std of the forecasts' air-mass temperature error per m s-1 of 250 hPa wind error
(about 0.6 K at +6 h, 1.3 K at +66 h near 850-600 hPa). [K s m-1]"""


# ----------------------------------------------------------------------------- small kernels


def coriolis_s(lat_deg: float) -> float:
    """Coriolis parameter f = 2 Omega sin(lat). [s-1]"""
    return 2.0 * OMEGA_EARTH_RAD_S * np.sin(np.deg2rad(lat_deg))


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


def vertical_profile(comp: Component, x) -> tuple[np.ndarray, np.ndarray]:
    """A(x) and dA/dx of a component's vertical profile, x = ln(p_ref/p)."""
    x = np.asarray(x, dtype=np.float64)
    g = np.exp(-(((x - X_JET) / comp.profile_width_x) ** 2))
    a = comp.profile_base + (1.0 - comp.profile_base) * g
    da = (1.0 - comp.profile_base) * g * (-2.0 * (x - X_JET) / comp.profile_width_x**2)
    return a, da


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


def _complex_normal(rng: np.random.Generator, shape: tuple) -> np.ndarray:
    """Circular complex Gaussian with E|z|^2 = 1."""
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2.0)


def autoregressive_series(
    rng: np.random.Generator,
    shape: tuple[int, ...],
    decorrelation_h: float,
    order: int,
    dt_h: float = 1.0,
) -> np.ndarray:
    """Complex unit-variance stationary series of shape (..., n_times, n_modes) along axis -2.

    Order 1: x_t = r x_{t-1} + sqrt(1 - r^2) xi_t with r = exp(-dt/T), autocorrelation r^k
    (exponential, rough). Order 2: the same filter applied to x, normalised, autocorrelation
    (1 + tau/T) exp(-tau/T) in the continuous limit (smooth in time). The initial states are
    drawn from the stationary joint law (var x = 1, var y = (1 + r^2)/(1 - r^2),
    cov(x, y) = 1/sqrt(1 - r^2)), so the series is stationary from its first value.
    """
    r = np.exp(-dt_h / decorrelation_h)
    c = np.sqrt(1.0 - r * r)
    state = (*shape[:-2], 1, shape[-1])
    x_prev = _complex_normal(rng, state)
    x, _ = lfilter([c], [1.0, -r], _complex_normal(rng, shape), axis=-2, zi=r * x_prev)
    if order == 1:
        return x
    var_y, cov = (1.0 + r * r) / (1.0 - r * r), 1.0 / c
    y_prev = cov * x_prev + np.sqrt(var_y - cov * cov) * _complex_normal(rng, state)
    y, _ = lfilter([c], [1.0, -r], x, axis=-2, zi=r * y_prev)
    return y / np.sqrt(var_y)


def error_std_m_s(steps_h, leads_h, values_m_s) -> np.ndarray:
    """250 hPa vector-wind error std [m s-1] at steps [h]: linear between (lead, value) points
    completed by DEFAULT_ERROR_CURVE_H_M_S outside the configured leads."""
    pts = dict(DEFAULT_ERROR_CURVE_H_M_S)
    if len(values_m_s):
        lo, hi = min(leads_h), max(leads_h)
        pts = {h: v for h, v in pts.items() if h < lo or h > hi}
        pts.update(zip((float(h) for h in leads_h), values_m_s, strict=True))
    h = np.array(sorted(pts))
    v = np.array([pts[k] for k in h])
    return np.interp(np.asarray(steps_h, dtype=np.float64), h, v)


@dataclass(frozen=True)
class WorldParameters:
    """What a world is made from (the stage builds it from the config: `synth`).

    synthetic: the generating parameters (the fields of the config's ``[synthetic]``);
    site_name, site_lat, site_lon [deg]; sounding_lead_h, forecast_leads_h [h]; days: the
    launch datetimes the world must serve (datetime64[ns], sorted).
    """

    synthetic: Any
    site_name: str
    site_lat: float
    site_lon: float
    sounding_lead_h: int
    forecast_leads_h: tuple[int, ...]
    days: np.ndarray


def configured_errors_m_s(params: WorldParameters) -> dict[int, float]:
    """The 250 hPa vector-wind error std per configured lead [h -> m s-1]."""
    leads = params.forecast_leads_h
    values = error_std_m_s(leads, leads, params.synthetic.forecast_error_jet_m_s)
    return {int(h): float(v) for h, v in zip(leads, values, strict=True)}


# ----------------------------------------------------------------------------- the world's layout


def _hours(n) -> np.timedelta64:
    return np.timedelta64(int(n), "h")


@dataclass(frozen=True)
class WorldSpec:
    """What the world holds: grid, levels, analysis times, forecast inits and steps."""

    lat: np.ndarray
    lon: np.ndarray
    level_pa: np.ndarray
    analysis_times: np.ndarray
    forecast_inits: np.ndarray
    forecast_steps_h: np.ndarray
    site_lat: float
    site_lon: float


def _grid_axis(center: float, half_width: float, step: float) -> np.ndarray:
    lo = np.floor((center - half_width) / step + 1e-9) * step
    hi = np.ceil((center + half_width) / step - 1e-9) * step
    n = int(round((hi - lo) / step)) + 1
    return np.round(lo + step * np.arange(n), 6)


def world_spec(params: WorldParameters) -> WorldSpec:
    """Grid, levels and the times actually needed by every launch day of ``params``."""
    sy = params.synthetic
    days = params.days
    analysis_times, forecast_inits, steps_s = gridded_times_needed(
        to_seconds(days),
        sy.ascent_window_h * 3600.0,
        params.sounding_lead_h,
        sy.analysis_step_h * 3600.0,
        params.forecast_leads_h,
        sy.forecast_inits_utc,
        sy.forecast_step_h * 3600.0,
    )
    forecast_steps = np.round(steps_s / 3600.0).astype(np.int64)
    return WorldSpec(
        lat=_grid_axis(params.site_lat, sy.half_width_deg, sy.grid_step_deg),
        lon=_grid_axis(params.site_lon, sy.half_width_deg, sy.grid_step_deg),
        level_pa=np.array(sy.levels_hpa, dtype=np.float64) * 100.0,
        analysis_times=analysis_times,
        forecast_inits=forecast_inits,
        forecast_steps_h=forecast_steps,
        site_lat=params.site_lat,
        site_lon=params.site_lon,
    )


# ----------------------------------------------------------------------------- random fields


class _Modes:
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


def _rng(seed: int, *tags: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, *tags]))


def _hours_since_epoch(times) -> np.ndarray:
    return (
        (np.asarray(times, dtype="datetime64[h]") - np.datetime64("1970-01-01T00", "h"))
        // np.timedelta64(1, "h")
    ).astype(np.int64)


class World:
    """The truth atmosphere and its forecasts; fields are evaluated only at requested times."""

    def __init__(self, params: WorldParameters, spec: WorldSpec | None = None):
        self.params = params
        self.sy = sy = params.synthetic
        self.spec = spec = spec if spec is not None else world_spec(params)
        self.f0 = coriolis_s(spec.site_lat)
        lon2, lat2 = np.meshgrid(spec.lon, spec.lat)
        self.y_m = (R_EARTH_M * np.deg2rad(lat2 - spec.site_lat)).ravel()
        self.x_m = (
            R_EARTH_M * np.cos(np.deg2rad(spec.site_lat)) * np.deg2rad(lon2 - spec.site_lon)
        ).ravel()
        self.x_lev = np.log(P_REF_PA / spec.level_pa)
        self.t_ref_k = reference_temperature_k(spec.level_pa)
        # one continuous hourly time axis covering every analysis and forecast valid time
        last_valid = spec.forecast_inits[-1] + _hours(spec.forecast_steps_h[-1])
        first = min(spec.analysis_times[0], spec.forecast_inits[0])
        last = max(spec.analysis_times[-1], last_valid)
        self.h0 = int(_hours_since_epoch(first))
        n = int(_hours_since_epoch(last)) - self.h0 + 1
        seed = sy.seed
        self.syn = _Modes(
            _rng(seed, 1), SYNOPTIC, self.x_m, self.y_m, self.f0, sy.synoptic_wind_std_m_s
        )
        self.meso = _Modes(
            _rng(seed, 2), MESOSCALE, self.x_m, self.y_m, self.f0, sy.mesoscale_wind_std_m_s
        )
        self.err = _Modes(_rng(seed, 3), ERROR, self.x_m, self.y_m, self.f0, 1.0)
        self.a_syn = autoregressive_series(
            _rng(seed, 11), (n, SYNOPTIC.n_modes), sy.synoptic_decorrelation_h, 2
        )
        self.a_meso = autoregressive_series(
            _rng(seed, 12), (n, MESOSCALE.n_modes), sy.mesoscale_decorrelation_h, 1
        )
        airmass = autoregressive_series(_rng(seed, 13), (n, 2), AIRMASS_DECORRELATION_H, 2).real
        self.t_airmass_k = airmass[:, 0] * np.sqrt(2.0) * sy.temperature_anomaly_std_k
        self.z1000_anomaly_m = airmass[:, 1] * np.sqrt(2.0) * Z1000_ANOMALY_STD_M
        self.a_err_shared = autoregressive_series(
            _rng(seed, 14), (n, ERROR.n_modes + 1), sy.forecast_error_decorrelation_h, 2
        )
        self.leads_h = tuple(params.forecast_leads_h)

    # -- truth

    def _index(self, times) -> np.ndarray:
        idx = _hours_since_epoch(times) - self.h0
        if idx.min() < 0 or idx.max() >= len(self.a_syn):
            raise ValueError("time outside the synthetic world's span")  # programming error
        return idx

    def truth(self, times) -> dict[str, np.ndarray]:
        """u, v [m s-1], t [K], zg [m] of the truth at times (whole hours): (time, level, point)."""
        times = np.asarray(times, dtype="datetime64[ns]")
        idx = self._index(times)
        t_s = (idx + self.h0).astype(np.float64) * 3600.0
        x = self.x_lev
        doy = (times.astype("datetime64[D]") - times.astype("datetime64[Y]")).astype(int) + 1
        u0, du0 = background_jet_m_s(x, doy, self.sy)  # (time, level)
        phi = np.zeros((len(times), self.x_m.size))
        u = u0[:, :, None] + 0.0 * self.y_m
        v = np.zeros_like(u)
        t_k = (
            self.t_ref_k[None, :, None]
            - (self.f0 / R_DRY_AIR_J_KG_K) * du0[:, :, None] * self.y_m[None, None, :]
        )
        t_k = t_k + airmass_profile(x)[None, :, None] * self.t_airmass_k[idx][:, None, None]
        for modes, comp, a in (
            (self.syn, SYNOPTIC, self.a_syn),
            (self.meso, MESOSCALE, self.a_meso),
        ):
            g, gu, gv = modes.fields(a[idx] * modes.drift(t_s))
            prof, dprof = vertical_profile(comp, x)
            u = u + prof[None, :, None] * gu[:, None, :]
            v = v + prof[None, :, None] * gv[:, None, :]
            t_k = t_k + (dprof[None, :, None] / R_DRY_AIR_J_KG_K) * g[:, None, :]
            phi = phi + prof[0] * g
        # 1000 hPa height (bottom level; the profile's x may not be 0 when levels start higher)
        z_bottom = (
            Z1000_MEAN_M
            + self.z1000_anomaly_m[idx][:, None]
            + (phi - self.f0 * u0[:, :1] * self.y_m[None, :]) / G0_M_S2
        )
        zg = hypsometric_heights_m(z_bottom, np.moveaxis(t_k, 1, -1), self.spec.level_pa)
        return {"u": u, "v": v, "t": t_k, "zg": np.moveaxis(zg, -1, 1)}

    # -- forecasts

    def error_std_m_s(self, steps_h) -> np.ndarray:
        return error_std_m_s(steps_h, self.leads_h, self.sy.forecast_error_jet_m_s)

    def _own_error_coefficients(self, inits: np.ndarray) -> np.ndarray:
        """Each run's own error coefficients P_I at the spec steps, (init, step, modes + 1).

        Drawn along hourly steps for all spec runs of one calendar month at once (seeded by
        the month), so a run's error does not depend on which runs are generated with it. The
        last column is the uniform air-mass temperature error.
        """
        steps = self.spec.forecast_steps_h
        every = self.spec.forecast_inits
        if not np.isin(inits, every).all():
            raise ValueError("forecast init not in the world's spec")  # programming error
        months, every_months = inits.astype("datetime64[M]"), every.astype("datetime64[M]")
        out = np.empty((inits.size, steps.size, ERROR.n_modes + 1), dtype=np.complex128)
        for month in np.unique(months):  # one draw per calendar month
            members = every[every_months == month]
            series = autoregressive_series(
                _rng(self.sy.seed, 21, int(month.astype(np.int64))),
                (members.size, int(steps.max()) + 1, ERROR.n_modes + 1),
                self.sy.forecast_error_decorrelation_h,
                2,
            )
            want = months == month
            out[want] = series[np.searchsorted(members, inits[want])][:, steps]
        return out

    def forecast(self, inits) -> dict[str, np.ndarray]:
        """u, v, t, zg of forecasts from inits at every spec step: (init, step, level, point)."""
        inits = np.asarray(inits, dtype="datetime64[ns]")
        steps = self.spec.forecast_steps_h
        n_i, n_s = len(inits), len(steps)
        valid = (inits[:, None] + steps[None, :].astype("timedelta64[h]")).ravel()
        truth = self.truth(valid)
        vidx = self._index(valid)
        phi = self.sy.forecast_error_shared_fraction
        own = self._own_error_coefficients(inits)
        coeff = (
            np.sqrt(phi) * self.a_err_shared[vidx].reshape(n_i, n_s, -1) + np.sqrt(1.0 - phi) * own
        )
        coeff = (coeff * self.error_std_m_s(steps)[None, :, None]).reshape(n_i * n_s, -1)
        g, gu, gv = self.err.fields(coeff[:, :-1])
        t_uniform_k = coeff[:, -1].real * np.sqrt(2.0) * T_ERROR_PER_WIND_ERROR_K_S_M
        prof, dprof = vertical_profile(ERROR, self.x_lev)
        u = truth["u"] + prof[None, :, None] * gu[:, None, :]
        v = truth["v"] + prof[None, :, None] * gv[:, None, :]
        t_k = (
            truth["t"]
            + (dprof[None, :, None] / R_DRY_AIR_J_KG_K) * g[:, None, :]
            + airmass_profile(self.x_lev)[None, :, None] * t_uniform_k[:, None, None]
        )
        z_bottom = truth["zg"][:, 0, :] + prof[0] * g / G0_M_S2
        zg = np.moveaxis(
            hypsometric_heights_m(z_bottom, np.moveaxis(t_k, 1, -1), self.spec.level_pa), -1, 1
        )
        out = {"u": u, "v": v, "t": t_k, "zg": zg}
        return {k: a.reshape(n_i, n_s, *a.shape[1:]) for k, a in out.items()}

    # -- canonical datasets (docs/ARCHITECTURE.md)

    def _grid(self, arr: np.ndarray) -> np.ndarray:
        return arr.reshape(*arr.shape[:-1], self.spec.lat.size, self.spec.lon.size).astype(
            np.float32
        )

    def analysis_dataset(self, times) -> xr.Dataset:
        """Canonical analysis (time, level, lat, lon) at times."""
        f = self.truth(times)
        dims = ("time", "level", "lat", "lon")
        ds = xr.Dataset(
            {k: (dims, self._grid(f[k]), _VAR_ATTRS[k]) for k in ("u", "v", "t", "zg")},
            coords={"time": np.asarray(times, dtype="datetime64[ns]"), **self._coords()},
            attrs=self.attrs("analysis"),
        )
        return ds

    def forecast_dataset(self, inits) -> xr.Dataset:
        """Canonical forecast (init, step, level, lat, lon) from inits at every spec step."""
        f = self.forecast(inits)
        inits = np.asarray(inits, dtype="datetime64[ns]")
        steps = self.spec.forecast_steps_h.astype("timedelta64[h]").astype("timedelta64[ns]")
        dims = ("init", "step", "level", "lat", "lon")
        ds = xr.Dataset(
            {k: (dims, self._grid(f[k]), _VAR_ATTRS[k]) for k in ("u", "v", "t", "zg")},
            coords={
                "init": inits,
                "step": steps,
                "valid_time": (("init", "step"), inits[:, None] + steps[None, :]),
                **self._coords(),
            },
            attrs=self.attrs("forecast"),
        )
        return ds

    def _coords(self) -> dict:
        return {
            "level": ("level", self.spec.level_pa, {"units": "Pa", "long_name": "pressure"}),
            "lat": ("lat", self.spec.lat, {"units": "degrees_north", "standard_name": "latitude"}),
            "lon": ("lon", self.spec.lon, {"units": "degrees_east", "standard_name": "longitude"}),
        }

    def attrs(self, kind: str) -> dict:
        """Global attributes: the loud synthetic label and every generating parameter."""
        return world_attrs(self.params, kind)


_VAR_ATTRS = {
    "u": {"units": "m s-1", "standard_name": "eastward_wind", "long_name": "U component of wind"},
    "v": {"units": "m s-1", "standard_name": "northward_wind", "long_name": "V component of wind"},
    "t": {"units": "K", "standard_name": "air_temperature", "long_name": "Temperature"},
    "zg": {
        "units": "m",
        "standard_name": "geopotential_height",
        "long_name": "Geopotential height",
    },
}


def _attr_value(v):
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, tuple | list):
        return np.array(v, dtype=np.float64 if any(isinstance(a, float) for a in v) else np.int64)
    if isinstance(v, dt.date):
        return v.isoformat()
    return v


def world_attrs(params: WorldParameters, kind: str) -> dict:
    """Global attributes of a synthetic file: label, title, comment, generating parameters."""
    sy = params.synthetic
    attrs = {
        "synthetic": 1,
        "title": f"SYNTHETIC {kind} - balloon-pipeline synthetic world (not real data)",
        "comment": (
            "SYNTHETIC DATA generated by `balloon-pipeline synth` (pipeline.atmosphere.synthetic): "
            "geostrophic winds, hydrostatic temperatures and hypsometric heights of a seasonal "
            "jet with random synoptic and mesoscale perturbations; forecasts = truth + "
            "geopotential error fields growing with lead. Not observations, not a model run."
        ),
        "source": "balloon-pipeline synth",
        "synthetic_kind": kind,
        "synthetic_site": f"{params.site_name} ({params.site_lat} N, {params.site_lon} E)",
        "synthetic_error_model": (
            "E(I,V) = sigma(V-I) [sqrt(phi) S(V) + sqrt(1-phi) P_I(V)]; sigma = 250 hPa "
            "vector-wind error std, S shared by all runs valid at V, P_I per run"
        ),
    }
    for f in dataclasses.fields(sy):
        attrs[f"synthetic_{f.name}"] = _attr_value(getattr(sy, f.name))
    # the error std actually used per lead (the configured list, or the default curve)
    attrs["synthetic_forecast_leads_h"] = np.array(params.forecast_leads_h, dtype=np.int64)
    attrs["synthetic_forecast_error_jet_m_s"] = np.array(
        list(configured_errors_m_s(params).values()), dtype=np.float64
    )
    for name in (
        "T_SEA_LEVEL_K",
        "LAPSE_K_M",
        "T_TROPOPAUSE_K",
        "Z1000_MEAN_M",
        "Z1000_ANOMALY_STD_M",
        "AIRMASS_DECORRELATION_H",
        "T_ERROR_PER_WIND_ERROR_K_S_M",
    ):
        attrs[f"synthetic_{name.lower()}"] = globals()[name]
    for comp in (SYNOPTIC, MESOSCALE, ERROR):
        attrs[f"synthetic_{comp.name}_wavelength_m"] = np.array(
            [comp.wavelength_min_m, comp.wavelength_max_m]
        )
        attrs[f"synthetic_{comp.name}_drift_east_m_s"] = comp.drift_east_m_s
    return attrs


# ----------------------------------------------------------------------------- statistics


def _nearest(values: np.ndarray, x: float) -> int:
    return int(np.argmin(np.abs(values - x)))


def _vector_std(du: np.ndarray, dv: np.ndarray) -> float:
    """sqrt(var(du) + var(dv)) over all samples. [m s-1]"""
    return float(np.sqrt(np.nanvar(du) + np.nanvar(dv)))


def world_statistics(
    analysis: xr.Dataset, forecast: xr.Dataset, params: WorldParameters, level_pa: float = 25_000.0
) -> dict:
    """The world's statistics at one level (default 250 hPa) against the figures of issue 3.

    analysis, forecast: canonical datasets (at least u and v at ``level_pa``). Returns the jet
    speed at the site at launch hour (mean, 5 and 95 %) [m s-1], the vector std of the 6-hour
    analysis change before launch [m s-1], per lead the vector std of forecast - analysis at
    launch [m s-1] with the configured value, the lag-1-day autocorrelation of the wind anomaly
    at launch hour (mean of u and v, pooled over grid points), and the error correlation of the
    two shortest leads valid at the same launch.
    """
    a = analysis[["u", "v"]].sel(level=level_pa)
    f = forecast[["u", "v"]].sel(level=level_pa)
    days = np.intersect1d(params.days, a["time"].values)
    at = a.sel(time=days).load()
    i, j = _nearest(a["lat"].values, params.site_lat), _nearest(a["lon"].values, params.site_lon)
    speed = np.hypot(at["u"].values[:, i, j], at["v"].values[:, i, j])
    out: dict[str, Any] = {
        "n_days": int(days.size),
        "jet_speed_mean_m_s": float(speed.mean()),
        "jet_speed_p5_m_s": float(np.percentile(speed, 5)),
        "jet_speed_p95_m_s": float(np.percentile(speed, 95)),
    }
    before = days - np.timedelta64(params.sounding_lead_h, "h")
    ok = np.isin(before, a["time"].values)
    ab = a.sel(time=before[ok]).load()
    out["change_6h_m_s"] = _vector_std(
        at["u"].values[ok] - ab["u"].values, at["v"].values[ok] - ab["v"].values
    )
    configured = configured_errors_m_s(params)
    errors, err_fields = {}, {}
    for lead in sorted(params.forecast_leads_h):
        inits = days - np.timedelta64(lead, "h")
        have = np.isin(inits, f["init"].values)
        step = np.timedelta64(lead, "h").astype("timedelta64[ns]")
        if not have.any() or step not in f["step"].values:
            continue
        fc = f.sel(init=inits[have], step=step).load()
        du = fc["u"].values - at["u"].values[have]
        dv = fc["v"].values - at["v"].values[have]
        errors[lead] = {"std_m_s": _vector_std(du, dv), "configured_m_s": configured[lead]}
        err_fields[lead] = (have, du, dv)
    out["error_by_lead"] = errors
    if len(err_fields) >= 2:
        l1, l2 = sorted(err_fields)[:2]
        h1, u1, v1 = err_fields[l1]
        h2, u2, v2 = err_fields[l2]
        both = h1 & h2
        e1 = np.concatenate([u1[both[h1]].ravel(), v1[both[h1]].ravel()])
        e2 = np.concatenate([u2[both[h2]].ravel(), v2[both[h2]].ravel()])
        out["error_correlation"] = {"leads_h": [l1, l2], "r": float(np.corrcoef(e1, e2)[0, 1])}
    consecutive = (days[1:] - days[:-1]) == np.timedelta64(1, "D")
    r = []
    for name in ("u", "v"):
        x = at[name].values
        x = x - x.mean(axis=0)
        x0, x1 = x[:-1][consecutive], x[1:][consecutive]
        r.append(float(np.sum(x0 * x1) / np.sqrt(np.sum(x0 * x0) * np.sum(x1 * x1))))
    out["lag1_day_autocorrelation"] = float(np.mean(r))
    return out


def format_statistics(stats: dict) -> str:
    """A short table of world_statistics against the targets of issue 3."""
    lines = [
        f"{SYNTHETIC_WORLD} statistics at 250 hPa ({stats['n_days']} launch days)",
        f"{'quantity':<44}{'world':>10}  target",
        f"{'jet speed at the site, mean [m/s]':<44}{stats['jet_speed_mean_m_s']:>10.1f}  30-50",
        f"{'jet speed 5-95 % [m/s]':<44}"
        f"{stats['jet_speed_p5_m_s']:>5.0f}-{stats['jet_speed_p95_m_s']:<4.0f}",
        f"{'6-h analysis change, vector std [m/s]':<44}{stats['change_6h_m_s']:>10.2f}"
        "  > fc-6 error",
    ]
    for lead, e in sorted(stats["error_by_lead"].items()):
        lines.append(
            f"{f'{lead_source(lead)} - analysis, vector std [m/s]':<44}{e['std_m_s']:>10.2f}"
            f"  {e['configured_m_s']:.2f} +-15 %"
        )
    if "error_correlation" in stats:
        c = stats["error_correlation"]
        lines.append(
            f"{'error correlation {} / {}'.format(*map(lead_source, c['leads_h'])):<44}"
            f"{c['r']:>10.2f}  (shared fraction)"
        )
    lines.append(
        f"{'lag-1-day autocorrelation of the anomaly':<44}"
        f"{stats['lag1_day_autocorrelation']:>10.2f}  0.3-0.8"
    )
    return "\n".join(lines)
