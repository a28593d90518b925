"""Readers: each naming variant round-trips from a file written with netCDF4; bad inputs are
one-line DataErrors; the real sample files give the canonical values of a direct raw read."""

from __future__ import annotations

import sys

import netCDF4
import numpy as np
import pytest
import xarray as xr

from pipeline.constants import G0_M_S2
from pipeline.errors import DataError
from pipeline.io.readers import check_region, open_analysis, open_dataset_any, open_forecast

H1900_TO_1970 = 613608.0  # hours from 1900-01-01 to 1970-01-01
T0_H = 473352.0  # 2024-01-01 00 UTC in hours since 1970
LEVELS_HPA = np.array([1000.0, 850.0, 500.0, 250.0, 100.0, 30.0])
LATS = np.array([40.0, 41.0, 42.0, 43.0])
LONS_180 = np.array([-3.0, -1.0, 1.0, 3.0, 5.0])


def truth(name, p_pa, lat, lon, hours):
    """The analytic field every test file holds, in canonical units; lon in [-180, 180)."""
    h = hours - T0_H
    if name == "u":
        return 20.0 + 0.3 * lat + 0.05 * lon + 1e-4 * p_pa + 0.5 * h
    if name == "v":
        return -5.0 + 0.2 * lat - 0.03 * lon + 0.1 * h
    if name == "t":
        return 200.0 + 5e-4 * p_pa + 0.1 * lat + 0.01 * h
    return 44330.0 * (1 - (p_pa / 101325.0) ** 0.19) + 10.0 * lat + 0.2 * lon  # zg [m]


def write_raw(path, axes, names, *, pack=False, fmt="NETCDF4", gattrs=None, fill=None, hours0=0.0):
    """Write a file with netCDF4 directly.

    axes: [(dim, role, raw_values, attrs, canonical_values)] in the variables' dim order,
    role in time/init/step/level/lat/lon, canonical values p [Pa], lat, lon [-180, 180), hours.
    names: {canonical: (raw name, attrs, scale, offset)} with raw = canonical * scale + offset.
    fill: {canonical: index tuple} set to the fill value (NaN holes). hours0: hours of a
    scalar time (added to the time/init/step axes).
    """
    with netCDF4.Dataset(path, "w", format=fmt) as nc:
        for dim, _role, raw, attrs, _canon in axes:
            nc.createDimension(dim, len(raw))
            var = nc.createVariable(dim, np.asarray(raw).dtype, (dim,))
            var[:] = raw
            var.setncatts(attrs)
        grids = np.meshgrid(*[np.asarray(a[4], float) for a in axes], indexing="ij")
        by_role = {a[1]: g for a, g in zip(axes, grids, strict=True)}
        hours = hours0 + sum(by_role.get(r, 0.0) for r in ("time", "init", "step"))
        for name, (raw_name, attrs, scale, offset) in names.items():
            values = truth(name, by_role["level"], by_role["lat"], by_role["lon"], hours)
            values = values * scale + offset
            dims = tuple(a[0] for a in axes)
            if pack:
                lo, hi = values.min(), values.max()
                sf, ao = (hi - lo) / 65532, (hi + lo) / 2
                var = nc.createVariable(raw_name, "i2", dims, fill_value=np.int16(-32767))
                var.setncatts({"scale_factor": sf, "add_offset": ao})
            else:
                var = nc.createVariable(raw_name, "f4", dims, fill_value=np.float32(np.nan))
            var.setncatts(attrs)
            if fill and name in fill:
                mask = np.zeros(values.shape, bool)
                mask[fill[name]] = True
                values = np.ma.array(np.where(mask, 0.0, values), mask=mask)
            var[:] = values
        if gattrs:
            nc.setncatts(gattrs)
    return path


def check_truth(ds, atol_frac=1e-6):
    """Canonical orientation and units, and the analytic values at every point."""
    assert np.all(np.diff(ds["level"].values) < 0) and ds["level"].attrs["units"] == "Pa"
    assert np.all(np.diff(ds["lat"].values) > 0) and np.all(np.diff(ds["lon"].values) > 0)
    assert ds["lon"].min() >= -180 and ds["lon"].max() < 180
    if "init" in ds.dims:
        assert ds["valid_time"].dims == ("init", "step")
        hours = (ds["valid_time"] - np.datetime64("1970-01-01")) / np.timedelta64(1, "h")
    else:
        hours = (ds["time"] - np.datetime64("1970-01-01")) / np.timedelta64(1, "h")
    for name, units in (("u", "m s-1"), ("v", "m s-1"), ("t", "K"), ("zg", "m")):
        assert ds[name].attrs["units"] == units
        expected = truth(name, ds["level"], ds["lat"], ds["lon"], hours)
        expected = xr.broadcast(expected, ds[name])[0].transpose(*ds[name].dims)
        span = float(expected.max() - expected.min())
        np.testing.assert_allclose(
            ds[name].values, expected.values, rtol=0, atol=atol_frac * span + 1e-3, err_msg=name
        )


def era5_old_axes(lat_desc=True, lon360=True):
    times_h = T0_H + np.array([0.0, 1.0, 2.0])
    lats = LATS[::-1] if lat_desc else LATS
    lons = np.sort(LONS_180 % 360) if lon360 else LONS_180
    return [
        (
            "time",
            "time",
            (times_h + H1900_TO_1970).astype("i4"),
            {"units": "hours since 1900-01-01 00:00:00.0", "calendar": "gregorian"},
            times_h,
        ),
        (
            "level",
            "level",
            LEVELS_HPA[::-1].astype("i4"),
            {"units": "millibars", "long_name": "pressure_level"},
            LEVELS_HPA[::-1] * 100,
        ),
        ("latitude", "lat", lats.astype("f4"), {"units": "degrees_north"}, lats),
        (
            "longitude",
            "lon",
            lons.astype("f4"),
            {"units": "degrees_east"},
            (lons + 180) % 360 - 180,
        ),
    ]


ERA5_NAMES = {
    "u": ("u", {"units": "m s**-1", "standard_name": "eastward_wind"}, 1.0, 0.0),
    "v": ("v", {"units": "m s**-1", "standard_name": "northward_wind"}, 1.0, 0.0),
    "t": ("t", {"units": "K", "standard_name": "air_temperature"}, 1.0, 0.0),
    "zg": ("z", {"units": "m**2 s**-2", "standard_name": "geopotential"}, G0_M_S2, 0.0),
}


# ---------------------------------------------------------------------------------------------
# Round trips of each naming variant


def test_era5_old_naming_packed_netcdf3(tmp_path):
    path = write_raw(
        tmp_path / "old.nc", era5_old_axes(), ERA5_NAMES, pack=True, fmt="NETCDF3_64BIT_OFFSET"
    )
    kind, ds = open_dataset_any(path)
    assert kind == "analysis" and ds["u"].dims == ("time", "level", "lat", "lon")
    assert ds["level"].values.tolist() == (LEVELS_HPA * 100).tolist()
    assert ds["lon"].values.tolist() == LONS_180.tolist()
    check_truth(ds, atol_frac=1e-4)  # int16 packing: half a step of span/65532


def test_era5_new_naming(tmp_path):
    times_h = T0_H + np.array([0.0, 6.0])
    axes = [
        (
            "valid_time",
            "time",
            (times_h * 3600).astype("i8"),
            {"units": "seconds since 1970-01-01", "standard_name": "time"},
            times_h,
        ),
        ("pressure_level", "level", LEVELS_HPA, {"units": "hPa"}, LEVELS_HPA * 100),
        ("latitude", "lat", LATS[::-1], {"units": "degrees_north"}, LATS[::-1]),
        ("longitude", "lon", LONS_180, {"units": "degrees_east"}, LONS_180),
    ]
    path = write_raw(tmp_path / "new.nc", axes, ERA5_NAMES, pack=True)
    with netCDF4.Dataset(path, "a") as nc:  # the CDS adds these
        nc.createVariable("number", "i8", ())[...] = 0
        expver = nc.createVariable("expver", str, ("valid_time",))
        expver[0], expver[1] = "0001", "0005"
    ds = open_analysis(path)
    assert ds.sizes == {"time": 2, "level": 6, "lat": 4, "lon": 5}
    check_truth(ds, atol_frac=1e-4)


def test_cf_standard_names_any_dim_order(tmp_path):
    """met-era5-cocip1 style: CF names as variable names, dims (lon, lat, level, time)."""
    axes = era5_old_axes(lat_desc=False, lon360=False)
    axes = [axes[3], axes[2], axes[1], axes[0]]
    axes[0] = ("longitude", "lon", LONS_180, {}, LONS_180)  # no attributes at all
    names = {k: (v[1]["standard_name"],) + v[1:] for k, v in ERA5_NAMES.items()}
    ds = open_analysis(write_raw(tmp_path / "cf.nc", axes, names))
    check_truth(ds)


def test_gfs_style_isobaric_pa_hyphens_gpm(tmp_path):
    times_h = np.array([T0_H])
    axes = [
        (
            "time",
            "time",
            np.array([0.0]),
            {"units": "Hour since 2024-01-01T00:00:00Z", "standard_name": "time"},
            times_h,
        ),
        (
            "isobaric3",
            "level",
            (LEVELS_HPA[::-1] * 100).astype("f4"),
            {"units": "Pa", "positive": "down"},
            LEVELS_HPA[::-1] * 100,
        ),
        ("lat", "lat", LATS[::-1], {"units": "degrees_north"}, LATS[::-1]),
        (
            "lon",
            "lon",
            np.sort(LONS_180 % 360),
            {"units": "degrees_east"},
            (np.sort(LONS_180 % 360) + 180) % 360 - 180,
        ),
    ]
    names = {
        "u": ("u-component_of_wind_isobaric", {"units": "m/s"}, 1.0, 0.0),
        "v": ("v-component_of_wind_isobaric", {"units": "m/s"}, 1.0, 0.0),
        "t": ("Temperature_isobaric", {"units": "K"}, 1.0, 0.0),
        "zg": ("Geopotential_height_isobaric", {"units": "gpm"}, 1.0, 0.0),
    }
    path = write_raw(tmp_path / "gfs.nc", axes, names)
    with netCDF4.Dataset(path, "a") as nc:  # a second level axis, for another variable
        nc.createDimension("isobaric5", 2)
        nc.createVariable("isobaric5", "f4", ("isobaric5",)).units = "Pa"
        nc.createVariable("Relative_humidity_isobaric", "f4", ("time", "isobaric5", "lat", "lon"))
    check_truth(open_analysis(path))


@pytest.mark.parametrize(
    ("name", "units", "factor", "attrs"),
    [
        ("plev", "Pa", 100.0, {"standard_name": "air_pressure"}),
        ("lev", "hPa", 1.0, {}),
        ("isobaricInhPa", "hPa", 1.0, {"stored_direction": "decreasing"}),
        ("pressure_level", "mb", 1.0, {}),
        ("p", "hPa", 1.0, {"standard_name": "air_pressure"}),  # recognised by its CF attributes
    ],
)
def test_level_names_and_units(tmp_path, name, units, factor, attrs):
    axes = era5_old_axes()
    axes[1] = (name, "level", LEVELS_HPA * factor, {"units": units} | attrs, LEVELS_HPA * 100)
    check_truth(open_analysis(write_raw(tmp_path / "lev.nc", axes, ERA5_NAMES)))


def test_temperature_in_celsius_and_wind_in_knots(tmp_path):
    names = dict(ERA5_NAMES)
    names["t"] = ("ta", {"units": "degC"}, 1.0, -273.15)
    names["u"] = ("ua", {"units": "knots"}, 1 / 0.514444, 0.0)
    check_truth(open_analysis(write_raw(tmp_path / "c.nc", era5_old_axes(), names)))


def forecast_axes(style, inits_h=(0.0, 12.0), steps_h=(0.0, 6.0, 12.0)):
    inits = T0_H + np.asarray(inits_h)
    steps = np.asarray(steps_h)
    init_name = "init_time" if style == "init_time" else "time"
    return [
        (
            init_name,
            "init",
            inits,
            {"units": "hours since 1970-01-01", "standard_name": "forecast_reference_time"},
            inits,
        ),
        ("step", "step", steps, {"units": "hours", "standard_name": "forecast_period"}, steps),
        (
            "isobaricInhPa" if style == "cfgrib" else "level",
            "level",
            LEVELS_HPA,
            {"units": "hPa"},
            LEVELS_HPA * 100,
        ),
        ("latitude", "lat", LATS[::-1], {"units": "degrees_north"}, LATS[::-1]),
        (
            "longitude",
            "lon",
            np.sort(LONS_180 % 360),
            {"units": "degrees_east"},
            (np.sort(LONS_180 % 360) + 180) % 360 - 180,
        ),
    ]


@pytest.mark.parametrize("style", ["init_time", "cfgrib"])
def test_forecast_init_and_step(tmp_path, style):
    path = write_raw(tmp_path / "fc.nc", forecast_axes(style), ERA5_NAMES, pack=True)
    if style == "cfgrib":  # cfgrib's 2-D valid_time beside time and step
        with netCDF4.Dataset(path, "a") as nc:
            vt = nc.createVariable("valid_time", "f8", ("time", "step"))
            vt.units = "hours since 1970-01-01"
            vt[:] = np.add.outer(nc["time"][:], nc["step"][:])
    kind, ds = open_dataset_any(path)
    assert kind == "forecast" and ds["u"].dims == ("init", "step", "level", "lat", "lon")
    assert ds["step"].dtype == "timedelta64[ns]"
    assert (ds["step"].values / np.timedelta64(1, "h")).tolist() == [0, 6, 12]
    check_truth(ds, atol_frac=1e-4)


def test_forecast_one_init_scalar_time(tmp_path):
    axes = forecast_axes("cfgrib", inits_h=(12.0,))
    path = write_raw(tmp_path / "one.nc", axes[1:], ERA5_NAMES, hours0=T0_H + 12.0)
    with netCDF4.Dataset(path, "a") as nc:
        t = nc.createVariable("time", "f8", ())
        t.setncatts({"units": "hours since 1970-01-01", "standard_name": "forecast_reference_time"})
        t[...] = T0_H + 12.0
    ds = open_forecast(path)
    assert ds.sizes["init"] == 1 and ds["init"].values[0] == np.datetime64("2024-01-01T12")
    check_truth(ds)


def test_many_files_by_glob_are_lazy_and_combined(tmp_path):
    for i in range(3):  # one file per time step, and per-variable files as the CDS gives them
        axes = era5_old_axes()
        axes[0] = axes[0][:2] + (axes[0][2][i : i + 1], axes[0][3], axes[0][4][i : i + 1])
        write_raw(tmp_path / f"wind_{i}.nc", axes, {k: ERA5_NAMES[k] for k in ("u", "v")})
        write_raw(tmp_path / f"mass_{i}.nc", axes, {k: ERA5_NAMES[k] for k in ("t", "zg")})
    ds = open_analysis(str(tmp_path / "*.nc"))
    assert ds.sizes["time"] == 3
    assert all(hasattr(ds[v].data, "dask") for v in ("u", "v", "t", "zg"))
    check_truth(ds)


def test_synthetic_marker_and_parameters_kept(tmp_path):
    path = write_raw(
        tmp_path / "syn.nc",
        era5_old_axes(),
        ERA5_NAMES,
        gattrs={"synthetic": "true", "seed": 42, "jet_m_s": 35.0},
    )
    ds = open_analysis(path)
    assert ds.attrs["synthetic"] == 1 and ds.attrs["seed"] == 42 and ds.attrs["jet_m_s"] == 35
    real = open_analysis(
        write_raw(tmp_path / "real.nc", era5_old_axes(), ERA5_NAMES, gattrs={"synthetic": 0})
    )
    assert "synthetic" not in real.attrs


# ---------------------------------------------------------------------------------------------
# Bad inputs: one clear DataError naming file and variable


def test_missing_variable(tmp_path):
    names = {k: v for k, v in ERA5_NAMES.items() if k != "zg"}
    path = write_raw(tmp_path / "noz.nc", era5_old_axes(), names)
    with pytest.raises(DataError, match=r"noz\.nc: missing variable zg \(geopotential"):
        open_analysis(path)


def test_unknown_units(tmp_path):
    names = dict(ERA5_NAMES)
    names["u"] = ("u", {"units": "metres per bogon"}, 1.0, 0.0)
    with pytest.raises(DataError, match=r"uu\.nc: variable 'u' \(u\): unknown units 'metres per b"):
        open_analysis(write_raw(tmp_path / "uu.nc", era5_old_axes(), names))


def test_any_units_the_library_parses(tmp_path):
    """Units are parsed (UDUNITS-2), not looked up: furlongs per fortnight is a speed."""
    names = dict(ERA5_NAMES)
    names["u"] = ("u", {"units": "furlongs per fortnight"}, 1.0, 0.0)
    ds = open_analysis(write_raw(tmp_path / "ff.nc", era5_old_axes(), names))
    ref = open_analysis(write_raw(tmp_path / "ms.nc", era5_old_axes(), ERA5_NAMES))
    furlong_per_fortnight = 201.168 / (14 * 86400.0)
    np.testing.assert_allclose(ds["u"].values, ref["u"].values * furlong_per_fortnight, rtol=1e-5)


def test_unknown_level_units(tmp_path):
    axes = era5_old_axes()
    axes[1] = ("lev", "level", np.arange(6.0), {"units": "1"}, LEVELS_HPA * 100)
    with pytest.raises(DataError, match=r"level coordinate 'lev': unknown units '1'"):
        open_analysis(write_raw(tmp_path / "hybrid.nc", axes, ERA5_NAMES))


def test_nan_holes(tmp_path):
    path = write_raw(
        tmp_path / "holes.nc",
        era5_old_axes(),
        ERA5_NAMES,
        pack=True,
        fill={"t": (1, 2, 0, slice(None))},
    )
    with pytest.raises(
        DataError,
        match=r"holes\.nc: variable t: 5 NaN .* first at time "
        r"2024-01-01T01:00",
    ):
        open_analysis(path)


@pytest.mark.parametrize(
    ("levels", "message"),
    [
        ([1000, 850, 500, 700, 100, 30], "level 'level' is not monotonic"),
        ([1000, 850, 500, 500, 100, 30], "level 'level' has duplicated values"),
    ],
)
def test_bad_levels(tmp_path, levels, message):
    axes = era5_old_axes()
    axes[1] = ("level", "level", np.array(levels, "i4"), {"units": "hPa"}, LEVELS_HPA * 100)
    with pytest.raises(DataError, match=message):
        open_analysis(write_raw(tmp_path / "lev.nc", axes, ERA5_NAMES))


def test_duplicated_times_across_files(tmp_path):
    write_raw(tmp_path / "a.nc", era5_old_axes(), ERA5_NAMES)
    write_raw(tmp_path / "b.nc", era5_old_axes(), ERA5_NAMES)
    with pytest.raises(DataError, match=r"b\.nc: duplicated time 2024-01-01.*also in .*a\.nc"):
        open_analysis(str(tmp_path / "*.nc"))


def test_truncated_netcdf3_and_netcdf4(tmp_path):
    for fmt in ("NETCDF3_64BIT_OFFSET", "NETCDF4"):
        path = write_raw(tmp_path / "full.nc", era5_old_axes(), ERA5_NAMES, fmt=fmt)
        data = path.read_bytes()
        (tmp_path / "cut.nc").write_bytes(data[: len(data) * 2 // 3])
        with pytest.raises(DataError, match=r"cut\.nc: .*(truncated|corrupt)"):
            open_analysis(tmp_path / "cut.nc")


def test_not_netcdf_empty_and_absent(tmp_path):
    (tmp_path / "notes.nc").write_text("these are not data\n")
    with pytest.raises(DataError, match=r"notes\.nc: not a file of a kind read here"):
        open_analysis(tmp_path / "notes.nc")
    (tmp_path / "empty.nc").write_bytes(b"")
    with pytest.raises(DataError, match=r"empty\.nc: not a file of a kind read here \(an empty"):
        open_analysis(tmp_path / "empty.nc")
    with pytest.raises(DataError, match=r"absent\.nc: no such file"):
        open_analysis(tmp_path / "absent.nc")
    with pytest.raises(DataError, match=r"era5_\*\.nc: no files match this glob"):
        open_analysis(str(tmp_path / "era5_*.nc"))


def test_grib_without_eccodes_says_install_extra(tmp_path, monkeypatch):
    (tmp_path / "x.grib").write_bytes(b"GRIB" + bytes(100))
    monkeypatch.setitem(sys.modules, "eccodes", None)  # import eccodes -> ImportError
    with pytest.raises(DataError, match=r"x\.grib: GRIB files need eccodes: .*`grib` extra"):
        open_analysis(tmp_path / "x.grib")


def test_kind_mismatch(tmp_path):
    path = write_raw(tmp_path / "fc.nc", forecast_axes("init_time"), ERA5_NAMES)
    with pytest.raises(DataError, match=r"fc\.nc: is a forecast"):
        open_analysis(path)
    with pytest.raises(DataError, match=r"an\.nc: is an analysis"):
        open_forecast(write_raw(tmp_path / "an.nc", era5_old_axes(), ERA5_NAMES))


def test_check_region(tmp_path):
    ds = open_analysis(write_raw(tmp_path / "r.nc", era5_old_axes(), ERA5_NAMES))
    check_region(ds, 41.5, 2.0, "r.nc")
    check_region(ds, 41.5, 362.0, "r.nc")  # 0..360 site longitude
    with pytest.raises(
        DataError,
        match=r"r\.nc: region lat 40\.\.43, lon -3\.\.5 does not "
        r"contain the launch base \(lat 44",
    ):
        check_region(ds, 44.0, 2.0, "r.nc")


# ---------------------------------------------------------------------------------------------
# Real files in ../shared/real_samples


def raw_values(path, name):
    """Decoded raw values (scale/offset and fill applied by netCDF4)."""
    with netCDF4.Dataset(path) as nc:
        return np.ma.filled(nc[name][:].astype("f8"), np.nan)


def test_real_era5_accf(real_samples):
    path = real_samples / "era5" / "met-accf-pl.nc"
    ds = open_analysis(path)
    assert ds.sizes == {"time": 3, "level": 9, "lat": 45, "lon": 133}
    raw_lat = raw_values(path, "latitude")
    raw_lev = raw_values(path, "level")
    assert raw_lat[0] > raw_lat[-1] and ds["lat"].values[0] == raw_lat[-1]  # was descending
    i, j, k = list(raw_lev).index(250), list(raw_lat).index(55.0), 20
    got = ds.sel(level=25000.0, lat=55.0, lon=float(raw_values(path, "longitude")[k]))
    for name, raw, factor in (("u", "u", 1), ("v", "v", 1), ("t", "t", 1), ("zg", "z", G0_M_S2)):
        np.testing.assert_allclose(
            got[name].values, raw_values(path, raw)[:, i, j, k] / factor, rtol=1e-12
        )
    assert 9000 < float(ds["zg"].sel(level=30000.0).mean()) < 9500  # 300 hPa near 9.2 km


def test_real_era5_cocip_dims_lon_lat_level_time(real_samples):
    path = real_samples / "era5" / "met-era5-cocip1.nc"
    ds = open_analysis(path)
    raw = raw_values(path, "eastward_wind")  # (longitude, latitude, level, time)
    lon, lat = raw_values(path, "longitude"), raw_values(path, "latitude")
    lev = list(raw_values(path, "level"))
    np.testing.assert_allclose(
        ds["u"].isel(time=7).sel(level=22500.0, lat=lat[3], lon=lon[5]).values,
        raw[5, 3, lev.index(225.0), 7],
    )
    np.testing.assert_allclose(
        ds["zg"].isel(time=0, lat=0, lon=0).values,
        raw_values(path, "geopotential")[0, 0, ::-1, 0] / G0_M_S2,
    )
    assert ds["lon"].values[0] == -39.75 and ds["time"].size == 13


def test_real_gfs(real_samples):
    path = real_samples / "gfs" / "GFS_test.nc"
    ds = open_analysis(path)
    raw_u = raw_values(path, "u-component_of_wind_isobaric")  # (time, isobaric3, lat, lon)
    raw_lon, raw_lat = raw_values(path, "lon"), raw_values(path, "lat")
    raw_p = list(raw_values(path, "isobaric3"))
    got = ds["u"].isel(time=0).sel(level=25000.0, lat=raw_lat[10], lon=raw_lon[40] - 360)
    assert raw_lon[40] == 250.0 and float(got.lon) == -110.0
    assert float(got) == raw_u[0, raw_p.index(25000.0), 10, 40]
    np.testing.assert_array_equal(
        ds["zg"].isel(time=0).sel(lat=raw_lat[0], lon=raw_lon[0] - 360).values,
        raw_values(path, "Geopotential_height_isobaric")[0, ::-1, 0, 0],
    )  # gpm, no /g
    assert ds["level"].values[0] == 100000.0 and ds["level"].values[-1] == 1000.0


def test_real_grib_forecast_2d_valid_time(real_samples):
    path = real_samples / "grib" / "pl_regular_ll.grib"
    kind, ds = open_dataset_any(path)
    assert kind == "forecast" and ds.sizes == {
        "init": 4,
        "step": 2,
        "level": 6,
        "lat": 19,
        "lon": 36,
    }
    raw = xr.open_dataset(path, engine="cfgrib", backend_kwargs={"indexpath": ""})
    np.testing.assert_array_equal(ds["valid_time"].values, raw["valid_time"].values)
    np.testing.assert_allclose(
        ds["zg"].sel(level=50000.0, lat=40.0, lon=-10.0).values,
        (raw["z"].sel(isobaricInhPa=500.0, latitude=40.0, longitude=350.0) / G0_M_S2).values,
        rtol=1e-6,
    )
    np.testing.assert_array_equal(
        ds["u"].isel(init=2, step=1).sel(level=30000.0).values,
        raw["u"].isel(time=2, step=1).sel(isobaricInhPa=300.0).roll(longitude=18).values[::-1],
    )


def test_real_tuv_grib_and_netcdf_agree(real_samples):
    grib = real_samples / "grib" / "tuv_pl.grib"
    nc = real_samples / "grib" / "tuv_pl.nc"
    with pytest.raises(DataError, match="missing variable zg"):
        open_dataset_any(nc)  # t, u, v only: not usable by the pipeline
    kind_g, a = open_dataset_any(grib, require=("u", "v", "t"))
    kind_n, b = open_dataset_any(nc, require=("u", "v", "t"))
    assert kind_g == kind_n == "analysis"
    assert a["time"].values.tolist() == b["time"].values.tolist()
    for name in ("u", "v", "t"):
        with netCDF4.Dataset(nc) as raw:
            half_step = raw[name].scale_factor / 2  # the netCDF copy is int16-packed
        assert a[name].dims == b[name].dims
        assert float(abs(a[name] - b[name]).max()) <= half_step * 1.0001
