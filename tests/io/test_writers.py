"""Writers: real ERA5/ECMWF conventions on disk, read back by the readers to what went in."""

from __future__ import annotations

import netCDF4
import numpy as np
import pytest
import xarray as xr

from pipeline.constants import G0_M_S2
from pipeline.errors import InputError
from pipeline.io.readers import open_analysis, open_forecast
from pipeline.io.writers import pack_params, write_era5_analysis, write_forecast


def canonical_analysis(seed=0):
    """A seeded canonical analysis with realistic magnitudes."""
    rng = np.random.default_rng(seed)
    time = np.arange("2024-03-01", "2024-03-02", np.timedelta64(6, "h"), dtype="datetime64[ns]")
    level = np.array([100000.0, 85000.0, 50000.0, 25000.0, 10000.0, 3000.0])
    lat, lon = np.arange(40.0, 44.0, 0.5), np.arange(-4.0, 4.0, 0.5)
    shape = (time.size, level.size, lat.size, lon.size)
    zg = 44330.0 * (1 - (level / 101325.0) ** 0.19)[None, :, None, None] + rng.normal(0, 20, shape)
    data = {
        "u": rng.normal(15, 10, shape),
        "v": rng.normal(0, 8, shape),
        "t": rng.normal(240, 15, shape),
        "zg": zg,
    }
    dims = ("time", "level", "lat", "lon")
    return xr.Dataset(
        {k: (dims, v) for k, v in data.items()},
        coords={"time": time, "level": level, "lat": lat, "lon": lon},
        attrs={"synthetic": 1, "seed": seed, "jet_m_s": [30.0, 40.0]},
    )


def canonical_forecast():
    an = canonical_analysis(1).rename(time="init")
    steps = np.array([0, 6, 12], dtype="timedelta64[h]").astype("timedelta64[ns]")
    fc = an.expand_dims(step=steps).transpose("init", "step", "level", "lat", "lon")
    return fc.assign_coords(valid_time=fc["init"] + fc["step"])


def assert_same(read, written, pack):
    for name in ("u", "v", "t", "zg"):
        span = float(written[name].max() - written[name].min())
        atol = span / 65532 * 0.5001 if pack else 1e-4 * span  # half a packing step / float32
        np.testing.assert_allclose(read[name].values, written[name].values, rtol=0, atol=atol)


@pytest.mark.parametrize("naming", ["old", "new"])
@pytest.mark.parametrize(("lon_0_360", "lat_descending"), [(False, True), (True, False)])
def test_era5_round_trip_and_raw_layout(tmp_path, naming, lon_0_360, lat_descending):
    ds = canonical_analysis()
    path = write_era5_analysis(
        ds, tmp_path / "era5.nc", naming=naming, lon_0_360=lon_0_360, lat_descending=lat_descending
    )
    with netCDF4.Dataset(path) as nc:
        time_name, level_name = (
            ("time", "level") if naming == "old" else ("valid_time", "pressure_level")
        )
        assert nc["z"].dimensions == (time_name, level_name, "latitude", "longitude")
        assert nc["z"].dtype == np.int16 and nc["z"].units == "m**2 s**-2"
        assert nc["u"].standard_name == "eastward_wind" and nc["t"].units == "K"
        hpa = nc[level_name][:]
        assert sorted(hpa.tolist()) == [30, 100, 250, 500, 850, 1000]
        assert (np.diff(hpa) > 0).all() == (naming == "old")  # old CDS ascending hPa
        lat, lon = nc["latitude"][:], nc["longitude"][:]
        assert (np.diff(lat) < 0).all() == lat_descending
        assert (lon.min() >= 0) if lon_0_360 else (lon.min() < 0)
        # z is geopotential: g0 * zg at one point (within half a packing step)
        z = nc["z"][0, list(hpa).index(500), 0, 0]
        i_lat = 0 if not lat_descending else -1
        lon0 = lon[0] if lon[0] < 180 else lon[0] - 360
        expected = G0_M_S2 * ds["zg"].sel(level=50000.0, lon=lon0).isel(time=0, lat=i_lat)
        assert abs(float(z) - float(expected)) <= nc["z"].scale_factor
        assert nc.Conventions.startswith("CF") and nc.synthetic == 1 and nc.seed == 0
    read = open_analysis(path)
    assert read.attrs["synthetic"] == 1 and list(read.attrs["jet_m_s"]) == [30.0, 40.0]
    np.testing.assert_array_equal(read["time"].values, ds["time"].values)
    np.testing.assert_array_equal(read["lon"].values, ds["lon"].values)
    assert_same(read, ds, pack=True)


def test_unpacked_float32_and_extra_attrs(tmp_path):
    ds = canonical_analysis()
    path = write_era5_analysis(ds, tmp_path / "f.nc", pack=False, attrs={"seed": 7, "ok": True})
    with netCDF4.Dataset(path) as nc:
        assert nc["u"].dtype == np.float32 and nc.seed == 7 and nc.ok == 1
    assert_same(open_analysis(path), ds, pack=False)


def test_pack_params_cover_range_without_fill():
    scale, offset = pack_params(-10.0, 30.0)
    assert round((-10.0 - offset) / scale) == -32766 and round((30.0 - offset) / scale) == 32766
    scale, offset = pack_params(5.0, 5.0)  # constant field: any positive scale
    assert scale > 0 and offset == 5.0


@pytest.mark.parametrize("style", ["init_time", "cfgrib"])
def test_forecast_round_trip(tmp_path, style):
    fc = canonical_forecast()
    path = write_forecast(fc, tmp_path / "fc.nc", style=style)
    with netCDF4.Dataset(path) as nc:
        init = "init_time" if style == "init_time" else "time"
        level = "level" if style == "init_time" else "isobaricInhPa"
        assert nc["u"].dimensions == (init, "step", level, "latitude", "longitude")
        assert nc["step"].units == "hours" and nc["step"][:].tolist() == [0, 6, 12]
        assert nc["valid_time"].dimensions == (init, "step")
        assert nc[init].standard_name == "forecast_reference_time"
        assert (nc["longitude"][:].min() >= 0) == (style == "cfgrib")
    read = open_forecast(path)
    np.testing.assert_array_equal(read["valid_time"].values, fc["valid_time"].values)
    assert read["step"].dtype == "timedelta64[ns]"
    assert_same(read, fc, pack=True)


def test_write_is_atomic_and_checks_input(tmp_path):
    path = tmp_path / "era5.nc"
    write_era5_analysis(canonical_analysis(), path)
    before = path.read_bytes()
    with pytest.raises(InputError, match=r"era5\.nc: cannot write: dataset lacks variable zg"):
        write_era5_analysis(canonical_analysis().drop_vars("zg"), path)
    with pytest.raises(InputError, match="naming must be 'old' or 'new'"):
        write_era5_analysis(canonical_analysis(), path, naming="newest")
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["era5.nc"]
