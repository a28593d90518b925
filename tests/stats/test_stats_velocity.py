"""Velocity errors, Eq. (1) of Morani et al. (2009): actual minus predicted, R_e at the predicted
latitude; Eqs. (5)-(7): the error is the 1/V_z-weighted mean wind difference, whatever k."""

import numpy as np
import pytest

from pipeline.constants import R_EARTH_M
from pipeline.stats.velocity import east_radius_m, velocity_errors

LAT0, LON0 = 39.93, 9.70


def uniform_wind_position(u_m_s, v_m_s, t_h_s, lat0=LAT0, lon0=LON0):
    """Position after t_h under a uniform wind, small-area form of Eq. (1). [deg]"""
    lat = lat0 + np.rad2deg(v_m_s * t_h_s / R_EARTH_M)
    lon = lon0 + np.rad2deg(u_m_s * t_h_s / east_radius_m(lat0))
    return lat, lon


def test_uniform_east_offset_gives_minus_offset():
    t_h = np.linspace(50.0, 5000.0, 100)
    u_act, du = 23.0, np.array([[-4.0], [0.5], [7.25]])  # three forecasts, one offset each
    lat_a, lon_a = uniform_wind_position(u_act, 0.0, t_h)
    lat_p, lon_p = uniform_wind_position(u_act + du, 0.0, t_h)
    e_east, e_north = velocity_errors(lat_p, lon_p, lat_a, lon_a, t_h)
    np.testing.assert_allclose(e_east, np.broadcast_to(-du, e_east.shape), rtol=1e-9)
    np.testing.assert_allclose(e_north, 0.0, atol=1e-12)


def test_uniform_north_offset_gives_minus_offset():
    t_h = np.linspace(50.0, 5000.0, 100)
    lat_a, lon_a = uniform_wind_position(10.0, 5.0, t_h)
    lat_p, lon_p = uniform_wind_position(10.0, 5.0 + 3.0, t_h)
    e_east, e_north = velocity_errors(lat_p, lon_p, lat_a, lon_a, t_h)
    np.testing.assert_allclose(e_north, -3.0, rtol=1e-9)
    np.testing.assert_allclose(e_east, 0.0, atol=1e-12)


def test_east_radius_is_taken_at_the_predicted_latitude():
    # predicted at 60 N, actual 0.1 deg east and 0.2 deg north after 1000 s
    e_east, e_north = velocity_errors(60.0, 10.0, 60.2, 10.1, 1000.0)
    assert e_east == pytest.approx(R_EARTH_M * 0.5 * np.deg2rad(0.1) / 1000.0, rel=1e-12)
    assert e_north == pytest.approx(R_EARTH_M * np.deg2rad(0.2) / 1000.0, rel=1e-12)


def test_nan_and_launch_point_give_nan():
    e_east, e_north = velocity_errors(
        [40.0, np.nan, 40.0],
        [10.0, 10.0, 10.0],
        [40.1, 40.1, 40.1],
        [10.1, 10.1, 10.1],
        [0.0, 100.0, 100.0],
    )
    assert np.isnan(e_east[:2]).all() and np.isnan(e_north[:2]).all()
    assert np.isfinite(e_east[2]) and np.isfinite(e_north[2])


def test_error_is_weighted_mean_wind_difference_independent_of_climb_scale():
    """Eqs. (5)-(7): integrating u(z)/V_z in altitude, e_east(h) equals the 1/V_z-weighted
    mean of u_act - u_pred below h, and scaling V_z by k changes the positions, not e."""
    dz = 250.0
    z = np.arange(dz, 25000.0 + dz / 2, dz)
    vz_ref = 5.0 + 2.0 * np.sin(z / 4000.0)  # a reference climb profile [m/s]
    u_act = 10.0 + 30.0 * np.exp(-(((z - 11000.0) / 3000.0) ** 2))
    u_pred = u_act + 4.0 * np.cos(z / 3000.0)
    expected = np.cumsum((u_act - u_pred) / vz_ref) / np.cumsum(1.0 / vz_ref)
    for k in (0.7, 1.0, 1.6):
        dt = dz / (k * vz_ref)
        t_h = np.cumsum(dt)
        lon_a = LON0 + np.rad2deg(np.cumsum(u_act * dt) / east_radius_m(LAT0))
        lon_p = LON0 + np.rad2deg(np.cumsum(u_pred * dt) / east_radius_m(LAT0))
        e_east, _ = velocity_errors(LAT0, lon_p, LAT0, lon_a, t_h)
        np.testing.assert_allclose(e_east, expected, rtol=1e-9, atol=1e-12)
