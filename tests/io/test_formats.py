"""Formats of issue 13: GRIB whose variables sit on different level sets (written with
eccodes), the NOAA/ESRL RAOB radiosonde netCDF (written with netCDF4 in the archive's layout),
and well-formed files of a kind the readers do not know."""

from __future__ import annotations

from pathlib import Path

import netCDF4
import numpy as np
import pytest

from pipeline.atmosphere.standard import geometric_altitude_m
from pipeline.errors import DataError
from pipeline.io.readers import open_analysis, open_dataset_any
from pipeline.io.soundings import detect_format, read_raob, read_soundings

KT = 1852.0 / 3600.0

# ----------------------------------------------------------------------------- GRIB

LEVELS_U = (1000, 850, 700, 500, 400)
LEVELS_V = (1000, 700, 500)


def _grib_value(short: str, level: int) -> np.ndarray:
    """A distinct 3 x 4 field per variable and level (lat 42..40, lon 8..11)."""
    base = {"u": 10.0, "v": -5.0, "t": 250.0, "z": 50_000.0, "2t": 280.0, "msl": 1e5}[short]
    return base + level / 100.0 + np.arange(12.0).reshape(3, 4)


def write_grib(path: Path, fields, sample: str = "regular_ll_pl_grib2") -> Path:
    """GRIB2 messages from ecCodes' own sample (pressure levels by default; the layout cfgrib
    reads)."""
    eccodes = pytest.importorskip("eccodes")
    with open(path, "wb") as fh:
        for short, level in fields:
            h = eccodes.codes_grib_new_from_samples(sample)
            for key, value in (
                ("Ni", 4),
                ("Nj", 3),
                ("latitudeOfFirstGridPointInDegrees", 42.0),
                ("latitudeOfLastGridPointInDegrees", 40.0),
                ("longitudeOfFirstGridPointInDegrees", 8.0),
                ("longitudeOfLastGridPointInDegrees", 11.0),
                ("iDirectionIncrementInDegrees", 1.0),
                ("jDirectionIncrementInDegrees", 1.0),
                ("dataDate", 20240603),
                ("dataTime", 0),
                *((("typeOfLevel", "isobaricInhPa"), ("level", level)) if level else ()),
                ("shortName", short),
            ):
                eccodes.codes_set(h, key, value)
            eccodes.codes_set_values(h, _grib_value(short, level or 0).ravel())
            eccodes.codes_write(h, fh)
            eccodes.codes_release(h)
    return path


def test_grib_variables_on_different_level_sets(tmp_path, cli):
    """u, t, z on 5 levels and v on 3: every variable is read on the 3 shared levels, with its
    own values, and inspect says which levels were dropped, with nothing else on stderr."""
    fields = [("u", lv) for lv in LEVELS_U] + [("v", lv) for lv in LEVELS_V]
    fields += [(s, lv) for s in ("t", "z") for lv in LEVELS_U]
    path = write_grib(tmp_path / "mixed.grib", fields)
    ds = open_analysis(path)
    np.testing.assert_allclose(ds["level"].values, [100000.0, 70000.0, 50000.0])
    for name, short in (("u", "u"), ("v", "v"), ("t", "t")):
        for k, level in enumerate(LEVELS_V):
            # lat ascending in the canonical layout: the file's rows 42, 41, 40 reversed
            expected = _grib_value(short, level)[::-1]
            np.testing.assert_allclose(ds[name].values[0, k], expected, rtol=1e-6)
    np.testing.assert_allclose(ds["zg"].values[0, 0], _grib_value("z", 1000)[::-1] / 9.80665)
    assert "levels 850, 400 hPa dropped (only t, u, z have them)" in ds.attrs["dropped"]
    proc = cli("inspect", str(path))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # no cfgrib traceback, no xarray FutureWarning
    assert "levels [hPa]: 3 (1000, 700, 500)" in proc.stdout
    assert "not read: levels 850, 400 hPa dropped (only t, u, z have them)" in proc.stdout


def test_library_output_only_with_verbose(capsys):
    """The CLI's routing: a library's log record and a Python warning reach stderr with -v
    (and -vv for info), never at the default verbosity."""
    import logging
    import warnings

    from pipeline.report import route_library_output

    try:
        for verbosity, shown in ((0, False), (1, True)):
            route_library_output(verbosity)
            logging.getLogger("cfgrib.dataset").warning("skipping variable: paramId==132")
            with warnings.catch_warnings():
                warnings.simplefilter("always")
                warnings.warn("a FutureWarning of xarray", FutureWarning, stacklevel=1)
            err = capsys.readouterr().err
            assert ("skipping variable" in err) is shown, verbosity
            assert ("a FutureWarning of xarray" in err) is shown, verbosity
    finally:
        logging.captureWarnings(False)
        route_library_output(0)


def test_grib_without_pressure_levels_says_what_it_holds(tmp_path):
    path = write_grib(tmp_path / "sfc.grib", [("2t", None), ("msl", None)], "regular_ll_sfc_grib2")
    with pytest.raises(DataError) as err:
        open_analysis(path)
    text = str(err.value)
    assert "a well-formed GRIB2 file of a kind not read here" in text and "truncated" not in text
    assert "['2t on heightAboveGround', 'msl on meanSea']" in text and "radiosonde files" in text


def test_truncated_grib_reads_the_good_messages_and_names_the_cut_one(tmp_path):
    fields = [("u", 1000), ("v", 1000), ("t", 1000), ("z", 1000), ("u", 850)]
    path = write_grib(tmp_path / "full.grib", fields)
    cut = tmp_path / "cut.grib"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size - 200])
    kind, ds = open_dataset_any(cut)
    assert kind == "analysis" and list(ds["level"].values) == [100000.0]
    assert ds.attrs["skipped"] == "message 5: cut (15 remain)"
    only = tmp_path / "only.grib"
    only.write_bytes(path.read_bytes()[:100])
    with pytest.raises(DataError, match=r"only\.grib: no readable GRIB message \(message 1: "):
        open_analysis(only)


# ----------------------------------------------------------------------------- RAOB

FILL = 99999.0
EPOCH_UNITS = "seconds since (1970-1-1 00:00:0.0)"
SYN_S = 1_750_291_200.0 + 12 * 3600  # 2025-06-19 12 UTC


def write_raob(path: Path, records: list[dict]) -> Path:
    """A NOAA/ESRL RAOB file in the archive's layout: recNum records, manLevel, sigTLevel and
    sigWLevel dims, float levels with _FillValue 99999, times in its bracketed epoch units."""
    n_man, n_sigt, n_sigw = 22, 150, 76
    with netCDF4.Dataset(path, "w", format="NETCDF3_CLASSIC") as nc:
        nc.title = "RAOB data from the NOAA/ESRL radiosonde database (written by a test)"
        nc.createDimension("recNum", None)
        for dim, size in (("manLevel", n_man), ("sigTLevel", n_sigt), ("sigWLevel", n_sigw)):
            nc.createDimension(dim, size)
        nc.createDimension("staNameLen", 6)
        wmo = nc.createVariable("wmoStat", "i4", ("recNum",), fill_value=99999)
        wmo.long_name = "WMO station number"
        name = nc.createVariable("staName", "S1", ("recNum", "staNameLen"))
        name.long_name = "Station Identifier"
        for var, units, long_name in (
            ("staLat", "degree_N", "Station Latitude"),
            ("staLon", "degree_E", "Station Longitude"),
            ("staElev", "meter", "Station Elevation"),
        ):
            v = nc.createVariable(var, "f4", ("recNum",), fill_value=FILL)
            v.units, v.long_name = units, long_name
        for var in ("synTime", "relTime"):
            v = nc.createVariable(var, "f8", ("recNum",), fill_value=FILL)
            v.units = EPOCH_UNITS
            v.long_name = {"synTime": "Synoptic Time", "relTime": "Sounding Release Time"}[var]
        for var in ("numMand", "numSigT", "numSigW"):
            nc.createVariable(var, "i4", ("recNum",), fill_value=99999)
        levels = {
            "prMan": ("manLevel", "hectopascals"),
            "htMan": ("manLevel", "meter"),
            "tpMan": ("manLevel", "kelvin"),
            "tdMan": ("manLevel", "kelvin"),
            "wdMan": ("manLevel", "degree"),
            "wsMan": ("manLevel", "meter/sec"),
            "prSigT": ("sigTLevel", "hectopascals"),
            "tpSigT": ("sigTLevel", "kelvin"),
            "tdSigT": ("sigTLevel", "kelvin"),
            "htSigW": ("sigWLevel", "meter"),
            "wdSigW": ("sigWLevel", "degree"),
            "wsSigW": ("sigWLevel", "meter/sec"),
        }
        for var, (dim, units) in levels.items():
            v = nc.createVariable(var, "f4", ("recNum", dim), fill_value=FILL)
            v.units = units
        for i, rec in enumerate(records):
            wmo[i] = rec["wmo"]
            name[i] = netCDF4.stringtochar(np.array([rec["name"]], dtype="S6"))[0]
            nc["staLat"][i], nc["staLon"][i], nc["staElev"][i] = rec["lat"], rec["lon"], 10.0
            nc["synTime"][i] = rec["syn"]
            nc["relTime"][i] = rec.get("rel", FILL)
            for var, (dim, _) in levels.items():
                size = {"manLevel": n_man, "sigTLevel": n_sigt, "sigWLevel": n_sigw}[dim]
                values = np.full(size, FILL)
                given = np.asarray(rec.get(var, []), dtype=float)
                values[: given.size] = given
                nc[var][i] = values
            nc["numMand"][i] = len(rec["prMan"])
            nc["numSigT"][i] = len(rec.get("prSigT", []))
            nc["numSigW"][i] = len(rec.get("htSigW", []))
    return path


def _record(wmo, name, syn, rel=None, shift=0.0):
    rec = {
        "wmo": wmo,
        "name": name,
        "lat": 39.93,
        "lon": 9.70,
        "syn": syn,
        # mandatory: surface, then 1000 hPa below ground (fill), 850, 700, 500 hPa
        "prMan": [1012.0, 1000.0, 850.0, 700.0, 500.0],
        "htMan": [10.0, FILL, 1500.0, 3100.0, 5800.0],
        "tpMan": [290.0, FILL, 280.0, 272.0, 255.0],
        "wdMan": [270.0, FILL, 180.0, 90.0, 360.0],
        "wsMan": [5.0 + shift, FILL, 10.0, 8.0, 20.0],
        "prSigT": [925.0, 600.0],
        "tpSigT": [283.0, 262.0],
        "htSigW": [900.0, 3100.0, 4500.0],  # 3100 repeats the 700 hPa level
        "wdSigW": [225.0, 90.0, 0.0],
        "wsSigW": [4.0 * np.sqrt(2.0), 8.0, 12.0],
    }
    if rel is not None:
        rec["rel"] = rel
    return rec


def test_raob_many_soundings_merged_by_height(tmp_path):
    records = [
        _record(16546, "LIEE", SYN_S, rel=SYN_S - 3300.0),  # released 11:05
        _record(16546, "LIEE", SYN_S + 43_200.0, shift=1.0),  # no relTime: the synoptic time
        {  # an ascent that was not made: every value fill
            "wmo": 16546,
            "name": "LIEE",
            "lat": 39.93,
            "lon": 9.70,
            "syn": SYN_S + 86_400.0,
            "prMan": [FILL] * 3,
            "htMan": [FILL] * 3,
        },
    ]
    path = write_raob(tmp_path / "raob_16546.cdf", records)
    assert detect_format(path) == "raob"
    skipped: list[str] = []
    first, second = read_raob(path, skipped)
    assert len(read_soundings(path)) == 2 and len(skipped) == 1 and "record 2" in skipped[0]
    assert first.station == "16546 LIEE" and first.format == "raob"
    assert first.station_lat == pytest.approx(39.93) and first.track is None
    assert first.launch_time == np.datetime64("2025-06-19T11:05", "ns")
    assert second.launch_time == np.datetime64("2025-06-20T00:00", "ns")
    p = first.profile
    # mandatory (10, 1500, 3100, 5800) + significant wind (900, 4500): 3100 once, the
    # below-ground 1000 hPa level dropped as missing
    np.testing.assert_allclose(
        p.altitude_m, geometric_altitude_m(np.array([10.0, 900.0, 1500.0, 3100.0, 4500.0, 5800.0]))
    )
    assert first.removed["missing"] == 1
    # wind from 270 at 5: u = +5; from 225 at 4 sqrt 2: u = v = +4; from 180: v = +10;
    # from 90: u = -8; from 0/360: v = -12, -20
    np.testing.assert_allclose(p.u, [5.0, 4.0, 0.0, -8.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(p.v, [0.0, 4.0, 10.0, 0.0, -12.0, -20.0], atol=1e-9)
    # pressure of the significant wind levels log-linear in height between mandatory ones
    z = np.array([10.0, 1500.0, 3100.0, 5800.0])
    lnp = np.log([1012.0, 850.0, 700.0, 500.0])
    expected_900 = 100.0 * np.exp(np.interp(900.0, z, lnp))
    assert p.pressure_pa[1] == pytest.approx(expected_900, rel=1e-3)
    # temperature at 900 m from the mandatory and the 925 hPa significant level, in ln p
    t_900 = np.interp(
        -np.log(expected_900 / 100.0), -np.log([1012.0, 925.0, 850.0]), [290, 283, 280]
    )
    assert p.temperature_k[1] == pytest.approx(t_900, abs=0.05)
    assert second.profile.u[0] == pytest.approx(6.0)


def test_raob_epoch_units_and_missing_variable(tmp_path):
    from pipeline.io.conventions import epoch_of

    assert epoch_of(EPOCH_UNITS, "x") == np.datetime64("1970-01-01", "ns")
    assert epoch_of("seconds since 2000-01-02 03:04:05", "x") == np.datetime64(
        "2000-01-02T03:04:05", "ns"
    )
    with pytest.raises(DataError, match="expected 'seconds since <date>'"):
        epoch_of("hours after noon", "x")
    path = tmp_path / "r.cdf"
    with netCDF4.Dataset(path, "w") as nc:
        nc.createDimension("recNum", 1)
        nc.createDimension("manLevel", 2)
        for var in ("prMan", "htMan", "wdMan", "wsMan"):
            nc.createVariable(var, "f4", ("recNum", "manLevel"))
    with pytest.raises(DataError, match="variables staLat, staLon, synTime, tpMan missing"):
        read_soundings(path)


def test_inspect_raob(tmp_path):
    from pipeline.io.inspect import describe

    path = write_raob(tmp_path / "raob.cdf", [_record(16546, "LIEE", SYN_S, rel=SYN_S - 3300.0)])
    text = describe(path)
    assert "radiosonde, raob" in text and "station 16546 LIEE" in text
    assert "launch 2025-06-19T11:05 UTC" in text


# ----------------------------------------------------------------------------- unknown kinds


@pytest.mark.parametrize(
    "fmt, name", [("NETCDF4", "netCDF-4 (HDF5)"), ("NETCDF3_CLASSIC", "netCDF-3 (classic)")]
)
def test_well_formed_file_of_another_kind(tmp_path, fmt, name):
    """A valid netCDF holding something else (and a time the CF decoder rejects) is called
    what it is, with its variables and the kinds that are read, not "truncated or corrupt"."""
    from pipeline.io.inspect import describe

    path = tmp_path / "ocean.nc"
    with netCDF4.Dataset(path, "w", format=fmt) as nc:
        nc.createDimension("obs", 3)
        t = nc.createVariable("obs_time", "f8", ("obs",))
        t.units = EPOCH_UNITS
        nc.createVariable("sea_salinity", "f4", ("obs",))[:] = [35.0, 35.1, 35.2]
        t[:] = [0.0, 1.0, 2.0]
    with pytest.raises(DataError) as err:
        describe(path)
    text = str(err.value)
    assert "truncated" not in text
    assert f"a well-formed {name} file of a kind not read here" in text
    assert "['obs_time', 'sea_salinity']" in text
    assert "NOAA/ESRL RAOB netCDF" in text and "GRIB" in text


def test_point_profile_says_what_it_lacks(tmp_path):
    """A point profile from a subset service (one position, levels, times): known variables
    but no grid: the message says what gridded and sounding use need."""
    import xarray as xr

    levels = np.array([100000.0, 85000.0, 50000.0])
    ds = xr.Dataset(
        {
            name: (("time", "isobaric"), np.ones((2, 3)), {"units": units})
            for name, units in (("u", "m/s"), ("v", "m/s"), ("t", "K"), ("gh", "gpm"))
        },
        coords={
            "time": np.array(["2024-01-01T00", "2024-01-01T06"], dtype="datetime64[ns]"),
            "isobaric": ("isobaric", levels, {"units": "Pa"}),
            "latitude": ((), 39.9, {"units": "degrees_north"}),
            "longitude": ((), 9.7, {"units": "degrees_east"}),
        },
    )
    ds.to_netcdf(tmp_path / "point.nc")
    with pytest.raises(DataError) as err:
        open_analysis(tmp_path / "point.nc")
    text = str(err.value)
    assert "point.nc: a point profile (positions ['latitude', 'longitude'] without a lat x" in text
    assert "a grid of at least 2 x 2 points; a sounding needs one of: ARM sonde" in text
