"""Success tagging (Morani et al. 2009, Sec. II.A, Eq. 25): inside a zone rectangle at some
altitude in [h1, h2], crossings between grid altitudes included, clipped at h1 and h2."""

import numpy as np
import pytest

from pipeline.config import Zone
from pipeline.stats.zones import reached, segment_hits_rectangle, zone_success

ALT = np.array([18750.0, 19000.0, 19250.0, 19500.0])
ZONE = Zone(lat_min=39.6, lat_max=40.4, lon_min=10.6, lon_max=10.7)


def straight(lon_start, lon_end, lat=40.0, alt=ALT):
    """A trajectory going east linearly in altitude from lon_start to lon_end."""
    lon = np.interp(alt, [alt[0], alt[-1]], [lon_start, lon_end])
    return np.full_like(lon, lat), lon


def test_crossing_between_grid_altitudes_is_detected():
    # grid points at 10.0, 10.5, 11.0, 11.5: none inside [10.6, 10.7], the 19000-19250 leg is
    lat, lon = straight(10.0, 11.5)
    assert not ((lon >= ZONE.lon_min) & (lon <= ZONE.lon_max)).any()
    assert zone_success(lat, lon, ALT, 19000.0, 19500.0, [ZONE])


def test_segments_are_clipped_at_h1_and_h2():
    lat, lon = straight(10.0, 11.5)  # lon 10.6..10.7 is crossed at h = 19050..19100 m
    assert zone_success(lat, lon, ALT, 19000.0, 19060.0, [ZONE])
    assert not zone_success(lat, lon, ALT, 19110.0, 19500.0, [ZONE])  # after the crossing
    assert not zone_success(lat, lon, ALT, 18750.0, 19040.0, [ZONE])  # before it
    assert zone_success(lat, lon, ALT, 19075.0, 19075.0, [ZONE])  # h1 = h2 inside


def test_diagonal_near_a_corner_misses():
    # the segment's bounding box overlaps the rectangle, the segment does not
    zone = (0.0, 1.0, 0.0, 1.0)
    assert not segment_hits_rectangle(0.5, -0.6, -0.6, 0.5, zone)  # lat + lon = -0.1
    assert segment_hits_rectangle(0.6, -0.5, -0.5, 0.6, zone)  # lat + lon = 0.1
    assert segment_hits_rectangle(0.5, 0.5, 0.5, 0.5, zone)  # a point inside
    assert segment_hits_rectangle(1.0, 0.3, 1.0, 0.3, zone)  # on the border
    assert not segment_hits_rectangle(np.nan, 0.5, 0.5, 0.5, zone)


def test_nan_above_and_below():
    lat, lon = straight(10.0, 11.5)
    # never reached the band
    not_reached = lon.copy()
    not_reached[1:] = np.nan
    assert not zone_success(lat, not_reached, ALT, 19000.0, 19500.0, [ZONE])
    # inside at the 19000 m grid point, NaN above (left the data there)
    lon2 = np.array([10.6, 10.65, np.nan, np.nan])
    assert zone_success(np.full(4, 40.0), lon2, ALT, 19000.0, 19500.0, [ZONE])
    assert reached(not_reached) and not reached(np.full(4, np.nan))


def test_any_of_several_zones_vectorised_over_day_and_source():
    rng = np.random.default_rng(5)
    lat = 40.0 + rng.normal(0, 0.5, (30, 4, ALT.size))
    lon = 10.6 + rng.normal(0, 0.5, (30, 4, ALT.size))
    zones = [ZONE, Zone(lat_min=38.0, lat_max=39.0, lon_min=9.0, lon_max=10.0)]
    both = zone_success(lat, lon, ALT, 19000.0, 19500.0, zones)
    assert both.shape == (30, 4)
    each = [zone_success(lat, lon, ALT, 19000.0, 19500.0, [z]) for z in zones]
    np.testing.assert_array_equal(both, each[0] | each[1])


def test_agrees_with_dense_sampling():
    """Random piecewise-linear trajectories: the exact test equals a 400-step dense check."""
    rng = np.random.default_rng(11)
    alt = np.arange(18000.0, 22001.0, 250.0)
    n = 2000
    lat = 40.0 + np.cumsum(rng.normal(0, 0.08, (n, alt.size)), axis=1)
    lon = 10.65 + np.cumsum(rng.normal(0, 0.08, (n, alt.size)), axis=1)
    h1, h2 = 19100.0, 20900.0
    fine = np.linspace(h1, h2, 40001)
    # linear interpolation of every trajectory at once, as np.interp computes it
    j = np.clip(np.searchsorted(alt, fine, side="right") - 1, 0, alt.size - 2)
    dz = fine - alt[j]

    def at_fine(values: np.ndarray) -> np.ndarray:
        slope = (values[:, j + 1] - values[:, j]) / (alt[j + 1] - alt[j])
        return slope * dz + values[:, j]

    def dense_check(rows: slice) -> np.ndarray:
        lat_f, lon_f = at_fine(lat[rows]), at_fine(lon[rows])
        return (
            (lat_f >= ZONE.lat_min)
            & (lat_f <= ZONE.lat_max)
            & (lon_f >= ZONE.lon_min)
            & (lon_f <= ZONE.lon_max)
        ).any(axis=1)

    # 50 trajectories at a time: the samples of all 2000 would take 1.3 GB
    dense = np.concatenate([dense_check(slice(i, i + 50)) for i in range(0, n, 50)])
    exact = zone_success(lat, lon, alt, h1, h2, [ZONE])
    # dense sampling can only miss, never invent, a crossing
    assert not (dense & ~exact).any()
    assert (exact & ~dense).sum() <= 2
    assert 50 < exact.sum() < n - 50


def test_bad_shapes():
    with pytest.raises(ValueError):
        zone_success(np.zeros((2, 3)), np.zeros((2, 3)), ALT, 19000.0, 19500.0, [ZONE])
