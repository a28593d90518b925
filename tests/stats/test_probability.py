"""Eqs. 14-18: analytic P_good and P_hat, against hand values and the Monte Carlo cross-check."""

import numpy as np
import pytest
from scipy.special import ndtr
from scipy.stats import norm

from pipeline.constants import R_EARTH_M
from pipeline.stats.probability import (
    band_altitudes,
    bisect_crossing,
    minimize_bounded,
    p_good,
    p_good_monte_carlo,
    p_hat,
    p_hat_monte_carlo,
)

ONE = np.array([[39.6, 40.4, 10.6, 11.6]])
TWO = np.array([[39.6, 40.0, 10.6, 11.2], [40.0, 40.5, 11.2, 11.8]])  # touching, not overlapping


def numpy_p_good(lat, lon, t_h, me, se, mn, sn, zones):
    """Eqs. 14-16 with numpy and scipy, array by array: the reference of the kernel."""
    lat, lon, t_h, me, se, mn, sn = np.broadcast_arrays(lat, lon, t_h, me, se, mn, sn)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv_t = np.where(t_h > 0, 1.0 / t_h, np.nan)[..., None]
        r_e = (R_EARTH_M * np.cos(np.deg2rad(lat)))[..., None]
        centre, half = 0.5 * (zones[:, 2] + zones[:, 3]), 0.5 * (zones[:, 3] - zones[:, 2])
        d = (centre - lon[..., None] + 180.0) % 360.0 - 180.0
        deg = np.pi / 180.0
        east = (r_e * (d - half) * deg * inv_t, r_e * (d + half) * deg * inv_t)
        north = tuple(R_EARTH_M * (zones[:, k] - lat[..., None]) * deg * inv_t for k in (0, 1))

        def interval(lo, hi, mean, std):
            mean, std = mean[..., None], std[..., None]
            spread = ndtr((hi - mean) / std) - ndtr((lo - mean) / std)
            point = np.where(
                np.isnan(lo) | np.isnan(hi) | np.isnan(mean), np.nan, (lo <= mean) & (mean <= hi)
            )
            return np.where(std > 0, spread, np.where(std == 0, point, np.nan))

        p = interval(*east, me, se) * interval(*north, mn, sn)
    total = p[..., 0]
    for z in range(1, p.shape[-1]):
        total = total + p[..., z]
    return np.clip(total, 0.0, 1.0)


@pytest.mark.parametrize("n_zones", [1, 2, 3, 5])
def test_compiled_p_good_is_the_numpy_formula_to_the_bit(n_zones):
    """The kernel's values equal Eqs. 14-16 evaluated with numpy and scipy exactly: positions
    across the date line, t_h <= 0, NaN positions and statistics, std 0 (a point mass)."""
    rng = np.random.default_rng(n_zones)
    shape = (40, 6, 25)
    lat = rng.uniform(39.0, 41.5, shape)
    lon = rng.uniform(9.0, 13.0, shape) + 360.0 * rng.integers(-1, 2, shape)  # wrapped
    lat[rng.random(shape) < 0.03] = np.nan
    t_h = rng.uniform(-200.0, 8000.0, shape)
    me, mn = rng.normal(0.0, 2.0, shape[1:]), rng.normal(0.0, 2.0, shape[1:])
    se, sn = rng.uniform(0.0, 8.0, shape[1:]), rng.uniform(0.0, 8.0, shape[1:])
    se[se < 0.8], sn[rng.random(sn.shape) < 0.05] = 0.0, np.nan
    lat_min, lon_min = rng.uniform(39.0, 41.0, n_zones), rng.uniform(9.0, 12.0, n_zones)
    zones = np.stack(
        [lat_min, lat_min + rng.uniform(0.05, 1.0, n_zones), lon_min, lon_min + 0.4], axis=-1
    )
    got = p_good(lat, lon, t_h, me, se, mn, sn, zones)
    want = numpy_p_good(lat, lon, t_h, me, se, mn, sn, zones)
    np.testing.assert_array_equal(got, want)  # NaN where NaN, every other value to the bit
    assert 0.05 < np.isnan(want).mean() < 0.5  # cases of every kind
    assert ((want > 0.01) & (want < 1.0)).mean() > 0.1 and (want == 0.0).any()


def test_p_good_by_hand_with_means():
    t_h, me, se, mn, sn = 5000.0, 2.0, 6.0, -1.0, 4.0
    got = p_good(40.0, 11.0, t_h, me, se, mn, sn, ONE)
    r_e = R_EARTH_M * np.cos(np.deg2rad(40.0))
    de = np.array([-0.4, 0.6]) * np.pi / 180 * r_e / t_h
    dn = np.array([-0.4, 0.4]) * np.pi / 180 * R_EARTH_M / t_h
    p_east = norm.cdf(de[1], me, se) - norm.cdf(de[0], me, se)
    p_north = norm.cdf(dn[1], mn, sn) - norm.cdf(dn[0], mn, sn)
    assert got == pytest.approx(p_east * p_north, rel=1e-12)
    assert 0.2 < got < 0.9  # a value that tests something


def test_zero_std_is_a_point_mass():
    inside = p_good(40.0, 11.0, 4000.0, 0.0, 0.0, 0.0, 0.0, ONE)
    outside = p_good(40.0, 12.0, 4000.0, 0.0, 0.0, 0.0, 0.0, ONE)
    assert inside == 1.0 and outside == 0.0


@pytest.mark.parametrize("zones", [ONE, TWO], ids=["one-rectangle", "two-rectangles"])
def test_analytic_equals_monte_carlo(zones):
    # several altitudes: positions, times and statistics as along an ascent
    lat = np.array([39.95, 40.05, 40.2, 40.1, 39.7])
    lon = np.array([10.9, 11.1, 11.3, 11.5, 11.0])
    t_h = np.array([3000.0, 4000.0, 5000.0, 6000.0, 7000.0])
    me, se = np.array([0.5, 1.0, -1.0, 2.0, 0.0]), np.array([12.0, 10.0, 8.0, 6.0, 5.0])
    mn, sn = np.array([-0.5, 0.0, 1.0, -1.0, 0.5]), np.array([10.0, 9.0, 7.0, 5.0, 4.0])
    analytic = p_good(lat, lon, t_h, me, se, mn, sn, zones)
    mc = p_good_monte_carlo(lat, lon, t_h, me, se, mn, sn, zones, n_samples=100_000, seed=1)
    assert np.all((analytic > 0.05) & (analytic < 0.95))
    np.testing.assert_allclose(analytic, mc, atol=0.005)


def test_two_rectangles_sum_exclusive_events():
    lat, lon, args = 40.0, 11.2, (4000.0, 0.0, 5.0, 0.0, 5.0)
    total = p_good(lat, lon, *args, TWO)
    parts = [p_good(lat, lon, *args, TWO[i : i + 1]) for i in range(2)]
    assert total == pytest.approx(sum(parts))


def test_p_hat_includes_band_edges_between_grid_points():
    alt = np.array([18000.0, 19000.0, 20000.0, 21000.0, 22000.0])
    band, i0, i1, w = band_altitudes(alt, 19500.0, 20500.0)
    np.testing.assert_allclose(band, [19500.0, 20000.0, 20500.0])
    # trajectory centred on the zone at 19.5 km (interpolated), drifting east above
    lon = np.array([10.1, 10.6, 11.6, 12.6, 13.1])
    lat = np.full(5, 40.0)
    t_h = np.linspace(3000.0, 7000.0, 5)
    stats = (0.0, 3.0, 0.0, 3.0)
    got, h_best = p_hat(lat, lon, t_h, *stats, ONE, alt, 19500.0, 20500.0, return_altitude=True)
    at_edge = p_good(40.0, 11.1, 4500.0, *stats, ONE)
    assert h_best == 19500.0
    assert got == pytest.approx(at_edge)
    assert got > p_good(lat, lon, t_h, *stats, ONE)[2]


def test_leading_dims_and_missing_altitudes():
    alt = np.array([19000.0, 20000.0, 21000.0])
    lat = np.full((2, 3, 3), 40.0)
    lon = np.linspace(10.0, 12.5, 9).reshape(1, 3, 3).repeat(2, axis=0)
    lon[1, 0, :] = np.nan  # left the data before the band
    lat[1, 0, :] = np.nan
    std = np.array([3.0, 4.0, 5.0])
    got = p_hat(lat, lon, 5000.0, 0.0, std, 0.0, std, ONE, alt, 19000.0, 21000.0)
    assert got.shape == (2, 3)
    assert np.isnan(got[1, 0])  # missing data: unknown, not 0 (a "stop")
    np.testing.assert_allclose(got[0, 1:], got[1, 1:])
    one = p_hat(lat[0, 2], lon[0, 2], 5000.0, 0.0, std, 0.0, std, ONE, alt, 19000.0, 21000.0)
    assert got[0, 2] == pytest.approx(one)


def test_missing_data_in_the_band_is_unknown_but_a_ceiling_is_zero():
    """Issue 14 item 1: P_hat is NaN when the trajectory left the data or the statistics are
    NaN at any altitude of [h1, h2]; an altitude above the balloon's ceiling (t_h NaN) is
    out of reach (P_good 0), not missing."""
    alt = np.array([19000.0, 20000.0, 21000.0])
    lat, lon = np.full(3, 40.0), np.array([10.8, 11.0, 11.3])
    t_h, std = np.array([4000.0, 4500.0, 5000.0]), np.array([3.0, 4.0, 5.0])
    band = (ONE, alt, 19000.0, 21000.0)
    full = p_hat(lat, lon, t_h, 0.0, std, 0.0, std, *band)
    assert 0 < full < 1
    left = lon.copy()
    left[2] = np.nan  # the data end above 20 km: P_good(21 km) is not known
    assert np.isnan(p_hat(lat, left, t_h, 0.0, std, 0.0, std, *band))
    holes = std.copy()
    holes[1] = np.nan  # the statistics are NaN at 20 km
    assert np.isnan(p_hat(lat, lon, t_h, 0.0, holes, 0.0, std, *band))
    ceiling = t_h.copy()
    ceiling[2] = np.nan  # the balloon floats below 21 km: there it is not in the zone
    got, h = p_hat(lat, left, ceiling, 0.0, std, 0.0, std, *band, return_altitude=True)
    want = p_hat(lat[:2], lon[:2], t_h[:2], 0.0, std[:2], 0.0, std[:2], ONE, alt[:2], 19e3, 20e3)
    assert got == pytest.approx(want) and h in alt[:2]


def test_p_hat_monte_carlo_close_to_analytic():
    alt = np.array([19000.0, 20000.0, 21000.0])
    lat = np.array([40.0, 40.1, 40.2])
    lon = np.array([10.8, 11.0, 11.3])
    args = (np.array([4000.0, 4500.0, 5000.0]), 0.5, 5.0, -0.5, 4.0, ONE, alt, 19000.0, 21000.0)
    mc = p_hat_monte_carlo(lat, lon, *args, n_samples=100_000, seed=3)
    assert mc == pytest.approx(p_hat(lat, lon, *args), abs=0.008)  # max of noisy values: small bias


def _bumpy(x, centre, width, kink):
    """Test objective: a Gaussian dip, a kink and steps (Brent's parabolic and golden steps)."""
    return -np.exp(-(((x - centre) / width) ** 2)) + 0.3 * np.abs(x - kink) + 0.05 * np.floor(4 * x)


def test_vectorised_bounded_brent_follows_scipy_iterates():
    from scipy.optimize import minimize_scalar

    rng = np.random.default_rng(0)
    n = 300
    centre, width, kink = rng.uniform(-1, 2, n), rng.uniform(0.05, 2, n), rng.uniform(0, 1, n)
    lower, upper = rng.uniform(-0.5, 0.2, n), rng.uniform(0.3, 1.5, n)
    x, fx = minimize_bounded(
        lambda x, k: _bumpy(x, centre[k], width[k], kink[k]), lower, upper, xatol=1e-7
    )
    for i in range(n):
        ref = minimize_scalar(
            lambda s, i=i: float(_bumpy(s, centre[i], width[i], kink[i])),
            bounds=(lower[i], upper[i]),
            method="bounded",
            options={"xatol": 1e-7},
        )
        assert x[i] == pytest.approx(ref.x, abs=1e-15) and fx[i] == pytest.approx(
            ref.fun, abs=1e-15
        )


def test_bisection_finds_each_crossing():
    level = np.array([0.75, 0.5, 0.19])  # 1 - x^2 = level at x = sqrt(1 - level)
    root = np.array([bisect_crossing(lambda x: 1.0 - x**2, 0.0, 1.0, lv) for lv in level])
    np.testing.assert_allclose(root, np.sqrt(1.0 - level), atol=1e-12)
    # brackets given either way round, one call for all problems
    good, bad = np.array([0.0, 1.0, -1.0]), np.array([3.0, 2.5, -3.0])
    np.testing.assert_allclose(
        bisect_crossing(lambda x: 4.0 - x**2, good, bad, 0.0), [2.0, 2.0, -2.0], atol=1e-12
    )
