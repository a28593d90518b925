"""Forecast globs of one GRIB file per step (GFS, ECMWF open data, any naming) assemble into
runs from the messages' own keys; scanning order, 0..360 longitudes, multi-field messages."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import DataError
from pipeline.io import inspect
from pipeline.io.readers import open_analysis, open_dataset_any, open_forecast
from pipeline.report import Reporter

eccodes = pytest.importorskip("eccodes")

LEVELS_HPA = (1000, 500)
SHORT = ("u", "v", "t", "gh")


def value(short: str, level: int, init_h: int, step_h: int) -> np.ndarray:
    """The field written, rows north to south (42, 41, 40 N), columns 358..1 E."""
    base = {"u": 10.0, "v": -5.0, "t": 250.0, "gh": 5000.0}[short]
    grid = np.arange(12.0).reshape(3, 4)
    return base + level / 100.0 + init_h + step_h / 10.0 + grid


def _message(short, level, init_h, step_h, south_first):
    h = eccodes.codes_grib_new_from_samples("regular_ll_pl_grib2")
    lat0, lat1 = (40.0, 42.0) if south_first else (42.0, 40.0)
    for key, v in (
        ("Ni", 4),
        ("Nj", 3),
        ("jScansPositively", int(south_first)),
        ("latitudeOfFirstGridPointInDegrees", lat0),
        ("latitudeOfLastGridPointInDegrees", lat1),
        ("longitudeOfFirstGridPointInDegrees", 358.0),
        ("longitudeOfLastGridPointInDegrees", 1.0),
        ("iDirectionIncrementInDegrees", 1.0),
        ("jDirectionIncrementInDegrees", 1.0),
        ("dataDate", 20240603),
        ("dataTime", init_h * 100),
        ("typeOfLevel", "isobaricInhPa"),
        ("level", level),
        ("shortName", short),
        ("forecastTime", step_h),
    ):
        eccodes.codes_set(h, key, v)
    values = value(short, level, init_h, step_h)
    eccodes.codes_set_values(h, (values[::-1] if south_first else values).ravel())
    return h


def write_step(path: Path, init_h: int, step_h: int, *, south_first=False, multi=False) -> Path:
    """One run's step: u, v, t, gh on LEVELS_HPA; ``multi``: u and v of a level in one
    multi-field message (and t and gh in another)."""
    with open(path, "wb") as fh:
        for level in LEVELS_HPA:
            handles = [_message(s, level, init_h, step_h, south_first) for s in SHORT]
            if multi:
                for pair in (handles[:2], handles[2:]):
                    m = eccodes.codes_grib_multi_new()
                    for h in pair:
                        eccodes.codes_grib_multi_append(h, 4, m)
                    eccodes.codes_grib_multi_write(m, fh)
                    eccodes.codes_grib_multi_release(m)
            else:
                for h in handles:
                    eccodes.codes_write(h, fh)
            for h in handles:
                eccodes.codes_release(h)
    return path


@pytest.fixture(scope="module")
def step_files(tmp_path_factory) -> Path:
    """Two runs (00 and 12 UTC) of steps 0, 3, 6 h, named as GFS, ECMWF open data and
    arbitrarily, some scanned south to north, one with multi-field messages."""
    folder = tmp_path_factory.mktemp("steps")
    write_step(folder / "gfs.t00z.pgrb2.0p25.f000", 0, 0)
    write_step(folder / "gfs.t00z.pgrb2.0p25.f003", 0, 3, south_first=True)
    write_step(folder / "gfs.t00z.pgrb2.0p25.f006", 0, 6, multi=True)
    write_step(folder / "20240603120000-0h-oper-fc.grib2", 12, 0, south_first=True)
    write_step(folder / "20240603120000-3h-oper-fc.grib2", 12, 3)
    write_step(folder / "zz-any-name.grb", 12, 6)
    return folder


def test_steps_assemble_into_runs(step_files):
    ds = open_forecast(str(step_files / "*"))
    assert list(ds["init"].values) == [
        np.datetime64("2024-06-03T00:00", "ns"),
        np.datetime64("2024-06-03T12:00", "ns"),
    ]
    assert list(ds["step"].values / np.timedelta64(1, "h")) == [0, 3, 6]
    np.testing.assert_allclose(ds["lon"].values, [-2, -1, 0, 1])
    np.testing.assert_allclose(ds["lat"].values, [40, 41, 42])
    for i, init_h in enumerate((0, 12)):
        for j, step_h in enumerate((0, 3, 6)):
            for k, level in enumerate(LEVELS_HPA):
                for name, short in (("u", "u"), ("v", "v"), ("t", "t"), ("zg", "gh")):
                    expected = value(short, level, init_h, step_h)[::-1]  # lat ascending
                    got = ds[name].values[i, j, k]
                    np.testing.assert_allclose(got, expected, rtol=1e-5, err_msg=f"{name}")


def test_multi_field_messages(step_files):
    kind, ds = open_dataset_any(step_files / "gfs.t00z.pgrb2.0p25.f006")
    assert kind == "forecast" and set(ds.data_vars) == {"u", "v", "t", "zg"}
    np.testing.assert_allclose(ds["v"].values[0, 0, 1], value("v", 500, 0, 6)[::-1], rtol=1e-5)


def test_a_step_zero_file_alone_is_an_analysis(step_files):
    ds = open_analysis(step_files / "gfs.t00z.pgrb2.0p25.f000")
    assert ds.sizes["time"] == 1


def test_inspect_shows_the_runs(step_files, capsys):
    glob = str(step_files / "*")
    inspect.run([glob], Reporter())
    out = capsys.readouterr().out
    assert f"{glob}: 6 files -> 2 forecast run(s)" in out
    assert "run 2024-06-03T00:00: steps [h] 3 (0, 3, 6)" in out
    assert "run 2024-06-03T12:00: steps [h] 3 (0, 3, 6)" in out


def test_real_gfs_step_files(real_samples):
    """NOMADS subset, one file per step, rows south to north, u, v on 31 levels, t, gh on 33."""
    ds = open_forecast(sorted((real_samples / "nomads").glob("gfs.20200815.t12z.pgrb2.0p25.f*")))
    assert list(ds["init"].values) == [np.datetime64("2020-08-15T12:00", "ns")]
    assert list(ds["step"].values / np.timedelta64(1, "h")) == [0, 6]
    assert ds.sizes["level"] == 31 and ds["level"].values[0] == 100000.0
    assert ds["lat"].values[0] == 48.0 and ds["lat"].values[-1] == 56.0
    z500 = ds["zg"].sel(level=50000.0).values
    assert 5400 < z500.min() and z500.max() < 6000


def test_inspect_one_level_file_says_what_it_lacks(tmp_path, capsys):
    path = tmp_path / "one.grib"
    with open(path, "wb") as fh:
        for short in SHORT:
            h = _message(short, 500, 0, 0, False)
            eccodes.codes_write(h, fh)
            eccodes.codes_release(h)
    with pytest.raises(DataError) as err:
        inspect.run([str(path)], Reporter())
    assert "levels [hPa]: 1 (500)" in capsys.readouterr().out
    assert str(err.value) == (
        f"{path}: not usable: 1 pressure level: build-db, optimize and verify-sounding "
        "need at least 2 pressure levels and a grid of at least 2 x 2 points"
    )
