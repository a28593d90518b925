"""Radiosonde readers: real ARM and Wyoming files, IGRA2 files written to the published format,
removed-row accounting, the wind convention, and ProfileField."""

from __future__ import annotations

from pathlib import Path

import netCDF4
import numpy as np
import pytest

from pipeline.atmosphere.sounding_field import ProfileField
from pipeline.atmosphere.standard import geometric_altitude_m, geopotential_altitude_m
from pipeline.errors import DataError
from pipeline.io.inspect import describe_sounding
from pipeline.io.soundings import (
    Profile,
    detect_format,
    open_sounding,
    read_soundings,
    wind_components,
)

ARM_FILE = "soundings/bnfsondewnpnM1.b1.20250619.053000.cdf"
KT = 1852.0 / 3600.0  # one knot in m/s, written out independently of the reader

QC_ATTRS = {
    "flag_method": "bit",
    "bit_1_description": "Value is equal to missing_value.",
    "bit_1_assessment": "Bad",
    "bit_2_description": "Value is less than valid_min.",
    "bit_2_assessment": "Bad",
    "bit_3_description": "Value is greater than valid_max.",
    "bit_3_assessment": "Bad",
    "bit_4_description": "Difference exceeds valid_delta.",
    "bit_4_assessment": "Indeterminate",
}


def write_arm(
    path: Path,
    t_s,
    lat,
    lon,
    alt_m,
    u,
    v,
    *,
    pres_hpa=None,
    tdry_c=None,
    qc: dict | None = None,
    base_time: int = 1_750_291_200,
) -> Path:
    """A small ARM sondewnpn-style netCDF3 file (the variables and attributes of the real one)."""
    n = len(t_s)
    pres_hpa = 1000.0 * np.exp(-np.asarray(alt_m) / 7000.0) if pres_hpa is None else pres_hpa
    tdry_c = 15.0 - 0.0065 * np.asarray(alt_m) if tdry_c is None else tdry_c
    with netCDF4.Dataset(path, "w", format="NETCDF3_64BIT_OFFSET") as nc:
        nc.site_id, nc.facility_id = "tst", "X1"
        nc.createDimension("time", None)
        bt = nc.createVariable("base_time", "i4")
        bt.units = "seconds since 1970-1-1 0:00:00 0:00"
        bt.assignValue(base_time)
        to = nc.createVariable("time_offset", "f8", ("time",))
        to.units = "seconds since base"
        to[:] = t_s
        spec = {
            "pres": ("hPa", pres_hpa),
            "tdry": ("degC", tdry_c),
            "u_wind": ("m/s", u),
            "v_wind": ("m/s", v),
            "lat": ("degree_N", lat),
            "lon": ("degree_E", lon),
            "alt": ("m", alt_m),
        }
        for name, (units, values) in spec.items():
            var = nc.createVariable(name, "f4", ("time",))
            var.units = units
            var.missing_value = np.float32(-9999.0)
            var[:] = np.asarray(values, dtype=np.float64)
            if name in ("pres", "tdry", "u_wind", "v_wind"):
                q = nc.createVariable(f"qc_{name}", "i4", ("time",))
                q.setncatts(QC_ATTRS)
                q[:] = (qc or {}).get(name, np.zeros(n, dtype=int))
    return path


# ----------------------------------------------------------------------------- ARM, real


def test_arm_real_file(real_samples):
    s = open_sounding(real_samples / ARM_FILE)
    assert s.format == "arm" and s.station == "bnf M1"
    assert s.launch_time == np.datetime64("2025-06-19T05:30:00", "ns")
    assert len(s.track.time) == len(s.profile.altitude_m) == 4998  # nothing flagged or missing
    assert sum(s.removed.values()) == 0
    # first sample exactly as stored: 983.3 hPa, 20.7 C, GPS 306.1 m
    assert s.profile.pressure_pa[0] == pytest.approx(98330.0, abs=1.0)
    assert s.profile.temperature_k[0] == pytest.approx(293.85, abs=1e-3)
    assert s.track.altitude_m[0] == pytest.approx(306.1, abs=0.05)
    assert s.track.altitude_m[-1] == pytest.approx(28464.7, abs=0.05)
    assert (s.track.time[-1] - s.track.time[0]) / np.timedelta64(1, "s") == 4997.0
    assert np.all(np.diff(s.profile.altitude_m) > 0)
    text = describe_sounding(real_samples / ARM_FILE)
    assert "arm" in text and "4998 GPS fixes" in text


def test_arm_removed_rows_by_reason(tmp_path):
    n = 12
    t = np.arange(n, dtype=float)
    alt = 300.0 + 5.0 * t
    alt[10:] = [340.0, 330.0]  # descent after the top (row 9)
    lat = 34.0 + 1e-5 * t
    lon = -87.0 + 1e-5 * t
    u = np.full(n, 3.0)
    v = np.full(n, -2.0)
    u[2] = -9999.0  # missing wind: removed as missing even though qc bit 1 is set
    tdry = 15.0 - 0.0065 * alt
    tdry[5] = -9999.0  # missing temperature inside the profile: filled, kept
    lat[7], lon[7], alt[7] = lat[6], lon[6], alt[6]  # a held GPS fix: dropout
    qc_u = np.zeros(n, dtype=int)
    qc_u[2] = 1
    qc_u[4] = 1 << 2  # value > valid_max: Bad
    qc_u[8] = 1 << 3  # valid_delta exceeded: Indeterminate, kept
    path = write_arm(
        tmp_path / "tstsondewnpnX1.b1.cdf", t, lat, lon, alt, u, v, tdry_c=tdry, qc={"u_wind": qc_u}
    )
    s = open_sounding(path)
    assert s.removed == {
        "missing": 1,
        "qc_flagged": 1,
        "dropout": 1,
        "not_ascending": 0,
        "descent": 2,
    }
    assert s.filled == 1
    kept_t = (s.track.time - s.track.time[0]) / np.timedelta64(1, "s")
    assert list(kept_t) == [0, 1, 3, 5, 6, 8, 9]
    # the filled temperature is the linear interpolation in altitude (15 - 0.0065 z)
    assert s.profile.temperature_k[3] == pytest.approx(273.15 + 15.0 - 0.0065 * 325.0, abs=1e-3)


def test_arm_no_usable_rows(tmp_path, cli):
    n = 5
    t = np.arange(n, dtype=float)
    path = write_arm(
        tmp_path / "badsondewnpn.cdf",
        t,
        34 + 0 * t,
        -87 + 0 * t,
        300 + 5 * t,
        np.full(n, 3.0),
        np.full(n, 1.0),
        qc={"v_wind": np.full(n, 4)},
    )
    with pytest.raises(DataError, match="no usable sounding rows.*qc_flagged 5"):
        open_sounding(path)
    proc = verify_sounding_cli(cli, tmp_path, path)
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: ") and "no usable sounding rows" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_arm_missing_variable(tmp_path):
    path = tmp_path / "x.cdf"
    with netCDF4.Dataset(path, "w", format="NETCDF3_64BIT_OFFSET") as nc:
        nc.createDimension("time", 3)
        for name in ("base_time", "time_offset", "u_wind", "v_wind"):
            nc.createVariable(name, "f8", ("time",))[:] = 0.0
    with pytest.raises(DataError, match="variables lat, lon, alt, pres, tdry missing"):
        open_sounding(path)


# ----------------------------------------------------------------------------- Wyoming


def test_wyoming_values_as_printed(real_samples):
    s = open_sounding(real_samples / "soundings/jan20_sounding.txt")
    assert s.format == "wyoming" and s.track is None
    assert s.removed["missing"] == 1  # the 1000 hPa line below ground (-7 m, no data)
    p = s.profile
    assert len(p.altitude_m) == 73
    # " 925.0    798    3.4   -2.6     65   3.43    340     32 ..."
    # HGHT is geopotential height; altitude_m is geometric (US76 Eq. 18), as for gridded zg
    z = geopotential_altitude_m(p.altitude_m)
    assert p.altitude_m[np.flatnonzero(np.isclose(z, 798.0))[0]] == pytest.approx(798.1, abs=0.05)
    i = int(np.flatnonzero(np.isclose(z, 798.0))[0])
    assert p.pressure_pa[i] == 92500.0
    assert p.temperature_k[i] == pytest.approx(276.55)
    assert p.u[i] == pytest.approx(32 * KT * np.sin(np.radians(20.0)), abs=1e-9)  # 5.63 m/s
    assert p.v[i] == pytest.approx(-32 * KT * np.cos(np.radians(20.0)), abs=1e-9)
    # " 877.9   1219    0.4   -3.2  ...      0     48": wind from the north blows south
    i = int(np.flatnonzero(np.isclose(z, 1219.0))[0])
    assert p.u[i] == pytest.approx(0.0, abs=1e-12) and p.v[i] == pytest.approx(-48 * KT)
    # last line " 100.0  16310  -62.5 ...    285     36"
    assert z[-1] == pytest.approx(16310.0) and p.pressure_pa[-1] == 10000.0
    assert p.altitude_m[-1] == pytest.approx(16310.0 * 6356766.0 / (6356766.0 - 16310.0))
    assert np.hypot(p.u[-1], p.v[-1]) == pytest.approx(36 * KT)


def test_wyoming_may4_spot_rows(real_samples):
    p = open_sounding(real_samples / "soundings/may4_sounding.txt").profile
    # " 300.0   9330  -43.5  -47.6 ...    245     38": from the WSW, so blowing to the ENE
    i = int(np.flatnonzero(np.isclose(geopotential_altitude_m(p.altitude_m), 9330.0))[0])
    assert p.temperature_k[i] == pytest.approx(229.65)
    assert p.u[i] == pytest.approx(38 * KT * np.sin(np.radians(65.0)), abs=1e-9)  # +17.7
    assert p.v[i] == pytest.approx(38 * KT * np.cos(np.radians(65.0)), abs=1e-9)  # +8.26
    assert p.u[i] > 0 and p.v[i] > 0


WYOMING_HTML = """<HTML><TITLE>University of Wyoming - Radiosonde Data</TITLE>
<BODY BGCOLOR="white"><H2>72357 OUN Norman Observations at 12Z 04 May 1999</H2>
<PRE>
-----------------------------------------------------------------------------
   PRES   HGHT   TEMP   DWPT   RELH   MIXR   DRCT   SKNT   THTA   THTE   THTV
    hPa     m      C      C      %    g/kg    deg   knot     K      K      K
-----------------------------------------------------------------------------
  965.0    357   21.4   19.0     86  14.53    270     10  294.6  336.7  297.2
  925.0    706   18.6   16.9     90  13.09    180     20  295.2  333.4  297.5
  850.0   1414   14.0   13.0     94  11.28     90     40  297.6  330.8  299.6
  800.0   1930
</PRE><H3>Station information and sounding indices</H3><PRE>
                         Station identifier: OUN
                             Station number: 72357
                           Observation time: 990504/1200
                           Station latitude: 35.18
                          Station longitude: -97.44
</PRE>
"""


def test_wyoming_html_and_convention(tmp_path):
    path = tmp_path / "oun.html"
    path.write_text(WYOMING_HTML)
    assert detect_format(path) == "wyoming"
    s = open_sounding(path)
    assert s.station == "72357 OUN"
    assert s.launch_time == np.datetime64("1999-05-04T12:00", "ns")
    assert (s.station_lat, s.station_lon) == (35.18, -97.44)
    p = s.profile
    assert s.removed["missing"] == 1 and len(p.altitude_m) == 3
    # from 270 (west): u > 0; from 180 (south): v > 0; from 90 (east): u < 0
    np.testing.assert_allclose(p.u, [10 * KT, 0.0, -40 * KT], atol=1e-9)
    np.testing.assert_allclose(p.v, [0.0, 20 * KT, 0.0], atol=1e-9)


def test_wyoming_page_of_several_ascents_keeps_the_good_ones(tmp_path):
    second = WYOMING_HTML.replace("12Z 04 May 1999", "00Z 05 May 1999").replace(
        "  925.0    706   18.6", "  925.0    706   1x.6"
    )
    third = WYOMING_HTML.replace("12Z 04 May 1999", "12Z 05 May 1999")
    path = tmp_path / "oun.html"
    path.write_text(WYOMING_HTML + second + third)
    skipped: list[str] = []
    first, last = read_soundings(path, skipped)
    assert first.launch_time == np.datetime64("1999-05-04T12:00", "ns")
    assert last.launch_time == np.datetime64("1999-05-05T12:00", "ns")
    assert skipped == ["ascent 2 (line 20): row 27, column TEMP: expected a number, got '1x.6'"]


def test_wind_components_convention():
    u, v = wind_components([0.0, 90.0, 180.0, 270.0], 10.0)
    np.testing.assert_allclose(u, [0, -10, 0, 10], atol=1e-12)
    np.testing.assert_allclose(v, [-10, 0, 10, 0], atol=1e-12)


# ----------------------------------------------------------------------------- IGRA2


def _igra_raw_header(station, y, m, d, h, rel, numlev, lat, lon):
    # igra2-data-format.txt: HEADREC 1, ID 2-12, YEAR 14-17, MONTH 19-20, DAY 22-23,
    # HOUR 25-26, RELTIME 28-31, NUMLEV 33-36, P_SRC 38-45, NP_SRC 47-54, LAT 56-62, LON 64-71
    return (
        f"#{station:<11s} {y:4d} {m:02d} {d:02d} {h:02d} {rel:04d} {numlev:4d} "
        f"{'ncdc-gts':<8s} {'ncdc-gts':<8s} {lat:7d} {lon:8d}"
    )


def _igra_raw_level(etime, press, gph, temp, wdir, wspd, lt="21", flags="BBB"):
    # LVLTYP1 1, LVLTYP2 2, ETIME 4-8, PRESS 10-15, PFLAG 16, GPH 17-21, ZFLAG 22, TEMP 23-27,
    # TFLAG 28, RH 29-33, DPDP 35-39, WDIR 41-45, WSPD 47-51
    return (
        f"{lt} {etime:5d} {press:6d}{flags[0]}{gph:5d}{flags[1]}{temp:5d}{flags[2]}"
        f"{-9999:5d} {-9999:5d} {wdir:5d} {wspd:5d}"
    )


def test_igra2_raw(tmp_path):
    levels = [
        _igra_raw_level(0, 101300, 10, 152, 270, 50, lt="21"),  # surface, from W, 5 m/s
        _igra_raw_level(130, 100000, 112, 141, 180, 80, lt="10"),  # from S, 8 m/s
        _igra_raw_level(400, 92500, 760, 95, -9999, -9999),  # no wind: missing
        _igra_raw_level(700, -9999, 1500, -9999, 90, 120, lt="30"),  # wind-only level: p/T filled
        _igra_raw_level(900, 85000, 1457, -8888, 0, 100),  # not above 1500 m
        _igra_raw_level(1000, 70000, 3012, -8888, 0, -8888),  # wind removed by QC
        _igra_raw_level(1200, 50000, 5574, -211, 360, 250),  # from N, 25 m/s
    ]
    text = (
        "\n".join(
            [
                _igra_raw_header("USM00072357", 1999, 5, 4, 0, 2315, len(levels), 351800, -974400),
                *levels,
                _igra_raw_header("USM00072357", 1999, 5, 4, 12, 1115, 2, 351800, -974400),
                _igra_raw_level(0, 96500, 357, 214, 270, 30),
                _igra_raw_level(60, 92500, 706, 186, 270, 40),
            ]
        )
        + "\n"
    )
    path = tmp_path / "USM00072357-data.txt"
    path.write_text(text)
    assert detect_format(path) == "igra2-raw"
    both = read_soundings(path)
    assert len(both) == 2
    s = both[0]
    assert s.station == "USM00072357" and (s.station_lat, s.station_lon) == (35.18, -97.44)
    assert s.launch_time == np.datetime64("1999-05-03T23:15", "ns")  # released the day before
    assert s.removed == {
        "missing": 1,
        "qc_flagged": 1,
        "dropout": 0,
        "not_ascending": 1,
        "descent": 0,
    }
    p = s.profile
    np.testing.assert_allclose(geopotential_altitude_m(p.altitude_m), [10, 112, 1500, 5574])
    np.testing.assert_allclose(p.u, [5.0, 0.0, -12.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(p.v, [0.0, 8.0, 0.0, -25.0], atol=1e-9)
    np.testing.assert_allclose(p.temperature_k[[0, 1, 3]], [288.35, 287.25, 252.05])
    # the wind-only level: T linear in altitude between 112 m and 5574 m; p log-linear between
    # the nearest levels with a pressure (1457 m, whose wind is later dropped, and 5574 m)
    z = p.altitude_m
    w = (z[2] - z[1]) / (z[3] - z[1])
    assert p.temperature_k[2] == pytest.approx(287.25 + w * (252.05 - 287.25))
    z1457 = geometric_altitude_m(1457.0)
    w = (z[2] - z1457) / (z[3] - z1457)
    assert p.pressure_pa[2] == pytest.approx(np.exp(np.log(85000) + w * np.log(50000 / 85000)))
    assert s.filled == 1
    later = open_sounding(path, launch="1999-05-04T12:00")
    assert later.launch_time == np.datetime64("1999-05-04T11:15", "ns")


def _igra_derived_line(press, repgph, calcgph, temp_k10, u10, v10):
    # igra2-derived-format.txt: 19 fields of 7 columns separated by a blank: PRESS 1-7,
    # REPGPH 9-15, CALCGPH 17-23, TEMP 25-31, ..., UWND 113-119, VWND 129-135
    fields = [press, repgph, calcgph, temp_k10] + [-99999] * 10 + [u10, -99999, v10, -99999, -99999]
    return " ".join(f"{x:7d}" for x in fields)


def test_igra2_derived(tmp_path):
    header = "#USM00072357 2007 01 17 00 2330    3" + "".join(f"{-99999:6d}" for _ in range(20))
    lines = [
        header,
        _igra_derived_line(97000, 357, 360, 2850, 31, -12),
        _igra_derived_line(85000, -99999, 1480, 2760, 105, 20),
        _igra_derived_line(50000, 5600, 5610, 2520, 250, -40),
    ]
    path = tmp_path / "USM00072357-drvd.txt"
    path.write_text("\n".join(lines) + "\n")
    assert detect_format(path) == "igra2-derived"
    s = open_sounding(path)
    p = s.profile
    # reported height, else the calculated one
    np.testing.assert_allclose(geopotential_altitude_m(p.altitude_m), [357, 1480, 5600])
    np.testing.assert_allclose(p.pressure_pa, [97000, 85000, 50000])
    np.testing.assert_allclose(p.temperature_k, [285.0, 276.0, 252.0])
    np.testing.assert_allclose(p.u, [3.1, 10.5, 25.0])
    np.testing.assert_allclose(p.v, [-1.2, 2.0, -4.0])


def test_igra2_truncated(tmp_path):
    path = tmp_path / "USM00072357-data.txt"
    path.write_text(
        _igra_raw_header("USM00072357", 1999, 5, 4, 0, 2315, 5, 351800, -974400)
        + "\n"
        + _igra_raw_level(0, 96500, 357, 214, 270, 30)
        + "\n"
    )
    with pytest.raises(DataError, match="no usable sounding in 1 records .*header says 5 levels"):
        open_sounding(path)


def test_igra2_cut_last_record_keeps_the_others(tmp_path):
    """A station file whose last sounding is cut: the complete ones are read, the cut one is
    named with why."""
    good = [
        _igra_raw_level(0, 96500, 357, 214, 270, 30),
        _igra_raw_level(600, 85000, 1480, 120, 250, 100),
        _igra_raw_level(1500, 50000, 5600, -200, 260, 250),
    ]
    path = tmp_path / "USM00072357-data.txt"
    path.write_text(
        "\n".join(
            [
                _igra_raw_header("USM00072357", 1999, 5, 4, 0, 2315, 3, 351800, -974400),
                *good,
                _igra_raw_header("USM00072357", 1999, 5, 4, 12, 1115, 3, 351800, -974400),
                *good,
                _igra_raw_header("USM00072357", 1999, 5, 5, 0, 2315, 3, 351800, -974400),
                good[0],
            ]
        )
        + "\n"
    )
    skipped: list[str] = []
    soundings = read_soundings(path, skipped)
    assert [str(s.launch_time)[:13] for s in soundings] == ["1999-05-03T23", "1999-05-04T11"]
    assert skipped == [
        "sounding USM00072357 1999 05 05 00: header says 3 levels, found 1 (cut short)"
    ]


def test_igra2_derived_real_cut_file(real_samples):
    """The real derived-format station file, whose last record is cut."""
    path = real_samples / "soundings" / "USM00070026-drvd.txt"
    skipped: list[str] = []
    soundings = read_soundings(path, skipped)
    assert len(soundings) >= 1 and all(s.format == "igra2-derived" for s in soundings)
    assert len(skipped) == 1 and "header says 92 levels, found 0 (cut short)" in skipped[0]
    assert "bad records left out: 1: sounding USM00070026 2014 09 11 00" in describe_sounding(path)


def test_wyoming_csv_real_file(real_samples):
    """Wyoming TEXT:CSV as downloaded: units from the header, the station's position on every
    level (not moving), so the track is rebuilt from the winds."""
    path = real_samples / "soundings" / "OUN_72357_2023-05-22_12Z.csv"
    assert detect_format(path) == "wyoming-csv"
    (s,) = read_soundings(path)
    p = s.profile
    assert s.launch_time == np.datetime64("2023-05-22T11:04", "ns")
    assert (s.station_lat, s.station_lon) == (35.18, -97.44)
    assert p.pressure_pa[0] == 97700.0 and p.temperature_k[0] == pytest.approx(285.95)
    u, v = wind_components(145.0, 5.2)  # the second row: from 145 deg at 5.2 m/s
    assert (p.u[1], p.v[1]) == (pytest.approx(u), pytest.approx(v))
    assert s.removed["missing"] == 1  # the top row has no wind
    assert s.track is not None and s.positions.startswith("reconstructed from the reported winds")


def test_wyoming_csv_positions_are_the_track(tmp_path):
    rows = [
        "2024-01-20 05:30:00,9.7000,39.9000, 1000.0,  100, 15.0, 270, 5.0",
        "2024-01-20 05:35:00,9.7100,39.9010,  850.0, 1500,  5.0, 270, 10.0",
        "2024-01-20 05:45:00,9.7400,39.9030,  500.0, 5600,-20.0, 260, 20.0",
    ]
    path = tmp_path / "LIEE.csv"
    path.write_text(
        "time,longitude,latitude,pressure_hPa,geopotential height_m,temperature_C,"
        "wind direction_degree,wind speed_knot\n" + "\n".join(rows) + "\n"
    )
    (s,) = read_soundings(path)
    assert s.positions == "measured"
    np.testing.assert_allclose(s.track.lon, [9.70, 9.71, 9.74])
    assert (s.track.time[-1] - s.track.time[0]) == np.timedelta64(15, "m")
    np.testing.assert_allclose(np.hypot(s.profile.u, s.profile.v), [5 * KT, 10 * KT, 20 * KT])


def test_cf_sounding_altitude_units_with_a_qualifier(tmp_path):
    """Altitude units followed by a qualifier, as several observing networks write them."""
    from pipeline.io.soundings import sounding_dataset

    (s,) = read_soundings(tmp_path / _csv_sounding(tmp_path))
    ds = sounding_dataset(s, {"station": "X"})
    ds["alt"].attrs["units"] = "m above mean sea level"
    ds["ua"].attrs["units"] = "knots"
    ds.to_netcdf(tmp_path / "x.nc")
    (back,) = read_soundings(tmp_path / "x.nc")
    np.testing.assert_allclose(back.profile.altitude_m, s.profile.altitude_m)
    np.testing.assert_allclose(back.profile.u, s.profile.u * KT)


def _csv_sounding(folder: Path) -> str:
    (folder / "s.csv").write_text(
        "time,longitude,latitude,pressure_hPa,geopotential height_m,temperature_C,"
        "wind direction_degree,wind speed_m/s\n"
        "2024-01-20 05:30:00,9.70,39.900,1000.0,100,15.0,270,5.0\n"
        "2024-01-20 05:35:00,9.71,39.901,850.0,1500,5.0,270,10.0\n"
        "2024-01-20 05:45:00,9.74,39.903,500.0,5600,-20.0,260,20.0\n"
    )
    return "s.csv"


def verify_sounding_cli(cli, out, path):
    """`verify-sounding` of ``path`` on its own profile (default config, output in ``out``)."""
    return cli(
        "verify-sounding",
        "--config",
        "configs/default.toml",
        "--out",
        str(out),
        "--sounding",
        str(path),
        "--wind",
        "sounding",
    )


def test_not_a_sounding(tmp_path, cli):
    path = tmp_path / "notes.txt"
    path.write_text("hello\n")
    with pytest.raises(DataError, match="not a radiosonde file"):
        open_sounding(path)
    assert describe_sounding(path) is None
    proc = verify_sounding_cli(cli, tmp_path, path)
    assert proc.returncode == 2 and "not a radiosonde file" in proc.stderr


# ----------------------------------------------------------------------------- ProfileField


def test_profile_field_interpolation():
    prof = Profile(
        altitude_m=np.array([100.0, 1100.0, 2100.0]),
        pressure_pa=np.array([100000.0, 90000.0, 80000.0]),
        u=np.array([1.0, 3.0, -1.0]),
        v=np.array([0.0, 10.0, 10.0]),
        temperature_k=np.array([290.0, 284.0, 278.0]),
    )
    f = ProfileField(prof)
    s = f.sample(0.0, np.array([0.0, 600.0, 1600.0, 2100.0, 2100.1]), 45.0, np.array(7.0))
    np.testing.assert_array_equal(s.inside, [True, True, True, True, False])
    np.testing.assert_allclose(s.u[:4], [1.0, 2.0, 1.0, -1.0])
    np.testing.assert_allclose(s.v[:4], [0.0, 5.0, 10.0, 10.0])
    np.testing.assert_allclose(s.temperature_k[:4], [290.0, 287.0, 281.0, 278.0])
    assert s.pressure_pa[1] == pytest.approx(np.sqrt(100000.0 * 90000.0))  # log-linear
    assert s.density_kg_m3[0] == pytest.approx(100000.0 / (287.0529 * 290.0), rel=1e-4)
    assert np.isnan(s.u[4])
    # horizontally uniform and time-constant
    s2 = f.sample(1e9, np.array([600.0]), -30.0, 170.0, run=np.array([3]))
    assert s2.u[0] == 2.0 and s2.v[0] == 5.0
