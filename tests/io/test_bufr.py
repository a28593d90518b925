"""BUFR TEMP and high-resolution radiosonde reports, written at test time with ecCodes from its
own BUFR4 sample and the WMO templates 309052 (TEMP), 309056 and 309057 (high resolution)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.atmosphere.standard import geometric_altitude_m
from pipeline.errors import DataError
from pipeline.io import inspect
from pipeline.io.inspect import describe_sounding
from pipeline.io.soundings import detect_format, read_soundings, wind_components
from pipeline.report import Reporter

eccodes = pytest.importorskip("eccodes")

LEVELS = {
    "timePeriod": [0, 300, 600, 1100, 1800],
    "pressure": [100000.0, 85000, 70000, 50000, 30000],
    "nonCoordinateGeopotentialHeight": [100, 1500, 3000, 5600, 9200],
    "latitudeDisplacement": [0, 0.01, 0.02, 0.03, 0.05],
    "longitudeDisplacement": [0, 0.02, 0.05, 0.1, 0.2],
    "airTemperature": [288.0, 280, 270, 252, 228],
    "windDirection": [270, 270, 260, 250, 250],
    "windSpeed": [5.0, 10, 15, 25, 35],
}


def report(**change) -> dict:
    """One ascent: station 16560, launched 2024-01-20 05:30 UTC at 39.9 N 9.7 E."""
    return {"block": 16, "number": 560, "launch": (2024, 1, 20, 5, 30, 0)} | LEVELS | change


def write_temp(path: Path, reports: list[dict], template: int = 309052) -> Path:
    """One BUFR4 message (one subset) per report, from ecCodes' BUFR4 sample."""
    with open(path, "wb") as fh:
        for rep in reports:
            h = eccodes.codes_bufr_new_from_samples("BUFR4")
            eccodes.codes_set(h, "masterTablesVersionNumber", 38)
            eccodes.codes_set(h, "dataCategory", rep.get("category", 2))
            n = len(rep["pressure"])
            eccodes.codes_set_array(h, "inputExtendedDelayedDescriptorReplicationFactor", [n])
            eccodes.codes_set_array(h, "inputDelayedDescriptorReplicationFactor", [0])
            eccodes.codes_set(h, "unexpandedDescriptors", template)
            eccodes.codes_set(h, "#1#blockNumber", rep["block"])
            eccodes.codes_set(h, "#1#stationNumber", rep["number"])
            for key, value in zip(
                ("year", "month", "day", "hour", "minute", "second"), rep["launch"], strict=True
            ):
                eccodes.codes_set(h, f"#1#{key}", value)
            eccodes.codes_set(h, "#1#latitude", 39.9)
            eccodes.codes_set(h, "#1#longitude", 9.7)
            for key in LEVELS:
                values = np.asarray(rep[key], dtype=float)
                values = np.where(np.isfinite(values), values, eccodes.CODES_MISSING_DOUBLE)
                eccodes.codes_set_array(h, key, values)
            eccodes.codes_set(h, "pack", 1)
            eccodes.codes_write(h, fh)
            eccodes.codes_release(h)
    return path


@pytest.mark.parametrize("template", [309052, 309056, 309057])
def test_temp_and_high_resolution_reports(tmp_path, template):
    later = report(launch=(2024, 1, 20, 11, 30, 0))
    path = write_temp(tmp_path / "temp.bufr", [report(), later], template)
    assert detect_format(path) == "bufr-temp"
    first, second = read_soundings(path)
    assert first.station == "16560" and first.format == "bufr-temp"
    assert first.launch_time == np.datetime64("2024-01-20T05:30", "ns")
    assert second.launch_time == np.datetime64("2024-01-20T11:30", "ns")
    p = first.profile
    np.testing.assert_allclose(
        p.altitude_m, geometric_altitude_m(LEVELS["nonCoordinateGeopotentialHeight"])
    )
    np.testing.assert_allclose(p.pressure_pa, LEVELS["pressure"])
    np.testing.assert_allclose(p.temperature_k, LEVELS["airTemperature"])
    u, v = wind_components(LEVELS["windDirection"], LEVELS["windSpeed"])
    np.testing.assert_allclose(p.u, u, atol=1e-9)
    np.testing.assert_allclose(p.v, v, atol=1e-9)
    t = first.track
    assert first.positions == "measured"
    np.testing.assert_allclose(t.lat, 39.9 + np.array(LEVELS["latitudeDisplacement"]), atol=1e-5)
    np.testing.assert_allclose(t.lon, 9.7 + np.array(LEVELS["longitudeDisplacement"]), atol=1e-5)
    assert t.time[-1] - t.time[0] == np.timedelta64(1800, "s")


def test_temp_without_displacements_gets_a_wind_track_and_filled_heights(tmp_path):
    """TEMP converted from the alphanumeric code: no displacements, heights on the standard
    levels only; the track is rebuilt from the winds over the elapsed times."""
    nan = float("nan")
    rep = report(
        latitudeDisplacement=[nan] * 5,
        longitudeDisplacement=[nan] * 5,
        nonCoordinateGeopotentialHeight=[100, 1500, nan, 5600, 9200],
    )
    (s,) = read_soundings(write_temp(tmp_path / "tac.bufr", [rep]))
    assert s.positions.startswith("reconstructed from the reported winds")
    assert len(s.profile.altitude_m) == 5
    assert 1500 < s.profile.altitude_m[2] < 5600


def test_bad_report_named_good_ones_read(tmp_path):
    one_level = {k: v[:1] for k, v in LEVELS.items()}
    path = write_temp(tmp_path / "mixed.bufr", [report(), report(**one_level), report()])
    skipped: list[str] = []
    soundings = read_soundings(path, skipped)
    assert len(soundings) == 2
    assert len(skipped) == 1 and skipped[0].startswith("message 2: ")
    assert "bad records left out: 1: message 2: " in describe_sounding(path)


def test_cut_file_keeps_the_complete_messages(tmp_path):
    path = write_temp(tmp_path / "full.bufr", [report(), report()])
    cut = tmp_path / "cut.bufr"
    cut.write_bytes(path.read_bytes()[:-30])
    skipped: list[str] = []
    (s,) = read_soundings(cut, skipped)
    assert s.station == "16560" and len(skipped) == 1 and skipped[0].startswith("message 2: ")
    single = write_temp(tmp_path / "single.bufr", [report()])
    only = tmp_path / "only.bufr"
    only.write_bytes(single.read_bytes()[:-30])
    with pytest.raises(DataError, match=r"only\.bufr: no usable sounding in 1 records \(message 1"):
        read_soundings(only)


def test_bufr_of_another_kind_says_what_it_is(tmp_path):
    path = write_temp(tmp_path / "synop.bufr", [report(category=0)])
    with pytest.raises(DataError, match=r"synop\.bufr: a well-formed BUFR file of a kind not"):
        read_soundings(path)


def test_inspect(tmp_path, capsys):
    path = write_temp(tmp_path / "temp.bufr", [report(), report()], 309057)
    inspect.run([str(path)], Reporter())
    out = capsys.readouterr().out
    assert f"{path}: radiosonde, bufr-temp, 2 soundings (first shown)" in out
    assert "track: 5 GPS fixes over 30 min" in out


def test_verify_sounding_and_season_take_bufr(tmp_path):
    """A high-resolution report whose displacements are its own winds integrated (10 m/s
    from the west, 5 m/s ascent): verify-sounding with its own winds finds ~zero error, and a
    glob of two such files makes the season summary."""
    from pipeline.constants import R_EARTH_M
    from pipeline.stages import verify_sounding as vs
    from tests.verification.test_verify_sounding import _cfg, _rep, _write_stats

    z = np.arange(100.0, 15_100.0, 250.0)
    t = (z - z[0]) / 5.0
    dlon = np.rad2deg(10.0 * t / (R_EARTH_M * np.cos(np.deg2rad(39.9))))
    levels = {
        "timePeriod": t,
        "pressure": 100000.0 * np.exp(-z / 7000.0),
        "nonCoordinateGeopotentialHeight": z,
        "latitudeDisplacement": np.zeros_like(z),
        "longitudeDisplacement": dlon,
        "airTemperature": 288.0 - 0.0065 * z,
        "windDirection": np.full_like(z, 270.0),
        "windSpeed": np.full_like(z, 10.0),
    }
    folder = tmp_path / "in"
    folder.mkdir()
    write_temp(folder / "a.bufr", [report(**levels)], 309057)
    write_temp(folder / "b.bufr", [report(**levels, launch=(2024, 1, 21, 5, 30, 0))], 309057)
    _write_stats(tmp_path / "out", std_low=0.2, std_high=0.5)
    rep = _rep()
    written = vs.run(_cfg(tmp_path / "out"), rep, sounding=str(folder / "*.bufr"), wind="sounding")
    table = pd.read_csv(tmp_path / "out" / "verify" / "a.csv")
    assert len(table) > 40 and (table["error_m"] < 50.0).all()
    assert tmp_path / "out" / "verify" / "summary.csv" in written
