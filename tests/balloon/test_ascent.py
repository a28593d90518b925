"""Ascent models (pipeline.balloon.ascent): Morani Eq. 9 by hand, t_h, ceiling, Eq. 11 scaling;
the thermal model against the steady one (isothermal) and against physical bounds."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from scipy.integrate import quad

from pipeline.atmosphere.standard import us76
from pipeline.balloon.ascent import (
    average_free_lift,
    reference_profile,
    scale_factor,
    steady_rate_of_climb_m_s,
    thermal_ascent,
)
from pipeline.config import load_config
from pipeline.report import Reporter
from pipeline.stages import build_db
from tests.conftest import TEST_BALLOON, tiny_config

# the module's fixtures build one world: its tests stay on one xdist worker (make test)
pytestmark = pytest.mark.xdist_group("ascent")

ROOT = Path(__file__).resolve().parents[2]
SIGMA_HE = 28.9644 / 4.0026

BALLOON = TEST_BALLOON

# U.S. Standard Atmosphere 1976 tables at geometric altitude: T [K], p [Pa], rho [kg m-3].
US76_TABLE = {
    0.0: (288.150, 101325.0, 1.2250),
    11000.0: (216.774, 22699.9, 0.36480),
    20000.0: (216.650, 5529.3, 0.088910),
}


def test_steady_rate_of_climb_is_eq_9_by_hand():
    """V_z = sqrt(2 (M_gr + M_bal) g L / (rho C_D A_D)), helium, sphere of the gas-law volume."""
    sigma = 28.9644 / 4.0026
    m_gas = 1.12 * 3300.0 / (sigma - 1.0)  # Eq. 20, f = 1 + F_L
    for z, (t_k, p_pa, rho) in US76_TABLE.items():
        volume = m_gas * 8.314462618 * t_k / (p_pa * 0.0040026)
        area = np.pi * (3.0 * volume / (4.0 * np.pi)) ** (2.0 / 3.0)
        expected = np.sqrt(2.0 * 3300.0 * 9.80665 * 0.12 / (rho * 0.3 * area))
        vz, vol = steady_rate_of_climb_m_s(np.array([z]), BALLOON, 0.12)
        assert vol[0] == pytest.approx(volume, rel=2e-4)
        assert vz[0] == pytest.approx(expected, rel=2e-4)


def test_gas_temperature_ratio_enters_the_average_free_lift():
    """L = mu (sigma / tau - 1) - 1 with mu = (1 + F_L)/(sigma - 1); tau = 1 gives L = F_L."""
    sigma = 28.9644 / 4.0026
    assert average_free_lift(0.12, BALLOON) == pytest.approx(0.12, rel=1e-12)
    warm = dataclasses.replace(BALLOON, gas_temperature_ratio=0.97)
    mu = 1.12 / (sigma - 1)
    assert average_free_lift(0.12, warm) == pytest.approx(mu * (sigma / 0.97 - 1) - 1, rel=1e-12)


def test_t_h_is_the_integral_of_inverse_rate_of_climb():
    grid = np.arange(250.0, 25001.0, 250.0)
    prof = reference_profile(BALLOON, grid)
    for z in (250.0, 11000.0, 25000.0):
        expected, _err = quad(
            lambda h: 1.0 / steady_rate_of_climb_m_s(np.array([h]), BALLOON, 0.12)[0][0],
            0.0,
            z,
            limit=200,
            points=[11019.0, 20063.0],
        )
        assert prof.t_h_s[grid == z][0] == pytest.approx(expected, rel=1e-5)
    assert np.all(np.diff(prof.t_h_s) > 0)
    site = reference_profile(BALLOON, grid[grid > 1000], site_altitude_m=1000.0)
    assert site.t_h_s[0] == pytest.approx(
        prof.t_h_s[grid == 1250.0][0] - prof.t_h_s[grid == 1000.0][0], rel=1e-4
    )


def test_ceiling_where_the_envelope_is_full():
    small = dataclasses.replace(BALLOON, volume_max_m3=60000.0)
    grid = np.arange(250.0, 25001.0, 250.0)
    prof = reference_profile(small, grid)
    below = grid < prof.ceiling_m
    assert 10000 < prof.ceiling_m < 25000
    _vz, vol = steady_rate_of_climb_m_s(np.array([prof.ceiling_m]), small, 0.12)
    assert vol[0] == pytest.approx(60000.0, rel=1e-3)
    assert np.isfinite(prof.t_h_s[below]).all() and np.isnan(prof.t_h_s[~below]).all()
    assert (prof.rate_of_climb_m_s[~below] == 0).all() and (prof.rate_of_climb_m_s[below] > 0).all()


def test_scale_factor_eq_11():
    """k = sqrt(L / L_hat); at tau = 1, L = F_L; t_h for F_L is t_h_hat / k."""
    k = scale_factor(np.array([0.06, 0.12, 0.24]), 0.12, BALLOON)
    np.testing.assert_allclose(k, np.sqrt([0.5, 1.0, 2.0]), rtol=1e-12)
    warm = dataclasses.replace(BALLOON, gas_temperature_ratio=0.95)
    k_w = scale_factor(0.24, 0.12, warm)
    assert k_w**2 == pytest.approx(average_free_lift(0.24, warm) / average_free_lift(0.12, warm))
    # Eq. 10: V_z / sqrt(L) = a(h) is the same for every free lift up to the A_D(M_gas) change
    z = np.array([5000.0, 15000.0])
    v_hat = steady_rate_of_climb_m_s(z, BALLOON, 0.12)[0]
    v_2 = steady_rate_of_climb_m_s(z, BALLOON, 0.24)[0]
    np.testing.assert_allclose(v_2 / v_hat, k[2] * (1.24 / 1.12) ** (-1 / 3), rtol=1e-9)


@pytest.fixture(scope="module")
def isothermal():
    return thermal_ascent(BALLOON, 25_000.0, isothermal=True)


@pytest.fixture(scope="module")
def thermal():
    return thermal_ascent(BALLOON, 25_000.0)


@pytest.mark.parametrize("gas_temperature_ratio", [1.0, 0.97])
def test_isothermal_thermal_model_is_the_steady_model(gas_temperature_ratio, isothermal):
    """Gas held at T_a / tau_bar: the force balance at terminal speed is Eq. (9)."""
    b = dataclasses.replace(BALLOON, gas_temperature_ratio=gas_temperature_ratio)
    run = (
        isothermal if gas_temperature_ratio == 1.0 else thermal_ascent(b, 25_000.0, isothermal=True)
    )
    z = np.array([1000.0, 5000.0, 11000.0, 15000.0, 20000.0, 25000.0])
    steady = steady_rate_of_climb_m_s(z, b, b.reference_free_lift)[0]
    rate = np.interp(z, run.altitude_m, run.rate_of_climb_m_s)
    np.testing.assert_allclose(rate, steady, rtol=1e-2)  # measured 0.1-0.5 % (dv/dt, added mass)
    grid = np.arange(250.0, 25001.0, 250.0)
    t_steady = reference_profile(b, grid).t_h_s
    t_iso = np.interp(grid, run.altitude_m, run.t_s)
    # from rest: the acceleration costs a few tau_v = (M + m_g + rho V / 2) / (rho C_D A v) ~ 5 s
    assert np.all(np.abs(t_iso - t_steady) < 20.0)
    assert np.all(np.abs(t_iso / t_steady - 1)[grid >= 5000] < 0.02)
    assert np.all(run.gas_temperature_k == run.air_temperature_k / gas_temperature_ratio)


def test_isothermal_ceiling_and_float():
    """Envelope full where the gas law gives volume_max_m3 (as steady); venting, then the apex just
    above the float altitude rho = M / (V_max (1 - 1/sigma))."""
    small = dataclasses.replace(BALLOON, volume_max_m3=60_000.0)
    run = thermal_ascent(small, 30_000.0, isothermal=True)
    steady = reference_profile(small, np.arange(250.0, 25001.0, 250.0))
    assert run.ceiling_m == pytest.approx(steady.ceiling_m, abs=1.0)
    z = np.linspace(15_000.0, 30_000.0, 15_001)
    rho_float = 3300.0 / (60_000.0 * (1.0 - 1.0 / SIGMA_HE))
    z_float = np.interp(-rho_float, -us76(z)[2], z)
    assert z_float < run.altitude_m.max() < z_float + 500.0
    assert run.rate_of_climb_m_s[-1] <= 0.0 < run.rate_of_climb_m_s[-2]
    _t, p_top, _rho = us76(run.altitude_m[-1])
    vented = 60_000.0 * p_top * 4.0026e-3 / (8.314462618 * run.gas_temperature_k[-1])
    assert run.gas_mass_kg[-1] == pytest.approx(vented, rel=1e-9)
    assert run.gas_mass_kg[-1] < run.gas_mass_kg[0]


def test_thermal_helium_supercools_within_physical_bounds(thermal, isothermal):
    """Helium cools at g M_a / c_p,mol = 13.7 K/km, air at 6.5: the gas lags below the air."""
    dt_gas = thermal.gas_temperature_k - thermal.air_temperature_k
    assert np.all(dt_gas[1:] < 0) and np.all(thermal.rate_of_climb_m_s[1:] > 0)
    # 1 km in ~130 s << m_g c_p / (CH A) ~ 1000 s: nearly the dry adiabat T0 (p / p0)^(R / c_p)
    t_a, p_a, _rho = us76(1000.0)
    t_0, p_0, _rho0 = us76(0.0)
    adiabatic_k = t_a - t_0 * (p_a / p_0) ** 0.4
    supercooling_k = -np.interp(1000.0, thermal.altitude_m, dt_gas)
    assert 0.8 * adiabatic_k < supercooling_k < adiabatic_k
    # self-limiting: colder gas, less lift, slower climb, less expansion cooling; never below
    # the gas temperature of zero static lift, T_g / T_a = (1 + mu) / (sigma mu)
    mu = 1.12 / (SIGMA_HE - 1.0)
    ratio = thermal.gas_temperature_k / thermal.air_temperature_k
    assert ratio.min() > (1.0 + mu) / (SIGMA_HE * mu) - 2e-3
    z = np.arange(500.0, 25_000.0, 500.0)
    rate = np.interp(z, thermal.altitude_m, thermal.rate_of_climb_m_s)
    assert np.all(rate < np.interp(z, isothermal.altitude_m, isothermal.rate_of_climb_m_s))
    # the film (cooled by its infrared loss from the start) sits between gas and air once the
    # gas has lagged a little
    lagged = thermal.altitude_m > 500.0
    assert np.all(thermal.film_temperature_k[lagged] > thermal.gas_temperature_k[lagged])
    assert np.all(thermal.film_temperature_k[1:] < thermal.air_temperature_k[1:])


def test_thermal_time_step_converged(thermal):
    """RK4 with 4 s against 2 s: t_h at 10 km to 1e-6."""
    fine = thermal_ascent(BALLOON, 10_100.0, time_step_s=2.0)
    t_fine = np.interp(10_000.0, fine.altitude_m, fine.t_s)
    assert np.interp(10_000.0, thermal.altitude_m, thermal.t_s) == pytest.approx(t_fine, rel=1e-6)


def test_thermal_reference_profile_on_the_grid(thermal):
    b = dataclasses.replace(BALLOON, model="thermal")
    grid = np.arange(250.0, 25001.0, 250.0)
    prof = reference_profile(b, grid)
    np.testing.assert_allclose(prof.t_h_s, np.interp(grid, thermal.altitude_m, thermal.t_s))
    assert np.all(np.diff(prof.t_h_s) > 0) and prof.ceiling_m == np.inf
    small = dataclasses.replace(b, volume_max_m3=60_000.0)
    capped = reference_profile(small, grid)
    above = grid > capped.ceiling_m + 1000.0
    assert np.isnan(capped.t_h_s[above]).all() and (capped.rate_of_climb_m_s[above] == 0).all()
    site = reference_profile(small, grid[grid > 1000.0], site_altitude_m=1000.0)
    assert np.isfinite(site.t_h_s[0]) and site.t_h_s[0] < prof.t_h_s[grid == 1250.0][0]


def test_thermal_without_lift_is_a_value_error():
    with pytest.raises(ValueError, match="free lift -0.1 does not lift"):
        thermal_ascent(BALLOON, 5000.0, free_lift=-0.1)


def _tiny_config(tmp_path: Path, model: str) -> Path:
    """configs/tiny.toml with the model and a 10 km top (target 8-9 km), output in
    tmp_path / model / out."""
    return tiny_config(
        tmp_path / model / f"{model}.toml",
        balloon={"model": model},
        stats={"altitude_top_m": 10000.0},
        target={"altitude_min_m": 8000.0, "altitude_max_m": 9000.0},
    )


def test_build_db_with_the_thermal_model_on_the_tiny_world(tmp_path):
    """Same days, every source; the supercooled helium climbs slower, so the balloon drifts longer.

    The top is 10 km: the thermal tiny balloon needs ~6.9 h to 25 km, past the 3 h of analyses
    the tiny world holds after each launch.
    """
    out = {}
    for model in ("steady", "thermal"):
        cfg = load_config(_tiny_config(tmp_path, model))
        build_db.run(cfg, Reporter(-1))
        out[model] = xr.load_dataset(cfg.out_dir / build_db.TRAJECTORIES_NAME)
    steady, thermal = out["steady"], out["thermal"]
    cfg = load_config(_tiny_config(tmp_path, "thermal"))
    profile = reference_profile(cfg.balloon, thermal["altitude"].values, cfg.site.altitude_m)
    np.testing.assert_allclose(thermal["t_h"].values, profile.t_h_s)
    assert (thermal["day"].values == steady["day"].values).all() and thermal.sizes["day"] == 25
    assert np.isfinite(thermal["lat"].values).all() and np.isfinite(thermal["lon"].values).all()
    assert np.all(thermal["t_h"].values > steady["t_h"].values)
    drift = {
        k: np.hypot(
            ds["lat"] - cfg.site.lat, (ds["lon"] - cfg.site.lon) * np.cos(np.radians(cfg.site.lat))
        ).values
        for k, ds in out.items()
    }
    low = thermal["altitude"].values <= 1000.0  # t_h within 15 % of steady below 1 km
    ratio = drift["thermal"][..., low] / drift["steady"][..., low]
    assert np.median(ratio) == pytest.approx(
        np.median(thermal["t_h"].values[low] / steady["t_h"].values[low]), rel=0.1
    )
    assert not np.allclose(thermal["lat"].values, steady["lat"].values)
