"""Wind field: interpolation of analyses and forecasts (pipeline.atmosphere.wind_field), on
the analytic worlds of :func:`tests.conftest.analysis_world`."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.atmosphere.standard import geopotential_altitude_m
from pipeline.atmosphere.wind_field import AnalysisField, ForecastField, to_seconds
from pipeline.constants import R_DRY_AIR_J_KG_K
from pipeline.errors import DataError
from pipeline.io.readers import open_analysis, open_forecast
from pipeline.io.writers import write_era5_analysis, write_forecast
from tests.conftest import LEVELS_PA, T0, analysis_world, level_altitudes_m, perfect_forecast


def linear_world():
    """u, v linear in t, z, lat and lon: reproduced exactly by the interpolation."""

    def u(t, z, la, lo):
        return 5.0 + 1e-3 * z + 0.5 * (la - 40) - 0.25 * (lo - 10) + 1e-4 * (t - to_seconds(T0))

    def v(t, z, la, lo):
        return -2.0 + 5e-4 * z + 0.1 * (lo - 10) - 2e-4 * (t - to_seconds(T0))

    return analysis_world(u, v), u, v


def _points(n=500, seed=1):
    rng = np.random.default_rng(seed)
    t = to_seconds(T0) + rng.uniform(0, 11 * 3600, n)
    z = rng.uniform(0, 25000, n)
    return t, z, rng.uniform(36, 44, n), rng.uniform(5, 15, n)


def test_linear_field_is_reproduced_exactly():
    ds, u_fn, v_fn = linear_world()
    field = AnalysisField.from_dataset(ds, T0, T0 + np.timedelta64(11, "h"))
    t, z, la, lo = _points()
    s = field.sample(t, z, la, lo)
    assert s.inside.all()
    np.testing.assert_allclose(s.u, u_fn(t, z, la, lo), rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(s.v, v_fn(t, z, la, lo), rtol=1e-5, atol=1e-4)
    u, v, inside = field.wind(t, z, la, lo)
    np.testing.assert_array_equal(u, s.u)
    np.testing.assert_array_equal(v, s.v)


def test_level_heights_vary_per_column_and_time():
    """Levels 300 m higher in the east and rising in time: u = a z still exact (per column)."""

    def lift(t, la, lo, z):
        return 30.0 * (lo - 5) + 0.01 * (t - to_seconds(T0))

    ds = analysis_world(lambda t, z, la, lo: 2e-3 * z, lambda t, z, la, lo: 0 * z, height_fn=lift)
    field = AnalysisField.from_dataset(ds, T0, T0 + np.timedelta64(11, "h"))
    t, z, la, lo = _points()
    s = field.sample(t, z, la, lo)
    np.testing.assert_allclose(s.u, 2e-3 * z, rtol=1e-5)


def test_pressure_log_linear_and_density_from_gas_law():
    """Isothermal world: p = p_l exp(-(z - z_l)/H) exactly, rho = p / (R T)."""
    temp_k = 250.0
    scale_h = R_DRY_AIR_J_KG_K * temp_k / 9.80665
    levels = LEVELS_PA
    z_levels = -scale_h * np.log(levels / levels[0])  # 1050 hPa at z = 0
    ds = analysis_world(
        lambda t, z, la, lo: 0 * z,
        lambda t, z, la, lo: 0 * z,
        levels_pa=levels,
        temperature_fn=lambda z: np.full_like(z, temp_k),
    )
    ds["zg"] = ds["zg"] * 0 + geopotential_altitude_m(z_levels)[None, :, None, None].astype(
        np.float32
    )
    field = AnalysisField.from_dataset(ds, T0, T0 + np.timedelta64(1, "h"))
    z = np.array([-200.0, 0.0, 1234.0, 15000.0, 25000.0])
    s = field.sample(to_seconds(T0) + 600, z, 40.0, 10.0)
    np.testing.assert_allclose(s.pressure_pa, levels[0] * np.exp(-z / scale_h), rtol=2e-6)
    np.testing.assert_allclose(s.temperature_k, temp_k, rtol=1e-6)
    np.testing.assert_allclose(
        s.density_kg_m3, s.pressure_pa / (R_DRY_AIR_J_KG_K * temp_k), rtol=1e-12
    )


def test_outside_points_are_flagged_not_extrapolated():
    ds, _u, _v = linear_world()
    field = AnalysisField.from_dataset(ds, T0 + np.timedelta64(1, "h"), T0 + np.timedelta64(3, "h"))
    t_in = to_seconds(T0) + 2 * 3600.0
    z_top = level_altitudes_m()[-1]
    s = field.sample(
        np.array([t_in, t_in, t_in, t_in, t_in - 3 * 3600, t_in]),
        np.array([-500.0, z_top + 100, 1000, 1000, 1000, 1000]),
        np.array([40.0, 40.0, 35.0, 40.0, 40.0, 40.0]),
        np.array([10.0, 10.0, 10.0, 16.0, 10.0, 10.0]),
    )
    np.testing.assert_array_equal(s.inside, [True, False, False, False, False, True])
    assert np.isnan(s.u[~s.inside]).all() and np.isfinite(s.u[s.inside]).all()
    # below the lowest level: the lowest level's wind
    lowest = field.sample(t_in, level_altitudes_m()[0], 40.0, 10.0)
    assert s.u[0] == pytest.approx(float(lowest.u), rel=1e-6)


def test_frozen_field_is_the_analysis_at_that_time_for_all_times():
    ds, u_fn, _v = linear_world()
    t_frozen = T0 + np.timedelta64(2, "h") + np.timedelta64(30, "m")  # between two analyses
    field = AnalysisField.from_dataset(
        ds, T0 + np.timedelta64(6, "h"), T0 + np.timedelta64(9, "h"), frozen_at=t_frozen
    )
    t = to_seconds(T0) + np.array([6, 7.5, 9]) * 3600.0
    s = field.sample(t, 5000.0, 40.5, 9.5)
    np.testing.assert_allclose(s.u, u_fn(to_seconds(t_frozen), 5000.0, 40.5, 9.5), rtol=1e-6)
    assert not field.sample(t[0] - 60, 5000.0, 40.5, 9.5).inside


def test_runs_pick_their_own_window_and_frozen_time():
    ds, u_fn, _v = linear_world()
    starts = T0 + np.array([1, 5], dtype="timedelta64[h]")
    ends = starts + np.timedelta64(2, "h")
    field = AnalysisField.from_dataset(ds, starts, ends)
    assert field.n_runs == 2
    t = to_seconds(starts) + 1800.0
    s = field.sample(t, 3000.0, 40.0, 10.0, run=[0, 1])
    np.testing.assert_allclose(s.u, u_fn(t, 3000.0, 40.0, 10.0), rtol=1e-6)
    assert not field.sample(t[1], 3000.0, 40.0, 10.0, run=0).inside  # outside run 0's window
    frozen = AnalysisField.from_dataset(ds, starts, ends, frozen_at=starts - np.timedelta64(1, "h"))
    s = frozen.sample(t, 3000.0, 40.0, 10.0, run=[0, 1])
    np.testing.assert_allclose(s.u, u_fn(t - 5400.0, 3000.0, 40.0, 10.0), rtol=1e-6)
    with pytest.raises(ValueError, match="run="):
        field.sample(t, 3000.0, 40.0, 10.0)


def test_perfect_forecast_samples_equal_the_analysis():
    ds, _u, _v = linear_world()
    inits = T0 + np.array([0, 3], dtype="timedelta64[h]")
    fc = perfect_forecast(ds, inits, np.arange(0, 9))
    field = ForecastField.from_dataset(
        fc, inits, inits + np.timedelta64(5, "h"), inits + np.timedelta64(7, "h")
    )
    ana = AnalysisField.from_dataset(ds, T0, T0 + np.timedelta64(11, "h"))
    t, z, la, lo = _points(200)
    t = np.where(np.arange(t.size) % 2 == 0, 5.5, 8.5) * 3600 + to_seconds(T0)
    run = np.arange(t.size) % 2
    a, f = ana.sample(t, z, la, lo), field.sample(t, z, la, lo, run=run)
    assert f.inside.all()
    np.testing.assert_array_equal(f.u, a.u)
    np.testing.assert_array_equal(f.v, a.v)
    with pytest.raises(DataError, match="init"):
        ForecastField.from_dataset(fc, [T0 + np.timedelta64(1, "h")])


def test_files_with_0_360_longitudes_and_descending_latitudes_read_the_same(tmp_path):
    ds, _u, _v = linear_world()
    write_era5_analysis(ds, tmp_path / "a.nc", pack=False)
    write_era5_analysis(
        ds, tmp_path / "b.nc", naming="new", pack=False, lon_0_360=True, lat_descending=True
    )
    window = (T0, T0 + np.timedelta64(11, "h"))
    fa = AnalysisField.from_dataset(open_analysis(tmp_path / "a.nc"), *window)
    fb = AnalysisField.from_dataset(open_analysis(tmp_path / "b.nc"), *window)
    fm = AnalysisField.from_dataset(ds, *window)
    pts = _points(300)
    sa, sb, sm = fa.sample(*pts), fb.sample(*pts), fm.sample(*pts)
    np.testing.assert_array_equal(sa.u, sb.u)
    np.testing.assert_array_equal(sa.pressure_pa, sb.pressure_pa)
    np.testing.assert_allclose(sa.u, sm.u, rtol=1e-5)


def test_forecast_file_round_trip(tmp_path):
    ds, _u, _v = linear_world()
    inits = T0 + np.array([0, 3], dtype="timedelta64[h]")
    fc = perfect_forecast(ds, inits, np.arange(0, 9, 3))
    write_forecast(fc, tmp_path / "f.nc", style="cfgrib", pack=False)
    field = ForecastField.from_dataset(open_forecast(tmp_path / "f.nc"), inits)
    mem = ForecastField.from_dataset(fc, inits)
    pts = _points(100)
    t = to_seconds(inits[1]) + np.linspace(0, 6 * 3600, 100)
    np.testing.assert_allclose(
        field.sample(t, *pts[1:], run=1).u, mem.sample(t, *pts[1:], run=1).u, rtol=1e-6
    )


def test_bad_inputs_are_data_errors():
    ds, _u, _v = linear_world()
    with pytest.raises(DataError, match="missing zg"):
        AnalysisField.from_dataset(ds.drop_vars("zg"), T0, T0)
    with pytest.raises(DataError, match="no data around"):
        AnalysisField.from_dataset(ds, T0, T0 + np.timedelta64(30, "h"))
    bad = ds.copy()
    bad["zg"] = bad["zg"][:, ::-1].assign_coords(level=bad.level)  # heights fall with level
    with pytest.raises(DataError, match="increase"):
        AnalysisField.from_dataset(bad, T0, T0 + np.timedelta64(1, "h"))


def test_corrupt_values_are_a_data_error_naming_the_file(tmp_path):
    """A file whose header opens but whose compressed values do not decode: the stages open
    lazily (no full read), so the failure comes when a field loads, as one DataError."""
    times = np.datetime64("2005-01-10T00", "ns") + np.arange(48) * np.timedelta64(1, "h")
    ds = analysis_world(
        lambda t, z, la, lo: 10 + np.sin(t / 3000.0 + la + lo) * z / 1000,
        lambda t, z, la, lo: np.cos(t / 5000.0 - lo) * z / 2000,
        times=times,
    )
    path = tmp_path / "analysis.nc"
    write_era5_analysis(ds, path)
    raw = bytearray(path.read_bytes())
    middle = len(raw) // 3  # inside the compressed data, past the header
    raw[middle : middle + 64] = b"\xff" * 64
    path.write_bytes(bytes(raw))
    opened = open_analysis(path, check=False)
    with pytest.raises(DataError, match=r"analysis\.nc: cannot read the values .*corrupt"):
        AnalysisField.from_dataset(opened, times[0], times[-1])
