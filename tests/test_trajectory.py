"""Ascent trajectories (pipeline.trajectory): closed forms, file conventions, scheme error."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.atmosphere.wind_field import AnalysisField, to_seconds
from pipeline.balloon.ascent import reference_profile
from pipeline.constants import R_EARTH_M
from pipeline.io.readers import open_analysis
from pipeline.io.writers import write_era5_analysis
from pipeline.trajectory import integrate_ascents
from tests.conftest import T0, TEST_BALLOON, analysis_world, level_altitudes_m

BALLOON = TEST_BALLOON
GRID_M = np.arange(250.0, 25001.0, 250.0)
PROFILE = reference_profile(BALLOON, GRID_M)
LAT0, LON0 = 39.93, 9.70
LAUNCH = T0 + np.timedelta64(1, "h")
WINDOW = (T0, T0 + np.timedelta64(11, "h"))


def _field_from_file(ds, path, **write):
    write_era5_analysis(ds, path, pack=False, **write)
    return AnalysisField.from_dataset(open_analysis(path), *WINDOW)


def _integrate(field, t_h=PROFILE.t_h_s, n=1, **kw):
    return integrate_ascents(
        field, np.full(n, to_seconds(LAUNCH)), np.full(n, LAT0), np.full(n, LON0), GRID_M, t_h, **kw
    )


def test_uniform_wind_drifts_u_times_t_h(tmp_path):
    east = _field_from_file(
        analysis_world(lambda t, z, la, lo: 12.5 + 0 * z, lambda t, z, la, lo: 0 * z),
        tmp_path / "e.nc",
    )
    tr = _integrate(east)
    drift_east_m = R_EARTH_M * np.cos(np.radians(LAT0)) * np.radians(tr.lon[0] - LON0)
    np.testing.assert_allclose(drift_east_m, 12.5 * PROFILE.t_h_s, rtol=1e-6)
    np.testing.assert_allclose(tr.lat[0], LAT0, rtol=0, atol=1e-12)
    north = _field_from_file(
        analysis_world(lambda t, z, la, lo: 0 * z, lambda t, z, la, lo: -7.5 + 0 * z),
        tmp_path / "n.nc",
    )
    tr = _integrate(north)
    drift_north_m = R_EARTH_M * np.radians(tr.lat[0] - LAT0)
    np.testing.assert_allclose(drift_north_m, -7.5 * PROFILE.t_h_s, rtol=1e-6)
    assert not tr.left_data.any()


def test_shear_with_constant_rate_of_climb_matches_closed_form(tmp_path):
    """u = a z, dz/dt = V: lon(z) = lon0 + a (z^2 - z0^2) / (2 V R cos lat0)."""
    a, rate, z0 = 2e-3, 5.0, 0.0
    field = _field_from_file(
        analysis_world(lambda t, z, la, lo: a * z, lambda t, z, la, lo: 0 * z), tmp_path / "s.nc"
    )
    tr = _integrate(field, t_h=(GRID_M - z0) / rate, launch_altitude_m=z0)
    expected = np.degrees(
        a * (GRID_M**2 - z0**2) / (2 * rate * R_EARTH_M * np.cos(np.radians(LAT0)))
    )
    np.testing.assert_allclose(tr.lon[0] - LON0, expected, rtol=1e-4)


def test_wind_linear_in_time_matches_closed_form(tmp_path):
    """u = u0 + b (t - T0): lon = lon0 + (u0' t + b t^2 / 2) / (R cos lat0), t since launch."""
    u0, b = 8.0, 1e-3
    field = _field_from_file(
        analysis_world(
            lambda t, z, la, lo: u0 + b * (t - to_seconds(T0)) + 0 * z, lambda t, z, la, lo: 0 * z
        ),
        tmp_path / "t.nc",
    )
    tr = _integrate(field)
    t = PROFILE.t_h_s
    u_launch = u0 + b * 3600.0
    expected = np.degrees((u_launch * t + b * t**2 / 2) / (R_EARTH_M * np.cos(np.radians(LAT0))))
    np.testing.assert_allclose(tr.lon[0] - LON0, expected, rtol=1e-6)


def _realistic_world(**kw):
    """A jet with horizontal shear, time change and sloping levels (for scheme errors)."""

    def u(t, z, la, lo):
        jet = 35.0 * np.exp(-(((z - 11000.0) / 4000.0) ** 2))
        return 5.0 + jet * (1 + 0.3 * np.sin(np.radians(la * 40))) - 2e-4 * (t - to_seconds(T0))

    def v(t, z, la, lo):
        return 8.0 * np.cos(np.radians(lo * 50)) + 5e-4 * (t - to_seconds(T0))

    def lift(t, la, lo, z):
        return 40.0 * (la - 40) + 1e-3 * z

    return analysis_world(u, v, height_fn=lift, **kw)


def test_same_world_with_0_360_longitudes_and_descending_latitudes(tmp_path):
    ds = _realistic_world()
    fa = _field_from_file(ds, tmp_path / "a.nc", lon_0_360=False, lat_descending=False)
    fb = _field_from_file(ds, tmp_path / "b.nc", lon_0_360=True, lat_descending=True, naming="new")
    ta, tb = _integrate(fa), _integrate(fb)
    np.testing.assert_array_equal(ta.lat, tb.lat)
    np.testing.assert_array_equal(ta.lon, tb.lon)
    assert np.abs(ta.lon[0, -1] - LON0) > 0.3  # it did drift


def test_scheme_error_against_finer_steps():
    """Midpoint, one evaluation per step: error vs 16 substeps, and second-order convergence."""
    field = AnalysisField.from_dataset(_realistic_world(), *WINDOW)

    def end_error_m(substeps, ref):
        tr = _integrate(field, substeps=substeps)
        d_north = R_EARTH_M * np.radians(tr.lat[0] - ref.lat[0])
        d_east = R_EARTH_M * np.cos(np.radians(LAT0)) * np.radians(tr.lon[0] - ref.lon[0])
        return float(np.max(np.hypot(d_north, d_east)))

    ref = _integrate(field, substeps=16)
    drift_m = R_EARTH_M * np.radians(
        np.hypot(ref.lat[0, -1] - LAT0, (ref.lon[0, -1] - LON0) * np.cos(np.radians(LAT0)))
    )
    e1, e2 = end_error_m(1, ref), end_error_m(2, ref)
    print(
        f"\nscheme error vs 16 substeps over a {drift_m / 1e3:.1f} km drift: "
        f"{e1:.3f} m (250 m steps), {e2:.3f} m (125 m steps)"
    )
    assert drift_m > 30e3
    assert e1 < 10.0  # metres, against kilometres of forecast error
    assert e1 / e2 > 3.0  # second order: about 4


def test_trajectories_stop_where_they_leave_the_data():
    ds = analysis_world(
        lambda t, z, la, lo: 40.0 + 0 * z,
        lambda t, z, la, lo: 0 * z,
        lon=np.arange(9.0, 10.51, 0.5),
        levels_pa=np.array([105000, 85000, 50000, 20000, 10000], float),
    )
    field = AnalysisField.from_dataset(ds, *WINDOW)
    t_h = PROFILE.t_h_s.copy()
    t_h[-10:] = np.nan  # above a ceiling
    tr = integrate_ascents(
        field,
        np.full(3, to_seconds(LAUNCH)),
        [LAT0, LAT0, LAT0],
        [LON0, 10.45, LON0 - 5.0],
        GRID_M,
        t_h,
    )
    top = level_altitudes_m(np.array([10000.0]))[0]
    reached = GRID_M - 125.0 < top  # the step's wind (at its mid-altitude) is below the top
    # 0: east edge at 10.5 not reached before the top level (16 km), 1: leaves east, 2: outside
    assert np.isfinite(tr.lon[0, reached]).all() and np.isnan(tr.lon[0, ~reached]).all()
    first_nan = int(np.argmax(np.isnan(tr.lon[1])))
    assert 0 < first_nan and 10.45 < tr.lon[1, first_nan - 1] < 10.52  # half a step past
    assert np.isnan(tr.lon[2]).all()
    np.testing.assert_array_equal(tr.left_data, [True, True, True])
    high = AnalysisField.from_dataset(
        analysis_world(lambda t, z, la, lo: 1 + 0 * z, lambda t, z, la, lo: 0 * z), *WINDOW
    )
    tr = integrate_ascents(high, [to_seconds(LAUNCH)], [LAT0], [LON0], GRID_M, t_h)
    assert np.isnan(tr.lon[0, -10:]).all() and np.isfinite(tr.lon[0, :-10]).all()
    assert not tr.left_data[0]  # the ceiling is not "leaving the data"


def test_runs_in_one_call_equal_separate_calls():
    ds = _realistic_world()
    starts = T0 + np.array([0, 4, 7], dtype="timedelta64[h]")
    ends = starts + np.timedelta64(1, "h")
    field = AnalysisField.from_dataset(ds, starts, ends)
    launch = to_seconds(starts)
    together = integrate_ascents(
        field, launch, np.full(3, LAT0), np.full(3, LON0), GRID_M, PROFILE.t_h_s, run=[0, 1, 2]
    )
    for i in range(3):
        alone = AnalysisField.from_dataset(ds, starts[i], ends[i])
        one = integrate_ascents(alone, launch[i : i + 1], [LAT0], [LON0], GRID_M, PROFILE.t_h_s)
        np.testing.assert_array_equal(together.lon[i], one.lon[0])
    assert not np.array_equal(together.lon[0], together.lon[2])


def test_a_field_with_only_sample_works():
    field = AnalysisField.from_dataset(_realistic_world(), *WINDOW)

    class SampleOnly:
        def sample(self, t_s, alt_m, lat_deg, lon_deg, run=None):
            return field.sample(t_s, alt_m, lat_deg, lon_deg, run=run)

    a, b = _integrate(field, n=2), _integrate(SampleOnly(), n=2)
    np.testing.assert_array_equal(a.lon, b.lon)
    with pytest.raises(ValueError, match="ascending"):
        integrate_ascents(field, [0.0], [LAT0], [LON0], GRID_M[::-1], PROFILE.t_h_s)
