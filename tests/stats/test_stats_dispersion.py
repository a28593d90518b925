"""Dispersion ellipses, Eq. (12) of Morani et al. (2009): k(p) = sqrt(-2 ln(1 - p)), coverage
of seeded 2-D Gaussian samples, semi-axes in degrees and metres, bias-corrected centre."""

import numpy as np
import pytest

from pipeline.constants import R_EARTH_M
from pipeline.stats.dispersion import (
    dispersion_ellipse,
    ellipse_polygon,
    inside_ellipse,
    inside_error_ellipse,
    k_for_level,
)
from pipeline.stats.velocity import east_radius_m

LAT_P, LON_P, T_H = 40.1, 10.9, 4000.0
SIG_E, SIG_N = 4.0, 1.5  # velocity-error stds [m/s]


def actual_positions(e_east, e_north):
    """Actual positions of a prediction at (LAT_P, LON_P) with these velocity errors (Eq. 1)."""
    lat = LAT_P + np.rad2deg(e_north * T_H / R_EARTH_M)
    lon = LON_P + np.rad2deg(e_east * T_H / east_radius_m(LAT_P))
    return lat, lon


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(20070224)
    return rng.normal(0.0, SIG_E, 1_000_000), rng.normal(0.0, SIG_N, 1_000_000)


def test_paper_k():
    assert k_for_level(0.9973) == pytest.approx(3.4393, abs=1e-4)
    assert k_for_level(0.5) == pytest.approx(np.sqrt(2 * np.log(2)), rel=1e-12)
    with pytest.raises(ValueError):
        k_for_level(1.0)


@pytest.mark.parametrize("level, tol", [(0.9973, 0.0002), (0.9, 0.0012), (0.5, 0.002)])
def test_coverage_of_gaussian_samples(samples, level, tol):
    """10^6 samples: inside fraction = level within ~4 binomial standard errors."""
    lat, lon = actual_positions(*samples)
    ell = dispersion_ellipse(LAT_P, LON_P, T_H, SIG_E, SIG_N, level=level)
    frac = inside_ellipse(lat, lon, ell).mean()
    assert frac == pytest.approx(level, abs=tol)
    # the same test in velocity-error space
    frac_v = inside_error_ellipse(*samples, SIG_E, SIG_N, ell.k).mean()
    assert frac_v == pytest.approx(frac, abs=2e-6)


def test_semi_axes_in_degrees_and_metres():
    ell = dispersion_ellipse([LAT_P, 60.0], [LON_P, 10.0], T_H, SIG_E, SIG_N)
    assert ell.k == pytest.approx(3.4393, abs=1e-4) and not ell.bias_corrected
    np.testing.assert_allclose(ell.semi_east_m, ell.k * SIG_E * T_H)
    np.testing.assert_allclose(ell.semi_north_m, ell.k * SIG_N * T_H)
    np.testing.assert_allclose(ell.semi_lat_deg, np.rad2deg(ell.k * SIG_N * T_H / R_EARTH_M))
    # at 60 N a degree of longitude is half as long: twice the degrees
    assert ell.semi_lon_deg[1] / ell.semi_lon_deg[0] == pytest.approx(
        np.cos(np.deg2rad(LAT_P)) / 0.5, rel=1e-12
    )
    np.testing.assert_allclose(ell.centre_lat_deg, [LAT_P, 60.0])


def test_bias_corrected_centre_restores_coverage(samples):
    mean_e, mean_n = 2.0, -1.0
    lat, lon = actual_positions(samples[0] + mean_e, samples[1] + mean_n)
    plain = dispersion_ellipse(LAT_P, LON_P, T_H, SIG_E, SIG_N, level=0.9)
    corr = dispersion_ellipse(
        LAT_P,
        LON_P,
        T_H,
        SIG_E,
        SIG_N,
        level=0.9,
        mean_east_m_s=mean_e,
        mean_north_m_s=mean_n,
        bias_corrected=True,
    )
    assert corr.bias_corrected
    assert corr.centre_lon_deg == pytest.approx(
        LON_P + np.rad2deg(mean_e * T_H / east_radius_m(LAT_P)), rel=1e-12
    )
    assert inside_ellipse(lat, lon, plain).mean() < 0.85
    assert inside_ellipse(lat, lon, corr).mean() == pytest.approx(0.9, abs=0.0012)
    with pytest.raises(ValueError):
        dispersion_ellipse(LAT_P, LON_P, T_H, SIG_E, SIG_N, bias_corrected=True)


def test_polygon_lies_on_the_ellipse():
    ell = dispersion_ellipse(
        np.array([LAT_P, 41.0]), np.array([LON_P, 9.0]), np.array([T_H, 2000.0]), SIG_E, SIG_N
    )
    lat, lon = ellipse_polygon(ell, n_points=37)
    assert lat.shape == (2, 37)
    assert lat[0, 0] == lat[0, -1] and lon[0, 0] == lon[0, -1]  # closed
    c_lat, c_lon = ell.centre_lat_deg[:, None], ell.centre_lon_deg[:, None]
    shrunk = (c_lat + 0.999 * (lat - c_lat), c_lon + 0.999 * (lon - c_lon))
    grown = (c_lat + 1.001 * (lat - c_lat), c_lon + 1.001 * (lon - c_lon))
    sub = dispersion_ellipse(
        ell.centre_lat_deg[:, None],
        ell.centre_lon_deg[:, None],
        np.array([T_H, 2000.0])[:, None],
        SIG_E,
        SIG_N,
    )
    assert inside_ellipse(*shrunk, sub).all()
    assert not inside_ellipse(*grown, sub).any()


def test_nan_and_zero_spread_are_outside():
    ell = dispersion_ellipse(LAT_P, LON_P, T_H, 0.0, SIG_N)
    assert not inside_ellipse(LAT_P + 0.01, LON_P + 0.01, ell)
    assert inside_ellipse(LAT_P + 0.01, LON_P, ell)  # on the zero-width axis
    assert not inside_ellipse(np.nan, LON_P, dispersion_ellipse(LAT_P, LON_P, T_H, 1, 1))
